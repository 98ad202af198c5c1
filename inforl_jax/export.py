"""Export a run directory for shipping (e.g. `results/<env>/`): its config, metrics, run info
and evaluation, and a checkpoint of the trained networks and observation statistics only (no
optimizer state: a third of the size, enough for `inforl_jax.evaluate`, not for `--resume`).

    python -m inforl_jax.export runs/ant_direction-sweep/s0-pw3 exported/ant_direction
    python -m inforl_jax.export RUN_DIR DEST --step 1200     # an earlier checkpoint
"""

from __future__ import annotations

import argparse
import sys

from inforl_jax import checkpoint, rundir
from inforl_jax.config import ConfigError
from inforl_jax.logger import err


def export_run(src: str, dst: str, *, with_eval: bool = True, step: int | None = None) -> str:
  """Writes `dst` (which must not hold a run yet) from run directory `src`'s last checkpoint
  (or that of iteration `step`, whose networks then differ from `src/eval`'s: not copied).
  Returns `dst`."""
  rundir.require(src, "export")
  if rundir.is_run_dir(dst):
    raise rundir.RunDirError(f"{dst} already holds a run: remove it first")
  learner, ts = rundir.load(src, step)  # fails with CheckpointError before anything is written
  rundir.copy_records(src, dst)
  if step is not None:
    rundir.cut_records(dst, int(ts.iteration), learner.config.steps_per_iteration)
  checkpoint.save_params_only(rundir.checkpoints(dst), ts)
  if with_eval and step is None:
    rundir.copy_eval(src, dst)
  return dst


def main(argv=None) -> int:
  p = argparse.ArgumentParser(
    prog="python -m inforl_jax.export", description=__doc__.split("\n\n")[0]
  )
  p.add_argument("src")
  p.add_argument("dst")
  p.add_argument("--no-eval", action="store_true", help="don't copy src/eval")
  p.add_argument(
    "--step",
    type=int,
    default=None,
    help="export the checkpoint of this iteration, not the last (a run trained "
    "with --keep-checkpoints 0 keeps them all)",
  )
  args = p.parse_args(argv)
  try:
    export_run(args.src, args.dst, with_eval=not args.no_eval, step=args.step)
  except (ConfigError, checkpoint.CheckpointError) as e:
    err(str(e))
    return 2
  print(f"exported {args.src} -> {args.dst}")
  return 0


if __name__ == "__main__":
  sys.exit(main())
