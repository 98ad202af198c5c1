"""MuJoCo Warp physics (`--physics warp`) against MJX's JAX implementation, on the CPU: the same
states and actions step alike, restarts and capacity overflows behave, and training, sweeps and
the evaluation run on Warp.

Each env's pair of implementations is built and compiled once (`_pair`) and shared by the tests
that step it."""

import functools
import json

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import envs_mjx
import inforl_jax
from envs_mjx import physics
from inforl_jax import rundir
from inforl_jax.config import ConfigError, PhysicsOverflowError
from inforl_jax.learner import make_learner
from inforl_jax.wrapper import restart, restart_fields

from conftest import TINY_NETS

pytestmark = pytest.mark.skipif(not physics.WARP_INSTALLED, reason="needs warp-lang")

WORLDS, STEPS = 4, 10
ENVS = ["ant_direction", "walker2d_speed", "humanoid_speed", "fetch_reach_2goal"]
TOLERANCE = {
  "ant_direction": 2e-4,
  "walker2d_speed": 1e-3,
  "humanoid_speed": 5e-4,
  "fetch_reach_2goal": 1e-4,
}
"""Max abs difference of observations, rewards and metrics over `STEPS` env steps of `WORLDS`
envs from the same reset keys with the same uniform random actions, without warmstart (see
`test_both_implementations_step_alike`). Measured, observations (the largest), with the tests'
XLA flags / the default ones: ant 9.2e-5 / 1.2e-4, walker 6.5e-4 / 4.3e-4, humanoid 1.3e-4 /
2.8e-4 (of observations up to 118), fetch 4.0e-5 / 4.3e-5 (m): float32 rounding growing along
the rollout (one step: ~1e-5)."""


def _without_warmstart(env):
  """`env` with the solver's warmstart off, rebuilt on its physics."""
  flags = int(env.sys.opt.disableflags) | int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
  env.sys = env.sys.tree_replace({"opt.disableflags": flags})
  physics.use_physics(env, env.physics)
  return env


@functools.cache
def _pair(name: str) -> dict:
  """{impl: (env, jitted vmapped step)} for `WORLDS` envs, warmstart off; and Warp's jitted
  vmapped reset (JAX resets with the session's compiled env: a reset runs no step, so the
  solver's warmstart does not enter it)."""
  out = {}
  for impl in physics.IMPLEMENTATIONS:
    env = _without_warmstart(envs_mjx.make(name, physics=impl, worlds=WORLDS))
    out[impl] = (env, jax.jit(jax.vmap(env.step)))
  out["warp_reset"] = jax.jit(jax.vmap(out["warp"][0].reset))
  return out


def _keys():
  return jax.random.split(jax.random.PRNGKey(0), WORLDS)


def _rollout(state, step, actions):
  states = [state]
  for a in actions:
    states.append(step(states[-1], a))
  return states


@pytest.mark.parametrize("name", ENVS)
def test_both_implementations_step_alike(name, compiled_env):
  """The same reset keys and actions give the same trajectories on both implementations, to
  `TOLERANCE`, with the solver's warmstart off in both: with it on, MJX's JAX solver (like
  MuJoCo's C one) starts from the cheaper of the warmstart and the unconstrained acceleration,
  MuJoCo Warp always from the warmstart, and with the envs' single Newton iteration that start
  decides the step. Measured with warmstart on, one env step from the same state: observations
  differ by up to 2-4 (ant, humanoid; velocities), 2.4 (walker) in the steps where the JAX
  solver took the unconstrained start, ~1e-5 where it took the warmstart; Fetch (no contacts
  in free motion, a converged solver) 7e-5. The Warp model carries the System's solver options
  (Brax's envs change them on the System only)."""
  pair = _pair(name)
  env_j, env_w = pair["jax"][0], pair["warp"][0]
  warp_opt = env_w._pipeline.model.opt
  for field in ("solver", "iterations", "ls_iterations", "disableflags", "timestep"):
    assert np.asarray(getattr(warp_opt, field)) == np.asarray(getattr(env_j.sys.opt, field)), field
  actions = jax.random.uniform(
    jax.random.PRNGKey(1), (STEPS, WORLDS, env_j.action_size), minval=-1, maxval=1
  )
  reset_j = compiled_env(name)[1]
  start_j = jax.tree.map(lambda *x: jnp.stack(x), *[reset_j(k) for k in _keys()])
  jax_states = _rollout(start_j, pair["jax"][1], actions)
  warp_states = _rollout(pair["warp_reset"](_keys()), pair["warp"][1], actions)
  tol = TOLERANCE[name]
  for k, (sj, sw) in enumerate(zip(jax_states, warp_states, strict=True)):
    np.testing.assert_allclose(sw.obs, sj.obs, rtol=0, atol=tol, err_msg=f"obs, step {k}")
    np.testing.assert_allclose(sw.reward, sj.reward, rtol=0, atol=tol, err_msg=f"step {k}")
    np.testing.assert_array_equal(sw.done, sj.done)
    assert set(sw.metrics) == set(sj.metrics)
    for m in sj.metrics:
      np.testing.assert_allclose(sw.metrics[m], sj.metrics[m], rtol=0, atol=tol, err_msg=m)
  np.testing.assert_array_equal(warp_states[-1].metrics[physics.OVERFLOW_METRIC], 0.0)


@pytest.mark.parametrize("name", ENVS)
def test_warp_restart_steps_exactly_as_the_fresh_state(name):
  """As tests/test_wrapper.py on JAX: a restart selects only `restart_fields` (here with
  `WARP_RESTART_READS`); every other field of the finished state set to NaN, the restarted
  slots still step as the fresh states themselves."""
  (env, step), reset = _pair(name)["warp"], _pair(name)["warp_reset"]
  actions = jax.random.uniform(
    jax.random.PRNGKey(5), (13, WORLDS, env.action_size), minval=-1, maxval=1
  )
  finished = reset(jax.random.split(jax.random.PRNGKey(1), WORLDS))
  for a in actions[:10]:
    finished = step(finished, a)
  fresh = reset(jax.random.split(jax.random.PRNGKey(2), WORLDS))
  fields = restart_fields(env, fresh.pipeline_state)
  assert set(physics.WARP_RESTART_READS) <= set(fields)

  def nan(x):
    return jnp.full_like(x, jnp.nan) if jnp.issubdtype(x.dtype, jnp.floating) else x

  stale = finished.replace(pipeline_state=jax.tree.map(nan, finished.pipeline_state))
  restarted = restart(jnp.ones(WORLDS, bool), fresh, stale, fields)
  for a in actions[10:]:
    fresh, restarted = step(fresh, a), step(restarted, a)
  np.testing.assert_array_equal(restarted.obs, fresh.obs)
  np.testing.assert_array_equal(restarted.reward, fresh.reward)


def _tiny(**kw) -> inforl_jax.Config:
  base = dict(
    env="ant_direction",
    physics="warp",
    num_envs=8,
    batch_size=8,
    num_minibatches=2,
    unroll_length=4,
    num_updates_per_batch=1,
    total_steps=8 * 2 * 4 * 2,
    episode_length=20,
    log_every=1,
    checkpoint_every=1,
    eval_episodes=2,
    **TINY_NETS,
  )
  return inforl_jax.Config(**{**base, **kw})


def test_tiny_warp_training_sweep_and_evaluation(tmp_path):
  """Training, a sweep (two points: room for 2 x num_envs worlds) and the evaluation (room for
  its own episode count) run on Warp physics with finite losses and no overflow."""
  s = inforl_jax.train(_tiny(out=str(tmp_path), run_name="r"), quiet=True)
  final = s["final"]
  for k in ("policy_loss", "value_loss", "posterior_loss"):
    assert np.isfinite(final[k]), k
  assert final[f"env/{physics.OVERFLOW_METRIC}"] == 0.0
  assert np.isfinite(s["evaluation"]["summary"]["return_mean"])
  assert json.loads((tmp_path / "r" / "config.json").read_text())["physics"] == "warp"
  rows = inforl_jax.sweep(
    _tiny(), seeds=[0, 1], out=str(tmp_path), name="sw", quiet=True, evaluate=True
  )
  assert len(rows) == 2
  assert all(np.isfinite(r["posterior_loss"]) for r in rows)
  assert all(np.isfinite(r["evaluation"]["return_mean"]) for r in rows)


def test_capacity_overflow_stops_training_and_the_evaluation(tmp_path):
  """One contact per world cannot hold a standing ant: the first chunk overflows, the run stops
  with the capacity flags to raise, before logging or checkpointing anything; an evaluation
  that overflows reports no numbers."""
  cfg = _tiny(out=str(tmp_path), run_name="r", warp_contacts_per_world=1)
  with pytest.raises(PhysicsOverflowError, match="raise --warp-contacts-per-world"):
    inforl_jax.train(cfg, quiet=True)
  assert rundir.read_metrics(str(tmp_path / "r")) == []
  assert not list((tmp_path / "r" / "checkpoints").glob("*"))
  learner = make_learner(cfg, data_parallel=False)
  ts = jax.jit(learner.init)(jax.random.PRNGKey(0))
  with pytest.raises(PhysicsOverflowError, match="evaluation of .* episodes"):
    inforl_jax.evaluate_run(str(tmp_path / "r"), learner=learner, ts=ts, quiet=True, episodes=1)


@pytest.mark.parametrize(
  "kw, msg",
  [
    ({"physics": "bullet"}, "physics must be one of"),
    ({"env": "toy_point"}, "toy_point runs on jax physics only"),
    ({"warp_contacts_per_world": -1}, "warp_contacts_per_world must be >= 0"),
  ],
)
def test_bad_physics_configs_are_rejected(kw, msg):
  with pytest.raises(ConfigError, match=msg):
    _tiny(**kw).resolved()


def test_warp_without_warp_lang_says_how_to_install(monkeypatch):
  monkeypatch.setattr(physics, "WARP_INSTALLED", False)
  with pytest.raises(ConfigError, match=r"pip install -e '\.\[warp\]'"):
    _tiny().resolved()


def test_warp_options_that_cannot_run_are_rejected():
  with pytest.raises(ConfigError, match="JAX physics only"):
    make_learner(_tiny(), full_restart=True)
  with pytest.raises(ValueError, match="jax.*physics only"):
    envs_mjx.make("toy_point", physics="warp")
