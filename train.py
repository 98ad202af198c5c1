"""Train InfoRL from the command line.

    python train.py --env ant_direction                  # env's preset for this machine
    python train.py --env walker2d_speed --posterior-weight 0   # plain PPO baseline
    python train.py --resume runs/ant_direction-20260101-120000

Every `inforl_jax.Config` field is a flag (`--field-name`); unset flags take the env's preset for
the device (GPU: paper scale; CPU: a reduced preset that finishes in about 15 minutes).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import os
import sys


def _field_docs() -> dict[str, str]:
  """Attribute docstrings of Config's fields, read from its source (they are not kept at
  runtime)."""
  from inforl_jax import config as config_mod
  tree = ast.parse(inspect.getsource(config_mod.Config))
  docs, body = {}, tree.body[0].body
  for node, nxt in zip(body, body[1:], strict=False):
    if (isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr)
        and isinstance(nxt.value, ast.Constant) and isinstance(nxt.value.value, str)):
      docs[node.target.id] = " ".join(nxt.value.value.split())
  return docs


def _parse_bool(s: str) -> bool:
  if s.lower() in ("1", "true", "yes", "on"):
    return True
  if s.lower() in ("0", "false", "no", "off"):
    return False
  raise argparse.ArgumentTypeError(f"expected true/false, got {s!r}")


def build_parser():
  from inforl_jax.config import Config
  p = argparse.ArgumentParser(description="Train InfoRL (PPO + latent code + posterior reward) "
                              "on an MJX env.", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
  docs = _field_docs()
  for f in dataclasses.fields(Config):
    flag = "--" + f.name.replace("_", "-")
    kw: dict = {"default": None, "dest": f.name, "help": docs.get(f.name, "") + f" (default: {f.default})"}
    if f.type in ("bool", bool):
      kw["type"] = _parse_bool
      kw["metavar"] = "BOOL"
    elif f.type.startswith("tuple"):
      kw["type"] = int
      kw["nargs"] = "+"
    else:
      kw["type"] = {"int": int, "float": float, "str": str}[f.type]
    if f.name == "latent":
      kw["choices"] = ["auto", "continuous", "categorical"]
    if f.name == "device":
      kw["choices"] = ["auto", "gpu", "cpu"]
    p.add_argument(flag, **{k: v for k, v in kw.items() if k != "help"}, help=kw["help"].replace("%", "%%"))
  p.add_argument("--resume", metavar="RUN_DIR", default=None,
                 help="continue RUN_DIR from its last checkpoint (its config.json is used)")
  p.add_argument("--no-eval", action="store_true", help="skip the evaluation at the end")
  p.add_argument("--quiet", action="store_true", help="no progress lines")
  return p


def main(argv=None) -> int:
  parser = build_parser()
  args = parser.parse_args(argv)
  if args.device == "cpu":
    os.environ["JAX_PLATFORMS"] = "cpu"  # must precede jax's backend start

  import jax

  import inforl_jax
  from inforl_jax.checkpoint import CheckpointError
  from inforl_jax.config import ConfigError
  from inforl_jax.logger import err

  try:
    if args.resume:
      inforl_jax.train(resume=args.resume, quiet=args.quiet, evaluate=not args.no_eval)
      return 0
    user = {f.name: (tuple(getattr(args, f.name)) if isinstance(getattr(args, f.name), list)
                     else getattr(args, f.name))
            for f in dataclasses.fields(inforl_jax.Config) if getattr(args, f.name) is not None}
    env = user.pop("env", inforl_jax.Config.env)
    backend = inforl_jax.select_device(user.get("device", "auto"))
    cfg = inforl_jax.config_for(env, backend, **user).resolved()
    if backend == "cpu":
      print(f"no GPU: using the reduced CPU preset for {env} ({cfg.num_envs} envs, "
            f"{cfg.total_steps:,} steps; pass --num-envs/--total-steps to change it)", flush=True)
    else:
      print(f"device: {jax.devices()[0].device_kind}; {env}, {cfg.num_envs} envs, "
            f"{cfg.total_steps:,} steps", flush=True)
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
