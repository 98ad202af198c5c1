"""Run by tests/test_multidevice.py in a fresh process with 4 forced CPU devices
(`XLA_FLAGS=--xla_force_host_platform_device_count=4`): trains the same toy config on 4 devices
and on 1, sweeps on 4 devices, and prints what the test compares, as one JSON line. (Run as a
script, its own folder, tests/, is on the path: conftest registers the toy env.)"""

import json
import sys

import jax
import numpy as np

import inforl_jax
from inforl_jax.config import ConfigError
from inforl_jax.learner import make_learner

from conftest import toy_config


def flat(tree):
  return np.concatenate([np.ravel(np.asarray(x)) for x in jax.tree.leaves(tree)])


def main(out: str) -> None:
  assert jax.device_count() == 4, jax.devices()
  result = {"devices": jax.device_count()}
  runs = {}
  for n in (4, 1):
    cfg = toy_config(num_devices=n, out=out, run_name=f"d{n}")
    summary = inforl_jax.train(cfg, quiet=True, evaluate=False)
    _, ts = inforl_jax.load(summary["run_dir"])
    runs[n] = {
      "final": summary["final"],
      "params": flat(ts.params),
      "posterior": flat(ts.posterior_params),
      "run_dir": summary["run_dir"],
    }
  result["max_param_diff"] = float(np.max(np.abs(runs[4]["params"] - runs[1]["params"])))
  result["max_posterior_diff"] = float(np.max(np.abs(runs[4]["posterior"] - runs[1]["posterior"])))
  result["final"] = {n: runs[n]["final"] for n in runs}
  result["run_dir_4"] = runs[4]["run_dir"]
  result["params_1"] = runs[1]["params"].tolist()

  # The program really is partitioned: env state split 4 ways, gradients all-reduced.
  learner = make_learner(toy_config(num_devices=4))
  par = learner.parallel
  key = jax.random.PRNGKey(0)
  sh = par.state_shardings(jax.eval_shape(learner.init, key))
  ts = jax.jit(learner.init, out_shardings=sh)(key)
  hyper = inforl_jax.Hyper.from_config(learner.config)
  run = jax.jit(
    lambda t, k: learner.run(t, k, hyper, 1),
    in_shardings=(sh, par.replicated),
    out_shardings=(sh, par.replicated),
  )
  hlo = run.lower(ts, key).compile().as_text()
  new_ts, _ = run(ts, key)
  result["env_shard_shape"] = list(
    new_ts.env_state.obs.sharding.shard_shape(new_ts.env_state.obs.shape)
  )
  result["all_reduce"] = "all-reduce" in hlo

  rows4, rows1 = (
    inforl_jax.sweep(
      toy_config(num_devices=n),
      seeds=[0],
      posterior_weight=[0.0, 1.0],
      out=out,
      name=f"sweep{n}",
      quiet=True,
    )
    for n in (4, 1)
  )
  result["sweep_return_diff"] = max(
    abs(a["episode_return"] - b["episode_return"]) for a, b in zip(rows4, rows1, strict=True)
  )
  try:
    make_learner(toy_config(num_envs=6, batch_size=6, num_devices=4))
    result["indivisible_error"] = None
  except ConfigError as e:
    result["indivisible_error"] = str(e)
  print("RESULT " + json.dumps(result))


if __name__ == "__main__":
  main(sys.argv[1])
