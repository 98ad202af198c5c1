"""Command line of the evaluation (`inforl_jax.evaluation`):

    python -m inforl_jax.evaluate RUN_DIR [--episodes N] [--stochastic] [--episode-length T]
                                          [--seed S] [--video] [--out DIR]

writes RUN_DIR/eval/: evaluation.json (every number behind the figures) and the paper's figures.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from inforl_jax.checkpoint import CheckpointError
from inforl_jax.evaluation import evaluate_run
from inforl_jax.evaluation.analysis import MI_BINS
from inforl_jax.logger import err


def _parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(
    prog="python -m inforl_jax.evaluate",
    description="Interpretability evaluation of a run: code sweeps, figures (paper figs. 3-6) "
    "and evaluation.json in RUN_DIR/eval.",
  )
  p.add_argument("run_dir", help="run directory (config.json + checkpoints/)")
  p.add_argument(
    "--episodes",
    type=int,
    default=None,
    help="episodes per code (default 10 for continuous, 100 for categorical codes)",
  )
  p.add_argument(
    "--stochastic", action="store_true", help="sample actions (default: deterministic policy mean)"
  )
  p.add_argument(
    "--episode-length",
    type=int,
    default=None,
    help="steps per episode (default: the run's, at most the env's own limit)",
  )
  p.add_argument("--seed", type=int, default=None, help="PRNG seed (default: the run's)")
  p.add_argument(
    "--video",
    action="store_true",
    help="render one GIF per selected code with MuJoCo (skipped with a message "
    "when no OpenGL backend works)",
  )
  p.add_argument(
    "--video-codes",
    type=str,
    default=None,
    help="comma-separated codes to film (default 0,0.25,0.5,0.75,1 or every category)",
  )
  p.add_argument("--out", default=None, help="output directory (default RUN_DIR/eval)")
  p.add_argument(
    "--mi-bins",
    type=int,
    default=MI_BINS,
    help=f"bins of code and outcome for the mutual information (default {MI_BINS})",
  )
  p.add_argument(
    "--outcome-metric",
    default=None,
    help="score episodes by the final value of this env metric instead",
  )
  p.add_argument("--quiet", action="store_true", help="print nothing but errors")
  return p


def main(argv: Sequence[str] | None = None) -> int:
  a = _parser().parse_args(argv)
  for name in ("episodes", "episode_length", "mi_bins"):
    v = getattr(a, name)
    if v is not None and v < 1:
      err(f"--{name.replace('_', '-')} must be >= 1, got {v}")
      return 2
  try:
    codes = None if a.video_codes is None else [float(v) for v in a.video_codes.split(",")]
  except ValueError:
    err(f"--video-codes must be comma-separated numbers, got {a.video_codes!r}")
    return 2
  try:
    evaluate_run(
      a.run_dir,
      episodes=a.episodes,
      deterministic=not a.stochastic,
      episode_length=a.episode_length,
      seed=a.seed,
      video=a.video,
      video_codes=codes,
      out=a.out,
      mi_bins=a.mi_bins,
      outcome_metric=a.outcome_metric,
      quiet=a.quiet,
    )
  except (ValueError, CheckpointError) as e:  # ConfigError and RunDirError are ValueErrors
    err(str(e))
    return 2
  return 0


if __name__ == "__main__":
  sys.exit(main())
