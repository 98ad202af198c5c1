"""Train InfoRL from the command line.

    python train.py --env ant_direction                  # the env's preset for this machine
    python train.py --env walker2d_speed --posterior-weight 0   # plain PPO baseline
    python train.py --resume runs/ant_direction-20260101-120000

Every `inforl_jax.Config` field is a flag (`--field-name`); `python train.py --help` lists them.
"""

import sys

from inforl_jax.cli import train_main

if __name__ == "__main__":
  sys.exit(train_main())
