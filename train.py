"""Train InfoRL from the command line.

    python train.py --env ant_direction                  # env's preset for this machine
    python train.py --env walker2d_speed --posterior-weight 0   # plain PPO baseline
    python train.py --resume runs/ant_direction-20260101-120000

Every `inforl_jax.Config` field is a flag (`--field-name`); unset flags take the env's preset for
the device (GPU: paper scale; CPU: a reduced preset that finishes in about 15 minutes).
"""

from __future__ import annotations

import argparse
import os
import sys


def build_parser():
  from inforl_jax.cli import add_config_args
  p = argparse.ArgumentParser(description="Train InfoRL (PPO + latent code + posterior reward) "
                              "on an MJX env.")
  add_config_args(p)
  p.add_argument("--resume", metavar="RUN_DIR", default=None,
                 help="continue RUN_DIR from its last checkpoint (its config.json is used; "
                 "only --num-devices may change, e.g. to resume on fewer GPUs, and "
                 "--total-steps, to train a run on to a larger budget)")
  p.add_argument("--no-eval", action="store_true", help="skip the evaluation at the end")
  p.add_argument("--quiet", action="store_true", help="no progress lines")
  return p


def main(argv=None) -> int:
  parser = build_parser()
  args = parser.parse_args(argv)
  if args.device == "cpu":
    os.environ["JAX_PLATFORMS"] = "cpu"  # must precede jax's backend start


  import inforl_jax
  inforl_jax.initialize_distributed()  # a multi-host job, if the environment describes one
  from inforl_jax.checkpoint import CheckpointError
  from inforl_jax.config import ConfigError
  from inforl_jax.logger import err

  try:
    if args.resume:
      inforl_jax.train(resume=args.resume, quiet=args.quiet, evaluate=not args.no_eval,
                       num_devices=args.num_devices, total_steps=args.total_steps)
      return 0
    from inforl_jax.cli import config_from_args
    cfg = config_from_args(args)
    inforl_jax.train(cfg, quiet=args.quiet, evaluate=not args.no_eval)
  except (ConfigError, CheckpointError) as e:
    err(str(e))
    return 2
  except KeyboardInterrupt:
    err("interrupted; checkpoints written so far are kept (continue with --resume RUN_DIR)")
    return 130
  return 0


if __name__ == "__main__":
  sys.exit(main())
