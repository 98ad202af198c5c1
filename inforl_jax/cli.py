"""Shared command-line plumbing: every `Config` field as a flag, and the preset resolution
used by `train.py` and `python -m inforl_jax.sweep`."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect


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


def add_config_args(p: argparse.ArgumentParser) -> None:
  """One `--field-name` flag per `Config` field, default None (= the env's preset)."""
  from inforl_jax.config import Config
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


def config_from_args(args: argparse.Namespace):
  """The resolved config of the flags that were given over the env's preset for this device;
  prints which preset applies."""
  import jax

  import inforl_jax
  user = {f.name: (tuple(getattr(args, f.name)) if isinstance(getattr(args, f.name), list)
                   else getattr(args, f.name))
          for f in dataclasses.fields(inforl_jax.Config) if getattr(args, f.name) is not None}
  env = user.pop("env", inforl_jax.Config.env)
  backend = inforl_jax.select_device(user.get("device", "auto"))
  # `device` is both config_for's preset selector and a Config field: pass it once, as the field.
  device = user.pop("device", None)
  cfg = inforl_jax.config_for(env, backend, **user)
  cfg = (cfg if device is None else cfg.replace(device=device)).resolved()
  if backend == "cpu":
    print(f"no GPU: using the reduced CPU preset for {env} ({cfg.num_envs} envs, "
          f"{cfg.total_steps:,} steps; pass --num-envs/--total-steps to change it)", flush=True)
  else:
    print(f"device: {jax.devices()[0].device_kind} x{jax.device_count()}; {env}, "
          f"{cfg.num_envs} envs, {cfg.total_steps:,} steps", flush=True)
  return cfg
