"""Exported run directories: small params-only checkpoints that load and evaluate but refuse
to resume."""

import json

import jax
import numpy as np
import pytest

import inforl_jax
from inforl_jax import checkpoint
from inforl_jax.config import ConfigError
from inforl_jax.export import code_reflected, export_run, reflect_code
from inforl_jax.training import make_learner

from test_training import toy_config


@pytest.fixture(scope="module")
def toy_run(tmp_path_factory):
  """A trained toy run (continuous code), shared by the tests that only read it."""
  out = tmp_path_factory.mktemp("toy")
  return inforl_jax.train(toy_config(out=str(out), run_name="src"), quiet=True,
                          evaluate=False)["run_dir"]


def test_export_keeps_the_networks_and_refuses_resume(toy_run, tmp_path):
  src = toy_run
  dst = export_run(src, str(tmp_path / "dst"))
  _, full = inforl_jax.load(src)
  _, lean = inforl_jax.load(dst)
  for a, b in ((full.params, lean.params), (full.posterior_params, lean.posterior_params),
               (full.obs_stats, lean.obs_stats)):
    assert all(np.array_equal(x, y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b),
                                                    strict=True))
  assert int(lean.iteration) == int(full.iteration)
  assert checkpoint.is_params_only(f"{dst}/checkpoints")
  with pytest.raises(checkpoint.CheckpointError, match="resume the original run"):
    inforl_jax.train(resume=dst, quiet=True)
  with pytest.raises(ConfigError, match="already holds a run"):
    export_run(src, dst)
  with pytest.raises(ConfigError, match="not a run directory"):
    export_run(str(tmp_path / "nothing"), str(tmp_path / "x"))


def test_keep_checkpoints_zero_keeps_every_step_and_export_picks_one(tmp_path):
  five = 16 * 2 * 4 * 5  # toy_config's steps per iteration, five iterations
  some = inforl_jax.train(toy_config(out=str(tmp_path), run_name="some", total_steps=five),
                          quiet=True, evaluate=False)["run_dir"]
  assert checkpoint.all_steps(f"{some}/checkpoints") == [3, 4, 5]  # the default keeps 3
  every = inforl_jax.train(toy_config(out=str(tmp_path), run_name="all", total_steps=five,
                                      keep_checkpoints=0), quiet=True, evaluate=False)["run_dir"]
  assert checkpoint.all_steps(f"{every}/checkpoints") == [1, 2, 3, 4, 5]
  early = export_run(every, str(tmp_path / "at2"), step=2)
  _, at2 = inforl_jax.load(early)
  _, last = inforl_jax.load(every)
  assert int(at2.iteration) == 2 and int(last.iteration) == 5
  assert not all(np.array_equal(x, y) for x, y in zip(jax.tree.leaves(at2.params),
                                                      jax.tree.leaves(last.params), strict=True))
  # the export says what iteration 2's run was: its metrics, budget and share of the wall-clock
  rows = [json.loads(line) for line in open(f"{early}/metrics.jsonl")]
  assert [r["iteration"] for r in rows] == [1, 2]
  assert json.load(open(f"{early}/config.json"))["total_steps"] == 2 * 16 * 2 * 4
  full, cut = (json.load(open(f"{d}/run_info.json"))["sessions"] for d in (every, early))
  assert len(cut) == 1 and cut[0]["iteration"] == 2 and cut[0]["wall_s_estimated"]
  assert cut[0]["wall_s"] == pytest.approx(full[0]["wall_s"] * 2 / 5)
  # trained on in a second session: an iteration the first ended at keeps that session whole
  inforl_jax.train(resume=every, quiet=True, evaluate=False, total_steps=16 * 2 * 4 * 7)
  at5 = export_run(every, str(tmp_path / "at5"), step=5)
  assert json.load(open(f"{at5}/run_info.json"))["sessions"] == full
  assert [json.loads(line)["iteration"] for line in open(f"{at5}/metrics.jsonl")] == [1, 2, 3, 4, 5]
  with pytest.raises(checkpoint.CheckpointError, match=r"iteration 8 .* holds \[1, 2, 3, 4, 5, 6, 7\]"):
    export_run(every, str(tmp_path / "at8"), step=8)
  assert not (tmp_path / "at8").exists()  # nothing written for a step that is not there
  with pytest.raises(inforl_jax.ConfigError, match="keep_checkpoints"):
    toy_config(keep_checkpoints=-1).resolved()


def test_reflect_code_reverses_the_code_and_nothing_else(toy_run, tmp_path):
  dst = export_run(toy_run, str(tmp_path / "reflected"), reflect=True)
  learner, ts = inforl_jax.load(toy_run)
  _, ref = inforl_jax.load(dst)
  nets, prior = learner.networks, learner.prior
  k_obs, k_act, k_code = jax.random.split(jax.random.PRNGKey(0), 3)
  obs = jax.random.normal(k_obs, (32, nets.obs_size))
  act = jax.random.normal(k_act, (32, nets.action_size))
  code = jax.random.uniform(k_code, (32, prior.size), minval=-0.25, maxval=1.25)
  # the reflected agent at c is the trained one at 1 - c
  for a, b in zip(nets.policy_dist(ts.params, obs, prior.encode(code)),
                  nets.policy_dist(ref.params, obs, prior.encode(1.0 - code)), strict=True):
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
  np.testing.assert_allclose(nets.value_fn(ts.params, obs, prior.encode(code)),
                             nets.value_fn(ref.params, obs, prior.encode(1.0 - code)),
                             rtol=1e-5, atol=1e-5)
  np.testing.assert_allclose(nets.posterior_fn(ref.posterior_params, obs, act),
                             1.0 - nets.posterior_fn(ts.posterior_params, obs, act), atol=1e-5)
  # ... and not the same agent (the code matters to an untrained-but-random policy)
  loc_same_code = nets.policy_dist(ref.params, obs, prior.encode(code))[0]
  assert not np.allclose(loc_same_code, nets.policy_dist(ts.params, obs, prior.encode(code))[0])
  assert code_reflected(dst) and not code_reflected(toy_run)
  assert not (tmp_path / "reflected" / "eval").exists()  # src's evaluation is of other networks
  twice = export_run(dst, str(tmp_path / "twice"), reflect=True)
  _, back = inforl_jax.load(twice)
  np.testing.assert_allclose(nets.policy_dist(back.params, obs, prior.encode(code))[0],
                             nets.policy_dist(ts.params, obs, prior.encode(code))[0], atol=1e-6)
  assert not code_reflected(twice)


@pytest.mark.parametrize("kw, match", [
    (dict(latent="categorical", latent_dim=3), "continuous, non-circular"),
    (dict(circular_code=True), "continuous, non-circular"),
    (dict(posterior_monotone=True, posterior_action=False), "monotone"),
])
def test_reflect_code_refuses_codes_it_cannot_reverse(kw, match):
  learner = make_learner(toy_config(**kw), data_parallel=False)
  with pytest.raises(ConfigError, match=match):
    reflect_code(learner, None)
