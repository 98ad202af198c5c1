"""The shipped results, scored against the reproduction's targets, as `results/README.md`.

    python -m inforl_jax.report [RESULTS_DIR]          # rewrites RESULTS_DIR/README.md and
                                                       # README.md's results and recipes
    python -m inforl_jax.report [RESULTS_DIR] --check  # exit 1 if it is out of date

Every number comes from a file: each shipped run's `eval/evaluation.json`, `config.json` and
`run_info.json`, and each env's per-seed table `seeds.json` (written by
`python -m inforl_jax.reproduce`). The targets depend on the outcome an env declares
(`envs_mjx.Outcome`), so no env is named here.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable

import numpy as np

from inforl_jax import presets, rundir

SEEDS_FILE = "seeds.json"
README = "README.md"


# --- the targets ----------------------------------------------------------------------------
def _direction(ev: dict) -> dict:
  s, e = ev["summary"], ev["episodes"]
  inp = np.asarray(ev["in_prior"], bool)
  dt = ev["settings"]["dt"]
  length = np.maximum(np.asarray(e["length"], float), 1)
  speed = np.asarray(e["distance"], float) / (length * dt)
  return {
    "arc_deg": s["coverage_deg"],
    "abs_spearman": abs(s["spearman"]),
    "mean_speed": float(speed[inp].mean()),
    "length_mean": s["length_mean"],
  }


def _speed(ev: dict) -> dict:
  s = ev["summary"]
  means = np.asarray(ev["per_code"]["outcome_mean"], float)[np.asarray(ev["in_prior"], bool)]
  lo, hi = float(means.min()), float(means.max())
  # Forward speeds only: ∞ where some code walks forward and another stands or walks backward;
  # 0 (a miss) where none walks forward, however much the backward speeds differ.
  ratio = hi / lo if lo > 0 else float("inf") if hi > 0 else 0.0
  return {
    "spearman": s["spearman"],
    "speed_min": lo,
    "speed_max": hi,
    "speed_ratio": ratio,
    "length_mean": s["length_mean"],
  }


def _goal(ev: dict) -> dict:
  s = ev["summary"]
  return {
    "diagonal": s["assignment_accuracy"],
    "success": s["success_rate"],
    "length_mean": s["length_mean"],
  }


NUMBERS: dict[str, Callable[[dict], dict]] = {
  "direction": _direction,
  "speed": _speed,
  "goal": _goal,
}
"""Outcome kind -> the numbers the targets are about, from an evaluation."""

TARGETS: dict[str, list[tuple[str, str, float]]] = {
  "direction": [("abs_spearman", ">=", 0.95), ("mean_speed", ">=", 1.0), ("arc_deg", ">=", 240.0)],
  "speed": [("spearman", ">=", 0.9), ("speed_ratio", ">=", 2.0), ("length_mean", ">=", 900.0)],
  "goal": [("diagonal", ">=", 0.95), ("success", ">=", 0.95)],
}
"""Outcome kind -> (number, comparison, bound) that every seed must meet."""
MEDIAN_TARGETS: dict[str, list[tuple[str, str, float]]] = {"direction": [("arc_deg", ">=", 270.0)]}
"""Outcome kind -> targets of the median over seeds."""


def score(ev: dict) -> dict:
  """The target numbers of one evaluation and, for each target, how far over (>= 0) or under
  (< 0) its bound it is: `{"numbers": {...}, "margins": {"arc_deg>=240": -12.0, ...}}`."""
  kind = ev["outcome"]["kind"]
  if kind not in NUMBERS:
    return {"numbers": {}, "margins": {}}
  numbers = NUMBERS[kind](ev)
  margins = {f"{k}{op}{b:g}": numbers[k] - b for k, op, b in TARGETS[kind]}
  return {"numbers": numbers, "margins": margins}


def missed(margins: dict) -> dict:
  """The margins under their bound (a margin that is not a number counts as missed)."""
  return {k: m for k, m in margins.items() if not m >= 0}


def median_margins(kind: str, scores: list[dict]) -> dict:
  """Margins of the median targets over seeds' scores."""
  out = {}
  for k, op, b in MEDIAN_TARGETS.get(kind, []):
    out[f"median {k}{op}{b:g}"] = float(np.median([s["numbers"][k] for s in scores])) - b
  return out


# --- reading what is shipped ---------------------------------------------------------------
def shipped_runs(results: str) -> list[str]:
  """Every run directory directly under `results`, sorted."""
  return sorted(
    os.path.join(results, d)
    for d in os.listdir(results)
    if rundir.is_run_dir(os.path.join(results, d))
  )


def _training(path: str) -> dict:
  info = rundir.read_run_info(path)
  sessions = info.get("sessions", [])
  cfg = rundir.read_config(path)
  made = []
  if cfg.init_from:
    made.append(f"warm start from {cfg.init_from}")
  if info.get("exported_iteration") is not None:
    made.append(f"checkpoint of iteration {info['exported_iteration']} of a longer run")
  if info.get("code_reflected"):  # written by an earlier export option, c -> 1 - c
    made.append("code reflected after training")
  return {
    "steps": sessions[-1].get("env_steps") if sessions else None,
    "wall_s": sum(s.get("wall_s", 0.0) for s in sessions) or None,
    "devices": sorted({s["device"] for s in sessions}),
    "seed": cfg.seed,
    "posterior_weight": cfg.posterior_weight,
    "made": "; ".join(made) or "from scratch",
  }


# --- rendering -------------------------------------------------------------------------------
def format_number(v) -> str:
  """A number as the tables print it: 3 significant digits, thousands grouped, ∞, – for none."""
  if v is None:
    return "–"
  if isinstance(v, float):
    if not np.isfinite(v):
      return "∞" if v > 0 else "–"
    return f"{v:,.0f}" if abs(v) >= 100 else f"{v:.3g}" if abs(v) >= 1 else f"{v:.3f}"
  return str(v)


def _minutes(s) -> str:
  return "–" if not s else f"{s / 60:.0f} min"


def missed_by(margins: dict) -> list[str]:
  """Each missed target and how far short of it, as the tables print it ("arc_deg>=240 by 12")."""
  return [f"{k} by {format_number(abs(m))}" for k, m in missed(margins).items()]


def _met(margins: dict) -> str:
  under = missed_by(margins)
  return "all" if not under else "missed: " + ", ".join(under)


def write_json(path: str, data: dict) -> None:
  os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
  with open(path, "w") as f:
    json.dump(data, f, indent=1)


def _seed_table(env: str, table: dict) -> list[str]:
  """The per-seed rows of `seeds.json` (written by the reproduce command)."""
  rows = table["rows"]
  keys = list(rows[0]["numbers"]) if rows else []
  together = max((r.get("runs_trained_together", 1) for r in rows), default=1)
  lines = [
    f"#### {env}",
    "",
    f"`{table['command']}` ({table['written']}); the {together} "
    f"points trained together as one program, so each one's wall-clock is the program's.",
    "",
    "| seed | λ | steps | wall-clock | device | " + " | ".join(keys) + " | targets |",
    "| --- | ---: | ---: | ---: | --- | " + " | ".join("---:" for _ in keys) + " | --- |",
  ]
  for r in rows:
    lines.append(
      f"| {r['seed']} | {r['posterior_weight']:g} | {format_number(float(r['env_steps']))} | "
      f"{_minutes(r.get('wall_s'))} | {r['device']} | "
      + " | ".join(format_number(r["numbers"][k]) for k in keys)
      + f" | {'λ = 0 twin' if r['posterior_weight'] == 0 else _met(r['margins'])} |"
    )
  med = table.get("median_margins") or {}
  if med:
    lines += ["", f"Median over the InfoRL seeds: {_met(med)}."]
  lines.append("")
  return lines


def _reproduced(results: str) -> set[str]:
  """Names of the runs the reproduce command wrote: those with a seeds.json, and their twins."""
  names = set()
  for path in shipped_runs(results):
    if os.path.exists(os.path.join(path, SEEDS_FILE)):
      names |= {os.path.basename(path), os.path.basename(path) + "_lambda0"}
  return names


def _run_row(path: str) -> tuple[str, str] | None:
  """A run's table row and its figure links, or None if it has no evaluation."""
  name = os.path.basename(path)
  ev = rundir.read_evaluation(path)
  if ev is None:
    return None
  sc = score(ev)
  tr = _training(path)
  if ev["summary"].get("episodes_identical_per_code"):
    tr["made"] += "; every episode of a code the same (a deterministic start)"
  numbers = ", ".join(f"{k} {format_number(v)}" for k, v in sc["numbers"].items())
  met = "λ = 0 twin" if tr["posterior_weight"] == 0 else _met(sc["margins"])
  figs = " ".join(f"[{f.split('.')[0]}]({name}/{rundir.EVAL}/{f})" for f in ev["figures"])
  row = (
    f"| [{name}]({name}) | {ev['outcome']['kind']} | {tr['posterior_weight']:g} | "
    f"{tr['seed']} | {format_number(float(tr['steps'] or 0))} | {_minutes(tr['wall_s'])} | "
    f"{', '.join(tr['devices'])} | {tr['made']} | {numbers} | {met} |"
  )
  return row, f"- {name}: {figs}"


_RUN_HEADER = [
  "| run | outcome | λ | seed | steps | wall-clock | trained on | how | numbers | targets |",
  "| --- | --- | ---: | ---: | ---: | ---: | --- | --- | --- | --- |",
]


def render(results: str) -> str:
  """The text of `results/README.md`: the reproduce command's per-seed tables, the shipped
  runs with their numbers and figures, and any older runs it has not replaced yet."""
  lines = [
    "# Shipped results",
    "",
    "Written by `python -m inforl_jax.report` from the files in this folder: each run's",
    "`eval/evaluation.json` (the standard evaluation: 10 deterministic episodes per code over",
    "c ∈ [-0.25, 1.25], or 100 per category), `config.json` and `run_info.json`, and each env's",
    "`seeds.json`. Re-create any evaluation with `python -m inforl_jax.evaluate results/<run>`.",
    "The experiment log is `NOTES.md`.",
    "",
    "Targets (on every seed): direction — |Spearman(c, angle)| ≥ 0.95, mean speed ≥ 1 m/s, arc ≥",
    "240° (≥ 270° on the median seed); speed — Spearman(c, speed) ≥ 0.9, max/min mean speed ≥ 2,",
    "mean episode length ≥ 900; goal — diagonal after the best assignment ≥ 0.95, success ≥ 0.95.",
    "`speed_min` and `speed_max` are the lowest and highest code means over c ∈ [0, 1], forward",
    "speed in m/s (below 0: the code walks backward); `speed_ratio` is their ratio, ∞ where the",
    "slowest code's mean is 0 or below while the fastest walks forward, and 0 (a miss) where no",
    "code walks forward.",
    "",
  ]
  reproduced = _reproduced(results)
  groups: dict[bool, list[tuple[str, str]]] = {True: [], False: []}
  seed_tables = []
  for path in shipped_runs(results):
    row = _run_row(path)
    if row is not None:
      groups[os.path.basename(path) in reproduced].append(row)
    if os.path.exists(os.path.join(path, SEEDS_FILE)):
      with open(os.path.join(path, SEEDS_FILE)) as f:
        seed_tables.append("\n".join(_seed_table(os.path.basename(path), json.load(f))))
  if seed_tables:
    lines += ["## Every seed (`python -m inforl_jax.reproduce`)", "", *seed_tables]
  for made, title in (
    (True, "## The shipped runs (seed 0 and its λ = 0 twin)"),
    (False, "## Older runs, not made by the reproduce command (kept until it replaces them)"),
  ):
    if groups[made]:
      lines += [
        title,
        "",
        *_RUN_HEADER,
        *[r for r, _ in groups[made]],
        "",
        "Figures:",
        "",
        *[f for _, f in groups[made]],
        "",
      ]
  return "\n".join(lines).rstrip() + "\n"


def write_pages(
  page: str, text: str, readme: str, sections: dict[str, str], check: bool, command: str
) -> int:
  """Writes `text` to the generated page `page` and `sections` (name -> text) into `readme`'s
  marked sections (`replace_section`; no README if `readme` is empty or missing). With
  `check`, writes nothing and returns 1 if any of them is out of date (`command` remakes
  them), else 0."""
  readme = readme if readme and os.path.exists(readme) else ""
  if check:
    current = open(page, encoding="utf-8").read() if os.path.exists(page) else ""
    stale = [page] if current != text else []
    if readme:
      body = open(readme, encoding="utf-8").read()
      stale += [
        f"{readme} ({name})"
        for name, t in sections.items()
        if f"<!-- {name}:begin -->\n{t.rstrip()}\n<!-- {name}:end -->" not in body
      ]
    print("up to date" if not stale else f"out of date: {', '.join(stale)}; run {command}")
    return 1 if stale else 0
  with open(page, "w", encoding="utf-8", newline="\n") as f:
    f.write(text)
  print(f"wrote {page}")
  for name, t in sections.items() if readme else ():
    if replace_section(readme, name, t):
      print(f"wrote the {name} section of {readme}")
  return 0


def replace_section(path: str, name: str, text: str) -> bool:
  """Puts `text` between the lines `<!-- name:begin -->` and `<!-- name:end -->` of the file
  `path` (the generated parts of a hand-written page); returns whether the file changed.
  Raises ValueError if the markers are missing."""
  begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
  with open(path, encoding="utf-8") as f:
    page = f.read()
  if begin not in page or end not in page:
    raise ValueError(f"{path} has no {begin} ... {end} section")
  head, rest = page.split(begin, 1)
  new = head + begin + "\n" + text.rstrip("\n") + "\n" + end + rest.split(end, 1)[1]
  if new != page:
    with open(path, "w", encoding="utf-8", newline="\n") as f:
      f.write(new)
  return new != page


def readme_summary(results: str) -> str:
  """The short results table of the top-level README: per env, how many InfoRL seeds meet
  every target (from its seeds.json), where it trained, and its figures."""
  lines = [
    "| env | seeds meeting every target | median target | reproduce program | figures (seed 0) |",
    "| --- | --- | --- | --- | --- |",
  ]
  base = os.path.basename(os.path.normpath(results))
  for path in shipped_runs(results):
    seeds = os.path.join(path, SEEDS_FILE)
    if not os.path.exists(seeds):
      continue
    with open(seeds) as f:
      table = json.load(f)
    rows = [r for r in table["rows"] if r["posterior_weight"] > 0]
    met = [r["seed"] for r in rows if not missed(r["margins"])]
    med = table.get("median_margins") or {}
    name = os.path.basename(path)
    ev = rundir.read_evaluation(path) or {"figures": []}
    figs = ", ".join(
      f"[{f.split('.')[0]}]({base}/{name}/{rundir.EVAL}/{f})"
      for f in ev["figures"]
      if not f.startswith("return")
    )
    devices = ", ".join(sorted({r["device"] for r in table["rows"]}))
    wall = max(r.get("wall_s", 0.0) for r in table["rows"])
    steps = max(r["env_steps"] for r in table["rows"])
    trained = f"{len(table['rows'])} × {steps / 1e6:.3g}M steps in {_minutes(wall)}, {devices}"
    lines.append(
      f"| `{name}` | {len(met)} of {len(rows)} (seeds {', '.join(map(str, met)) or '–'})"
      f" | {_met(med) if med else '–'} | {trained} | {figs} |"
    )
  if len(lines) == 2:
    return (
      "No env has a per-seed table from the reproduce command yet; the runs shipped so far, "
      f"made otherwise and marked so, are in [{base}/README.md]({base}/README.md)."
    )
  return "\n".join(lines)


def main(argv=None) -> int:
  p = argparse.ArgumentParser(
    prog="python -m inforl_jax.report", description=__doc__.split("\n\n")[0]
  )
  p.add_argument("results", nargs="?", default="results")
  p.add_argument("--check", action="store_true", help="exit 1 if a page is out of date")
  p.add_argument(
    "--readme",
    default="README.md",
    help="the project README whose results and recipe sections are also written ('' = none)",
  )
  a = p.parse_args(argv)
  return write_pages(
    os.path.join(a.results, README),
    render(a.results),
    a.readme,
    {"results": readme_summary(a.results), "recipes": presets.recipe_table()},
    a.check,
    f"python -m inforl_jax.report {a.results}",
  )


if __name__ == "__main__":
  sys.exit(main())
