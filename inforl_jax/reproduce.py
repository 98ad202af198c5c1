"""Reproduce an env's result: its recipe on fixed seeds, as one vmapped program, every seed
evaluated and scored against the targets, seed 0 exported to `results/<env>/`.

    python -m inforl_jax.reproduce ENV [--seeds 0 1 2] [--lambda0] [--posterior paper]
    python -m inforl_jax.reproduce --resume SWEEP_DIR      # after a SIGTERM (time limit)
    python -m inforl_jax.reproduce --resume SWEEP_DIR --total-steps N   # train on to N

Trains the points (every seed with the recipe's lambda, and with `--lambda0` the first seed
again with lambda = 0, the twin that shows the code ignored) in `<out>/<env>-reproduce-<time>/`
(`--out`, default `runs`), evaluates each with the standard evaluation, then writes

    results/<env>/            the first seed's run (params-only checkpoint, config, metrics,
                              run_info with device and wall-clock, eval/), plus seeds.json:
                              every point's numbers and how each target was met or missed
    results/<env>_lambda0/    the twin (with --lambda0)
    results/README.md         regenerated (`inforl_jax.report`)

`--results ''` leaves `results/` alone; `--resume` ships where the starting command did unless
`--results`/`--readme` are given again. The shipped results are what this command wrote.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import sys
import time

import jax
import numpy as np

import envs_mjx
from inforl_jax import checkpoint, parallel, report, rundir
from inforl_jax.config import Config, ConfigError
from inforl_jax.export import export_run
from inforl_jax.logger import err
from inforl_jax.presets import POSTERIORS, config_for
from inforl_jax.sweep import refuse_existing, resume_sweep, sweep_points

SEEDS = (0, 1, 2)
COMMAND_FILE = "reproduce.json"
"""In the sweep directory: the command that started it and where it ships, so that a resumed
reproduce ships there, under the command a user would type, not `--resume`."""


def _save_command(sweep_dir: str, command: str, results: str | None, readme: str | None) -> None:
  os.makedirs(sweep_dir, exist_ok=True)
  started = {"command": command, "results": results, "readme": readme}
  report.write_json(os.path.join(sweep_dir, COMMAND_FILE), started)


def _started_with(sweep_dir: str, fallback: str) -> dict:
  """The starting command's {"command", "results", "readme"} (None: that command's default)."""
  path = os.path.join(sweep_dir, COMMAND_FILE)
  if not os.path.exists(path):
    return {"command": fallback}
  with open(path) as f:
    return json.load(f)


def points(
  env: str, seeds=SEEDS, lambda0: bool = False, posterior: str = "recipe", **overrides
) -> list[Config]:
  """The configs to train: `env`'s recipe for every seed, then (`lambda0`) the first seed with
  lambda = 0."""
  base = config_for(env, posterior, **overrides)
  out = [base.replace(seed=int(s)) for s in seeds]
  if lambda0:
    out.append(base.replace(seed=int(seeds[0]), posterior_weight=0.0))
  return out


def seed_table(run_dirs: list[str], command: str) -> dict:
  """The per-seed table of trained and evaluated points: each point's seed, lambda, steps,
  wall-clock, device, target numbers and margins (`report.score`), and the margins of the
  median targets over the InfoRL seeds."""
  rows, scores = [], []
  kind = None
  for d in run_dirs:
    cfg = rundir.read_config(d)
    ev = rundir.read_evaluation(d)
    if ev is None:
      raise ConfigError(
        f"{d} has no evaluation: evaluate it first (python -m inforl_jax.evaluate {d})"
      )
    kind = ev["outcome"]["kind"]
    sessions = rundir.read_run_info(d).get("sessions", [])
    sc = report.score(ev)
    rows.append(
      {
        "run": os.path.basename(d),
        "seed": cfg.seed,
        "posterior_weight": cfg.posterior_weight,
        "env_steps": sessions[-1]["env_steps"] if sessions else 0,
        "wall_s": sum(s.get("wall_s", 0.0) for s in sessions),
        "runs_trained_together": max(
          (s.get("runs_trained_together", 1) for s in sessions), default=1
        ),
        "device": ", ".join(sorted({s["device"] for s in sessions})),
        "numbers": sc["numbers"],
        "margins": sc["margins"],
      }
    )
    if cfg.posterior_weight > 0:
      scores.append(sc)
  return {
    "command": command,
    "outcome": kind,
    "rows": rows,
    "median_margins": report.median_margins(kind, scores) if scores else {},
    "written": time.strftime("%Y-%m-%d %H:%M:%S"),
  }


def ship(sweep_dir: str, run_dirs: list[str], results: str, command: str, readme: str = "") -> str:
  """Exports the first point (and a lambda = 0 twin, if any) into `results`, writes its
  seeds.json, regenerates results/README.md and the results section of `readme` (if given);
  returns the exported directory."""
  first = rundir.read_config(run_dirs[0])
  table = seed_table(run_dirs, command)
  dst = os.path.join(results, first.env)
  twins = [d for d in run_dirs if rundir.read_config(d).posterior_weight == 0]
  for src, path in [(run_dirs[0], dst)] + [(t, dst + "_lambda0") for t in twins[:1]]:
    if os.path.exists(path):
      shutil.rmtree(path)
    export_run(src, path)
    print(f"exported {src} -> {path}", flush=True)
  report.write_json(os.path.join(dst, report.SEEDS_FILE), {**table, "sweep_dir": sweep_dir})
  report.main([results, "--readme", readme])
  return dst


def _print_table(table: dict) -> None:
  keys = list(table["rows"][0]["numbers"]) if table["rows"] else []
  print(" ".join(f"{k:>14}" for k in ["seed", "lambda", "steps", *keys]) + "  targets")
  for r in table["rows"]:
    under = list(report.missed(r["margins"]))
    met = (
      "(lambda = 0 twin)"
      if r["posterior_weight"] == 0
      else ("all met" if not under else "missed " + ", ".join(under))
    )
    vals = [r["seed"], r["posterior_weight"], r["env_steps"], *[r["numbers"][k] for k in keys]]
    print(
      " ".join(f"{v:>14.4g}" if isinstance(v, float) else f"{v:>14}" for v in vals) + f"  {met}"
    )
  for k, m in table["median_margins"].items():
    print(f"{k}: {'missed' if report.missed({k: m}) else 'met'} ({m:+.3g})")


def main(argv=None) -> int:
  p = argparse.ArgumentParser(
    prog="python -m inforl_jax.reproduce", description=__doc__.split("\n\n")[0]
  )
  p.add_argument("env", nargs="?", help=f"one of {', '.join(envs_mjx.names())}")
  p.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
  p.add_argument("--lambda0", action="store_true", help="also the first seed with lambda = 0")
  p.add_argument("--posterior", choices=POSTERIORS, default="recipe")
  p.add_argument(
    "--total-steps",
    type=int,
    default=None,
    help="override the recipe's budget (e.g. a short check); with --resume, train on to it",
  )
  p.add_argument("--num-envs", type=int, default=None, help="override the recipe's env count")
  p.add_argument("--out", default="runs", help="where the sweep directory goes")
  p.add_argument("--name", default="", help="sweep directory name (default <env>-reproduce-<time>)")
  p.add_argument(
    "--results",
    default=None,
    help="where to ship ('' = nowhere; default results, or on --resume the starting command's)",
  )
  p.add_argument(
    "--readme",
    default=None,
    help="the README whose results section is rewritten (default: README.md when "
    "shipping to results/, else none)",
  )
  p.add_argument(
    "--resume",
    metavar="SWEEP_DIR",
    default=None,
    help="continue a reproduce sweep stopped early, then evaluate and ship it",
  )
  p.add_argument("--quiet", action="store_true")
  a = p.parse_args(argv)
  parallel.initialize_distributed()
  # quoted, so that the shipped command runs again as printed (e.g. `--readme ''`)
  command = "python -m inforl_jax.reproduce " + shlex.join(
    argv if argv is not None else sys.argv[1:]
  )
  try:
    if a.resume:
      if a.num_envs is not None:
        raise ConfigError("--num-envs cannot change on --resume: a sweep keeps its env count")
      rows = resume_sweep(a.resume, total_steps=a.total_steps, evaluate=True, quiet=a.quiet)
      sweep_dir = a.resume
      # A longer budget ships under both commands: the one that started it, then this one.
      first = _started_with(sweep_dir, command)
      started = first["command"]
      command = started if a.total_steps is None else f"{started} && {command}"
      if a.results is None:
        a.results = first.get("results")
        a.readme = first.get("readme") if a.readme is None else a.readme
    else:
      if a.env is None:
        raise ConfigError("give an env (python -m inforl_jax.reproduce ENV) or --resume SWEEP_DIR")
      if a.seeds and len(set(a.seeds)) != len(a.seeds):
        raise ConfigError(f"--seeds must be distinct, got {a.seeds}")
      over = {
        k: v for k, v in (("total_steps", a.total_steps), ("num_envs", a.num_envs)) if v is not None
      }
      if "num_envs" in over:
        over["batch_size"] = over["num_envs"]
      pts = points(a.env, a.seeds, a.lambda0, a.posterior, out=a.out, **over)
      sweep_dir = os.path.join(
        a.out, a.name or f"{a.env}-reproduce-{time.strftime('%Y%m%d-%H%M%S')}"
      )
      if not a.quiet:
        print(
          f"{a.env}: {len(pts)} points ({a.posterior} posterior, seeds {a.seeds}"
          f"{', and a lambda = 0 twin' if a.lambda0 else ''}), {pts[0].total_steps:,} steps "
          f"each, as one program on {jax.devices()[0].device_kind}",
          flush=True,
        )
      refuse_existing(sweep_dir)  # before reproduce.json is written over
      _save_command(sweep_dir, command, a.results, a.readme)
      rows = sweep_points(pts, sweep_dir, evaluate=True, quiet=a.quiet)
  except (ConfigError, checkpoint.CheckpointError) as e:
    err(str(e))
    return 2
  if any(r.get("stopped_early") or "evaluation" not in r for r in rows):
    print(
      f"stopped before the end: continue with python -m inforl_jax.reproduce --resume {sweep_dir}",
      flush=True,
    )
    return 0
  if a.results is None:
    a.results = "results"
  run_dirs = [r["run_dir"] for r in rows]
  order = np.argsort(
    [(rundir.read_config(d).posterior_weight == 0) for d in run_dirs], kind="stable"
  )
  run_dirs = [run_dirs[i] for i in order]  # InfoRL seeds first, in the order given
  table = seed_table(run_dirs, command)
  _print_table(table)
  if a.results:
    readme = (
      a.readme
      if a.readme is not None
      else ("README.md" if os.path.normpath(a.results) == "results" else "")
    )
    ship(sweep_dir, run_dirs, a.results, command, readme)
  return 0


if __name__ == "__main__":
  sys.exit(main())
