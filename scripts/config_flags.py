"""Print a run's config.json as `python -m inforl_jax.sweep` flags, to train the same config on
another device (e.g. a CPU-trained result again on the GPU: scripts/gpu_results.sh G).

Usage: python scripts/config_flags.py RUN_DIR [--except FIELD ...]
Fields that say where and how a run is kept (out, run_name, device, logging and checkpoint
cadence) are left out, and so are the ones named after --except (e.g. the sweep's grid fields,
seed and posterior_weight, which the sweep takes as --seeds / --posterior-weights)."""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys

_WHERE_AND_HOW_KEPT = ("out", "run_name", "device", "num_devices", "log_every", "checkpoint_every",
                       "keep_checkpoints", "eval_episodes")


def training_fields(config: dict, skip: tuple[str, ...] = ()) -> dict:
  """The fields of a config.json that say how it trains: what `flags` passes on."""
  return {name: value for name, value in config.items()
          if name not in _WHERE_AND_HOW_KEPT and name not in skip and value not in (None, "")}


def flags(config: dict, skip: tuple[str, ...] = ()) -> list[str]:
  out: list[str] = []
  for name, value in training_fields(config, skip).items():
    out.append("--" + name.replace("_", "-"))
    if isinstance(value, bool):
      out.append("true" if value else "false")
    elif isinstance(value, list):
      out.extend(str(v) for v in value)
    else:
      out.append(str(value))
  return out


def main(argv: list[str] | None = None) -> None:
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("run_dir")
  p.add_argument("--except", dest="skip", nargs="*", default=[], metavar="FIELD")
  args = p.parse_args(argv)
  path = os.path.join(args.run_dir, "config.json")
  try:
    with open(path) as f:
      config = json.load(f)
  except (OSError, json.JSONDecodeError) as e:
    sys.exit(f"error: cannot read {path} ({e}); pass a run or results directory")
  print(shlex.join(flags(config, tuple(args.skip))))


if __name__ == "__main__":
  main()
