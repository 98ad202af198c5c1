"""Turn GPU sweep directories into `results/`: evaluate every point (on this machine), score it
against the targets of the reproduction issue, export the best InfoRL point of each env to
`results/<env>/` and its lambda = 0 twin to `results/<env>_lambda0/`, and write
`results/summary.json` with every point's numbers (what was tried and what it gave); earlier
entries stay there, and envs not made in this call keep their chosen point.

    python scripts/make_results.py RUNS_DIR [RUNS_DIR ...] [--episodes N] [--results results]

RUNS_DIR holds sweep directories (`<sweep>/<point>/config.json`), e.g. an unpacked
`scripts/gpu_results.sh` tarball.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import shutil
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from inforl_jax.evaluate import evaluate_run  # noqa: E402
from inforl_jax.export import export_run  # noqa: E402
from inforl_jax.training import read_run_info  # noqa: E402


def score(ev: dict, config: dict) -> dict:
  """The issue's target numbers for one evaluation, and which are met."""
  s, env = ev["summary"], config["env"]
  inp = np.array(ev["in_prior"], bool)
  per = ev["per_code"]
  out: dict = {"return_mean": s["return_mean"], "length_mean": s["length_mean"]}
  if env == "ant_direction":
    e = ev["episodes"]
    dt = ev["settings"]["dt"]
    speed = np.array(e["distance"], float) / (np.maximum(np.array(e["length"], float), 1) * dt)
    out.update(arc_deg=s["coverage_deg"], abs_spearman=abs(s["spearman"]),
               mean_speed=float(speed[inp].mean()))
    out["targets"] = {"arc_deg>=270": out["arc_deg"] >= 270,
                      "abs_spearman>=0.95": out["abs_spearman"] >= 0.95,
                      "mean_speed>=1": out["mean_speed"] >= 1.0}
  elif env.endswith("_speed"):
    means = np.array(per["outcome_mean"], float)[inp]
    lo, hi = float(means.min()), float(means.max())
    out.update(spearman=s["spearman"], speed_min=lo, speed_max=hi,
               speed_ratio=hi / lo if lo > 0 else float("inf") if hi > 0 else float("nan"))
    healthy = s["length_mean"] >= 0.9 * ev["settings"]["episode_length"]
    out["targets"] = {"spearman>=0.9": s["spearman"] >= 0.9,
                      "max/min_speed>=2": lo > 0 and hi / lo >= 2,
                      "forward_and_healthy": lo > 0 and healthy}
  else:
    out.update(assignment_accuracy=s["assignment_accuracy"], success_rate=s["success_rate"])
    out["targets"] = {"diagonal>=0.95": s["assignment_accuracy"] >= 0.95,
                      "success>=0.95": s["success_rate"] >= 0.95}
  out["targets_met"] = int(sum(out["targets"].values()))
  return out


def _primary(sc: dict) -> float:
  """Tie-break between points meeting as many targets: how strongly the code orders the
  outcome, either way round (a speed that falls with the code is as controlled as one that
  rises), or the Fetch diagonal."""
  for k in ("abs_spearman", "spearman", "assignment_accuracy"):
    if k in sc and sc[k] is not None:
      return abs(float(sc[k]))
  return 0.0


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("runs", nargs="+")
  p.add_argument("--episodes", type=int, default=None, help="per code (evaluate's default)")
  p.add_argument("--results", default="results")
  p.add_argument("--force-eval", action="store_true")
  p.add_argument("--envs", nargs="+", default=None, help="only these envs (default: all found)")
  p.add_argument("--record-only", nargs="+", default=[], metavar="ENV",
                 help="score these envs' points into summary.json but keep their shipped "
                      "results/<env>/ (for runs that did not beat it)")
  args = p.parse_args(argv)

  points = sorted({os.path.dirname(c) for r in args.runs
                   for c in glob.glob(os.path.join(r, "**", "config.json"), recursive=True)
                   if os.path.isdir(os.path.join(os.path.dirname(c), "checkpoints"))})
  table = []
  for d in points:
    with open(os.path.join(d, "config.json")) as f:
      config = json.load(f)
    if args.envs and config["env"] not in args.envs:
      continue
    ev_path = os.path.join(d, "eval", "evaluation.json")
    if args.force_eval or not os.path.exists(ev_path):
      print(f"evaluating {d} ...", flush=True)
      evaluate_run(d, episodes=args.episodes, quiet=True)
    with open(ev_path) as f:
      ev = json.load(f)
    # (an export reflected from a run without run_info holds only `code_reflected`)
    sessions = read_run_info(d).get("sessions") or [{}]
    info = sessions[-1]
    row = {"env": config["env"], "point": os.path.relpath(d, os.path.dirname(os.path.dirname(d))),
           "posterior_weight": config["posterior_weight"], "seed": config["seed"],
           "env_steps": ev["run"]["env_steps"], "device": info.get("device"),
           # a resumed run trained over several sessions (run_info appends one per session)
           "train_wall_s": (sum(x["wall_s_with_compile"] for x in sessions)
                            if all("wall_s_with_compile" in x for x in sessions) else None),
           "runs_trained_together": info.get("runs_trained_together"), "dir": d,
           **_warm_start(d), **score(ev, config)}
    table.append(row)
    print(json.dumps({k: v for k, v in row.items() if k not in ("dir",)}), flush=True)

  os.makedirs(args.results, exist_ok=True)
  chosen = {}
  for env in sorted({r["env"] for r in table} - set(args.record_only)):
    rows = [r for r in table if r["env"] == env]
    info = [r for r in rows if r["posterior_weight"] > 0]
    zero = [r for r in rows if r["posterior_weight"] == 0]
    best = None
    if info:
      best = max(info, key=lambda r: (r["targets_met"], _primary(r)))
      chosen[env] = best["point"]
      _export(best["dir"], os.path.join(args.results, env))
    # the lambda = 0 twin comes from the chosen point's own sweep (same budget and device) if it
    # has one, and of the chosen point's seed where the sweep has several
    twins = [r for r in zero if best and os.path.dirname(r["dir"]) == os.path.dirname(best["dir"])]
    twins.sort(key=lambda r: r["seed"] != best["seed"])
    if twins or zero:
      _export((twins or zero)[0]["dir"], os.path.join(args.results, f"{env}_lambda0"))
  # Earlier entries are kept (other sessions' or machines' runs, the record of what was tried),
  # except those of a point evaluated again now; envs not re-made keep their chosen point.
  path = os.path.join(args.results, "summary.json")
  made = {r["env"] for r in table} - set(args.record_only)
  old = {"chosen": {}, "points": []}
  if os.path.exists(path):
    with open(path) as f:
      old = json.load(f)
  chosen = {**{e: c for e, c in old["chosen"].items() if e not in made}, **chosen}
  same = {(r["env"], r["point"], r["env_steps"]) for r in table}
  kept = [r for r in old["points"] if (r["env"], r["point"], r["env_steps"]) not in same]
  with open(path, "w") as f:
    json.dump({"chosen": dict(sorted(chosen.items())),
               "points": kept + [{k: v for k, v in r.items() if k != "dir"} for r in table]},
              f, indent=1)
  print(f"wrote {args.results}/summary.json; chosen: {chosen}")
  return 0


def _warm_start(d: str) -> dict:
  """A warm-started point's source: its steps and device, which its own budget leaves out."""
  path = os.path.join(d, "warm_start.json")
  if not os.path.exists(path):
    return {}
  with open(path) as f:
    w = json.load(f)
  sessions = w.get("sessions") or [{}]
  return {"warm_start": {"init_from": w.get("moved_to", w["init_from"]), "env_steps": w["env_steps"],
                         "device": sessions[-1].get("device"),
                         "posterior_weight": w["config"]["posterior_weight"]}}


def _export(src: str, dst: str) -> None:
  if os.path.exists(dst):
    shutil.rmtree(dst)
  export_run(src, dst)


if __name__ == "__main__":
  sys.exit(main())
