"""Command-line plumbing: every `Config` field as a flag, the preset resolution shared by
`train.py` and `python -m inforl_jax.sweep`, and `train.py`'s `main`."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import sys

import jax

from envs_mjx.physics import IMPLEMENTATIONS
from inforl_jax import checkpoint, config, parallel, training
from inforl_jax.config import Config, ConfigError
from inforl_jax.logger import err
from inforl_jax.presets import POSTERIORS, config_for


def _field_docs() -> dict[str, str]:
  """Attribute docstrings of Config's fields, read from its source (they are not kept at
  runtime)."""
  tree = ast.parse(inspect.getsource(config.Config))
  docs, body = {}, tree.body[0].body
  for node, nxt in zip(body, body[1:], strict=False):
    if (
      isinstance(node, ast.AnnAssign)
      and isinstance(nxt, ast.Expr)
      and isinstance(nxt.value, ast.Constant)
      and isinstance(nxt.value.value, str)
    ):
      docs[node.target.id] = " ".join(nxt.value.value.split())
  return docs


def _parse_bool(s: str) -> bool:
  if s.lower() in ("1", "true", "yes", "on"):
    return True
  if s.lower() in ("0", "false", "no", "off"):
    return False
  raise argparse.ArgumentTypeError(f"expected true/false, got {s!r}")


def add_config_args(p: argparse.ArgumentParser) -> None:
  """One `--field-name` flag per `Config` field, default None (= the env's recipe), and
  `--posterior {recipe,paper}`."""
  p.add_argument(
    "--posterior",
    choices=POSTERIORS,
    default="recipe",
    help="recipe: the env's recipe (see the README's paper-vs-recipe table); paper: "
    "the paper's Q'(s, a) on the whole observation and the action, and its reward",
  )
  docs = _field_docs()
  for f in dataclasses.fields(Config):
    flag = "--" + f.name.replace("_", "-")
    kw: dict = {"default": None, "dest": f.name}
    if f.type in ("bool", bool):
      kw["type"] = _parse_bool
      kw["metavar"] = "BOOL"
    elif f.type.startswith("tuple"):
      kw["type"] = int
      kw["nargs"] = "+"
    else:
      kw["type"] = {"int": int, "float": float, "str": str}[f.type]
    if f.name == "latent":
      kw["choices"] = ["auto", *config.LATENT_TYPES]
    if f.name == "device":
      kw["choices"] = ["auto", "gpu", "cpu"]
    if f.name == "physics":
      kw["choices"] = list(IMPLEMENTATIONS)
    text = docs.get(f.name, "") + f" (default: {f.default})"
    p.add_argument(flag, **kw, help=text.replace("%", "%%"))


def config_from_args(args: argparse.Namespace, lambdas=None) -> Config:
  """The resolved config of the flags that were given over the env's recipe (`--posterior`);
  prints the device, the budget and lambda (`lambdas`, a sweep's values, if given)."""
  user = {
    f.name: (tuple(v) if isinstance(v, list) else v)
    for f in dataclasses.fields(Config)
    if (v := getattr(args, f.name)) is not None
  }
  env = user.pop("env", Config.env)
  cfg = config_for(env, args.posterior, **user).resolved()
  parallel.select_device(cfg.device)
  print(
    f"{env} ({args.posterior} posterior): {cfg.num_envs} envs, {cfg.total_steps:,} steps, "
    f"lambda {', '.join(f'{w:g}' for w in (lambdas or [cfg.posterior_weight]))}, "
    f"on {jax.devices()[0].device_kind} x{jax.device_count()}",
    flush=True,
  )
  return cfg


def train_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(
    prog="train.py",
    description="Train InfoRL (PPO + latent code + posterior reward) on an "
    "MJX env. Flags you don't give take the env's preset for this device.",
  )
  add_config_args(p)
  p.add_argument(
    "--resume",
    metavar="RUN_DIR",
    default=None,
    help="continue RUN_DIR from its last checkpoint (its config.json is used; "
    "only --num-devices may change, e.g. to resume on fewer GPUs, and "
    "--total-steps, to train a run on to a larger budget)",
  )
  p.add_argument("--no-eval", action="store_true", help="skip the evaluation at the end")
  p.add_argument("--quiet", action="store_true", help="no progress lines")
  return p


def train_main(argv=None) -> int:
  """`python train.py ...`: exit code 0, or 2 with one `error:` line for bad input."""
  args = train_parser().parse_args(argv)
  if args.device == "cpu":
    jax.config.update("jax_platforms", "cpu")  # before the first computation starts a backend
  parallel.initialize_distributed()  # a multi-host job, if the environment describes one
  try:
    if args.resume:
      training.train(
        resume=args.resume,
        quiet=args.quiet,
        evaluate=not args.no_eval,
        num_devices=args.num_devices,
        total_steps=args.total_steps,
      )
    else:
      training.train(config_from_args(args), quiet=args.quiet, evaluate=not args.no_eval)
  except (ConfigError, checkpoint.CheckpointError) as e:
    err(str(e))
    return 2
  except KeyboardInterrupt:
    err("interrupted; checkpoints written so far are kept (continue with --resume RUN_DIR)")
    return 130
  return 0


if __name__ == "__main__":
  sys.exit(train_main())
