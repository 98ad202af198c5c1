"""How long the README's two commands take on this machine, measured from a clean clone.

    python benchmarks/commands.py install test          # fresh venv, pip install, pytest
    python benchmarks/commands.py train --env ant_direction
    python benchmarks/commands.py train --env walker2d_speed --in-place --commit SHA \
        --device-dir gpu_h200                            # a machine without network (a GPU)

Each step runs in a clone of this repository's HEAD under a temporary directory (nothing of the
working tree is used), and its wall-clock goes into `benchmarks/results/<device>/commands.json`
(steps measured earlier are kept). `--in-place` runs `train` in this checkout with the Python
that runs this script (no clone, no install: for a machine that cannot install), and records
the commit the checkout is, which `--commit` names where it has no git history. `train` also
keeps the run's config, run_info and evaluation next to it (`default_<env>/`), so that what the
default command gave can be cited.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
KEPT = ("config.json", "run_info.json", "metrics.jsonl")


def _run(cmd: str, cwd: str) -> tuple[float, int, str]:
  t0 = time.perf_counter()
  p = subprocess.run(["bash", "-c", cmd], cwd=cwd, capture_output=True, text=True)
  return time.perf_counter() - t0, p.returncode, (p.stdout + p.stderr)[-3000:]


def _head(path: str) -> str:
  p = subprocess.run(["git", "rev-parse", "HEAD"], cwd=path, capture_output=True, text=True)
  return p.stdout.strip() if p.returncode == 0 else ""


def _machine() -> str:
  """The processor and its cores, and the GPU where there is one (nvidia-smi's name)."""
  where = f"{platform.machine()}, {os.cpu_count()} cores"
  smi = shutil.which("nvidia-smi")
  if smi:
    p = subprocess.run(
      [smi, "--query-gpu=name", "--format=csv,noheader"], capture_output=True, text=True
    )
    names = [n.strip() for n in p.stdout.splitlines() if n.strip()]
    if p.returncode == 0 and names:
      where += ", " + " + ".join(names)
  return where


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  p.add_argument("steps", nargs="+", choices=("install", "test", "train"))
  p.add_argument("--env", default="ant_direction", help="the env of `train`")
  p.add_argument("--device-dir", default="cpu_2core", help="folder under benchmarks/results/")
  p.add_argument(
    "--in-place", action="store_true", help="train in this checkout with this Python (no clone)"
  )
  p.add_argument("--commit", default="", help="with --in-place: the commit this checkout is")
  args = p.parse_args(argv)
  if args.in_place and args.steps != ["train"]:
    p.error("--in-place measures `train` only: install and test need a clean clone")
  out_dir = os.path.join(HERE, "results", args.device_dir)
  os.makedirs(out_dir, exist_ok=True)
  path = os.path.join(out_dir, "commands.json")
  record = json.load(open(path)) if os.path.exists(path) else {"steps": {}}
  work = tempfile.mkdtemp(prefix="inforl_commands_")
  venv = "python3 -m venv .venv && . .venv/bin/activate"

  def train(python: str, runs: str) -> str:
    return f"{python} train.py --env {args.env} --out {runs} --run-name default"

  if args.in_place:
    cwd = ROOT
    head = args.commit or _head(ROOT)
    if not head:
      p.error("this checkout has no git history: name its commit with --commit")
    dirty = subprocess.run(
      ["git", "status", "--porcelain", "--untracked-files=no"],
      cwd=ROOT,
      capture_output=True,
      text=True,
    )
    if dirty.returncode == 0 and dirty.stdout.strip():
      p.error("this checkout has uncommitted changes: commit them, so the timing names its code")
    # The run goes to a fresh folder outside the checkout, so none of it is overwritten.
    steps = {"train": train(shlex.quote(sys.executable), shlex.quote(os.path.join(work, "runs")))}
    run_root = work
  else:
    cwd = os.path.join(work, "repo")
    subprocess.run(["git", "clone", "-q", ROOT, cwd], check=True)
    head = _head(cwd)
    steps = {
      "install": f'{venv} && pip install -q -e ".[dev]"',
      "test": ". .venv/bin/activate && python -m pytest -q",
      "train": ". .venv/bin/activate && " + train("python", "runs"),
    }
    run_root = cwd
    if "install" not in args.steps:  # the other steps need the environment
      _run(steps["install"], cwd)
  for step in args.steps:
    print(f"{step} ...", flush=True)
    wall, rc, tail = _run(steps[step], cwd)
    print(f"{step}: {wall:.0f} s, exit {rc}", flush=True)
    entry = {
      "command": steps[step],
      "wall_s": round(wall, 1),
      "exit_code": rc,
      "commit": head,
      "machine": _machine(),
      "time": time.strftime("%Y-%m-%d %H:%M:%S"),
      "output_tail": tail[-1500:],
    }
    if step == "train":
      entry["env"] = args.env
      run = os.path.join(run_root, "runs", "default")
      kept = os.path.join(out_dir, f"default_{args.env}")
      shutil.rmtree(kept, ignore_errors=True)
      os.makedirs(os.path.join(kept, "eval"))
      for name in KEPT:
        if os.path.exists(os.path.join(run, name)):
          shutil.copy2(os.path.join(run, name), kept)
      ev = os.path.join(run, "eval", "evaluation.json")
      if os.path.exists(ev):
        shutil.copy2(ev, os.path.join(kept, "eval"))
    record["steps"][step if step != "train" else f"train_{args.env}"] = entry
    with open(path, "w") as f:
      json.dump(record, f, indent=1)
  shutil.rmtree(work, ignore_errors=True)
  return 0


if __name__ == "__main__":
  sys.exit(main())
