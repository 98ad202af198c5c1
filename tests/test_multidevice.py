"""Data parallelism over 4 forced CPU devices, in a subprocess (the device count is fixed when
jax starts): same results as 1 device for the same total batch, a real partitioned program, and
checkpoints written from sharded state that restore and resume on 1 device."""

import json
import os
import shutil
import subprocess
import sys

import jax
import numpy as np
import pytest

import inforl_jax
from inforl_jax import checkpoint

HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.fixture(scope="module")
def four_devices(tmp_path_factory):
  out = tmp_path_factory.mktemp("multi")
  env = dict(os.environ)
  env["XLA_FLAGS"] = (
    env.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4"
  ).strip()
  env["JAX_PLATFORMS"] = "cpu"
  proc = subprocess.run(
    [sys.executable, os.path.join(HERE, "multidevice_check.py"), str(out)],
    env=env,
    capture_output=True,
    text=True,
    timeout=900,
  )
  lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
  assert proc.returncode == 0 and lines, proc.stdout[-3000:] + proc.stderr[-3000:]
  return json.loads(lines[-1][len("RESULT ") :])


def test_four_devices_match_one_device(four_devices):
  r = four_devices
  assert r["devices"] == 4
  assert r["max_param_diff"] < 1e-4 and r["max_posterior_diff"] < 1e-4
  f4, f1 = r["final"]["4"], r["final"]["1"]
  for k in ("episode_return", "policy_loss", "posterior_loss", "value_loss"):
    assert np.isclose(f4[k], f1[k], rtol=1e-3, atol=1e-5), (k, f4[k], f1[k])
  assert r["sweep_return_diff"] < 1e-3


def test_the_program_is_partitioned(four_devices):
  assert four_devices["env_shard_shape"] == [4, 2]  # 16 envs x 2 obs split 4 ways
  assert four_devices["all_reduce"]


def test_indivisible_batch_is_a_clear_error(four_devices):
  msg = four_devices["indivisible_error"]
  assert msg and "num_envs (6)" in msg and "--num-devices 1" in msg


def test_sharded_checkpoint_restores_and_resumes_on_one_device(four_devices, tmp_path):
  assert jax.device_count() == 1
  run = tmp_path / "resumed"
  shutil.copytree(four_devices["run_dir_4"], run)
  _, ts = inforl_jax.load(str(run))
  loaded = np.concatenate([np.ravel(np.asarray(x)) for x in jax.tree.leaves(ts.params)])
  assert np.allclose(loaded, four_devices["params_1"], atol=1e-4)
  # Drop the last checkpoint and resume the 4-device run here, on one device.
  last = checkpoint.latest_step(str(run / "checkpoints"))
  shutil.rmtree(run / "checkpoints" / str(last))
  summary = inforl_jax.train(resume=str(run), quiet=True, evaluate=False, num_devices=0)
  assert summary["final"]["iteration"] == last
  assert checkpoint.latest_step(str(run / "checkpoints")) == last
