"""Export a run directory for shipping (e.g. `results/<env>/`): its config, metrics, run info
and evaluation, and a checkpoint of the trained networks and observation statistics only (no
optimizer state: a third of the size, enough for `inforl_jax.evaluate`, not for `--resume`).

    python -m inforl_jax.export runs/ant_direction-sweep/s0-pw3 results/ant_direction
    python -m inforl_jax.export runs/walker2d_speed-sweep/s0-pw20 results/walker2d_speed --reflect-code

`--reflect-code` exports the same agent with its continuous code read the other way round,
c -> 1 - c: a larger code then means what a smaller one did. The objective is symmetric under
that map (a Uniform(0, 1) prior, a squared error), so which way a trained code runs is chance;
this picks it after training, as the best assignment does for categorical codes. Exact up to
float rounding: the code columns of the policy's and value's first layers change sign (the
networks read 2c - 1) and Q''s last layer predicts 1 - c.
"""

from __future__ import annotations

import json
import os
import shutil
import sys

from inforl_jax import checkpoint
from inforl_jax.config import ConfigError

COPIED = ("config.json", "metrics.jsonl", "run_info.json", "warm_start.json")


def export_run(src: str, dst: str, *, with_eval: bool = True, step: int | None = None,
               reflect: bool = False) -> str:
  """Writes `dst` (which must not hold a run yet) from run directory `src`'s last checkpoint
  (or that of iteration `step`, whose networks then differ from `src/eval`'s: not copied);
  `reflect`: with the code reversed (`reflect_code`; `src/eval` is not copied either).
  Returns `dst`."""
  from inforl_jax.training import load
  if not os.path.isfile(os.path.join(src, "config.json")):
    raise ConfigError(f"{src} is not a run directory (no config.json)")
  if os.path.exists(os.path.join(dst, "config.json")):
    raise ConfigError(f"{dst} already holds a run: remove it first")
  learner, ts = load(src, step)  # fails with CheckpointError before anything is written
  if reflect:
    ts = reflect_code(learner, ts)
  os.makedirs(dst, exist_ok=True)
  for name in COPIED:
    if os.path.exists(os.path.join(src, name)):
      shutil.copy2(os.path.join(src, name), os.path.join(dst, name))
  if step is not None:
    _cut_at(dst, int(ts.iteration), learner.config.steps_per_iteration)
  if reflect:
    _mark_reflected(dst)
  checkpoint.save_params_only(os.path.join(dst, "checkpoints"), ts)
  if with_eval and step is None and not reflect and os.path.isdir(os.path.join(src, "eval")):
    shutil.copytree(os.path.join(src, "eval"), os.path.join(dst, "eval"), dirs_exist_ok=True)
  return dst


def reflect_code(learner, ts):
  """`ts` with its continuous code reversed: the returned networks at code c act, value and
  predict as `ts`'s at 1 - c (Q' predicting 1 - its old prediction). Raises ConfigError for
  codes without that symmetry in this form (categorical, circular) or a monotone Q' (whose
  orientation training fixed: reversed, it would decrease)."""
  import jax.numpy as jnp
  cfg, prior, nets = learner.config, learner.prior, learner.networks
  if prior.kind != "continuous" or prior.circular:
    raise ConfigError("--reflect-code needs a continuous, non-circular code (categorical codes "
                      "are matched to outcomes by the evaluation's best assignment)")
  if cfg.posterior_monotone:
    raise ConfigError("--reflect-code: this run's Q' is monotone, so its code already runs "
                      "the way training fixed; export it without --reflect-code")

  def first_layer_flipped(p: dict) -> dict:
    # the networks read [obs, 2c - 1]; 2(1 - c) - 1 = -(2c - 1)
    layers = dict(p["params"])
    k = jnp.asarray(layers["Dense_0"]["kernel"])
    layers["Dense_0"] = {**layers["Dense_0"], "kernel": k.at[nets.obs_size:].multiply(-1.0)}
    return {**p, "params": layers}

  layers = dict(ts.posterior_params["params"])
  last = f"Dense_{len(nets.posterior.hidden)}"
  layers[last] = {"kernel": -jnp.asarray(layers[last]["kernel"]),
                  "bias": 1.0 - jnp.asarray(layers[last]["bias"])}
  params = ts.params.replace(policy=first_layer_flipped(ts.params.policy),
                             value=first_layer_flipped(ts.params.value))
  return ts.replace(params=params, posterior_params={**ts.posterior_params, "params": layers})


def code_reflected(run_dir: str) -> bool:
  """Whether `run_dir` was exported with its code reversed (`--reflect-code`)."""
  from inforl_jax.training import read_run_info
  return bool(read_run_info(run_dir).get("code_reflected", False))


def _mark_reflected(dst: str) -> None:
  from inforl_jax.training import read_run_info
  info = read_run_info(dst)
  info["code_reflected"] = not info.get("code_reflected", False)  # reflected twice: as trained
  with open(os.path.join(dst, "run_info.json"), "w") as f:
    json.dump(info, f, indent=1)


def _cut_at(dst: str, iteration: int, steps_per_iteration: int) -> None:
  """Makes an export of an earlier iteration say what that iteration's run was: metrics rows up
  to it, the budget it had reached, and the training sessions that led there. A session that
  went on past it counts with the share of its wall-clock of the iterations it ran up to it,
  marked `wall_s_estimated` (only its end was timed)."""
  path = os.path.join(dst, "metrics.jsonl")
  if os.path.exists(path):
    with open(path) as f:
      rows = [line for line in f if line.strip() and json.loads(line)["iteration"] <= iteration]
    with open(path, "w") as f:
      f.writelines(rows)
  path = os.path.join(dst, "config.json")
  with open(path) as f:
    cfg = json.load(f)
  cfg["total_steps"] = iteration * steps_per_iteration
  with open(path, "w") as f:
    json.dump(cfg, f, indent=2)
  path = os.path.join(dst, "run_info.json")
  if not os.path.exists(path):
    return
  with open(path) as f:
    info = json.load(f)
  kept, start = [], 0
  for sess in info.get("sessions", []):
    end = sess.get("iteration", 0)
    if end <= iteration:
      kept.append(sess)
    elif start < iteration:
      frac = (iteration - start) / (end - start)
      part = {**sess, "iteration": iteration, "env_steps": iteration * steps_per_iteration,
              "wall_s_estimated": True}
      for k in ("wall_s", "wall_s_with_compile"):
        if k in sess:
          part[k] = sess[k] * frac
      kept.append(part)
    start = end
  info["sessions"] = kept
  info["exported_iteration"] = iteration
  with open(path, "w") as f:
    json.dump(info, f, indent=1)


def main(argv=None) -> int:
  import argparse

  from inforl_jax.logger import err
  p = argparse.ArgumentParser(prog="python -m inforl_jax.export",
                              description=__doc__.split("\n\n")[0])
  p.add_argument("src")
  p.add_argument("dst")
  p.add_argument("--no-eval", action="store_true", help="don't copy src/eval")
  p.add_argument("--step", type=int, default=None,
                 help="export the checkpoint of this iteration, not the last (a run trained "
                      "with --keep-checkpoints 0 keeps them all)")
  p.add_argument("--reflect-code", action="store_true",
                 help="export with the continuous code read the other way round, c -> 1 - c (exact; "
                      "the objective is symmetric under it, so the trained direction is chance)")
  args = p.parse_args(argv)
  try:
    export_run(args.src, args.dst, with_eval=not args.no_eval, step=args.step,
               reflect=args.reflect_code)
  except (ConfigError, checkpoint.CheckpointError) as e:
    err(str(e))
    return 2
  print(f"exported {args.src} -> {args.dst}")
  return 0


if __name__ == "__main__":
  sys.exit(main())
