"""Auto-reset semantics of the training wrapper: fresh state and fresh code per episode."""

import jax
import jax.numpy as jnp
import numpy as np

import envs_mjx
from inforl_jax.envs import TrainingEnv
from inforl_jax.latent import make_prior

B = 64


def _wrapped(name="toy_point", episode_length=3, kind="continuous", dim=1):
  return TrainingEnv(envs_mjx.make(name), make_prior(kind, dim), episode_length)


def _run(tenv, steps, action_fn, seed=0):
  """Steps `steps` times with a fresh pool per step; returns per-step states and outputs."""
  state = tenv.reset(jax.random.PRNGKey(seed), B)

  @jax.jit
  def one(state, k):
    k_pool, k_code = jax.random.split(k)
    pool = tenv.fresh_states(k_pool, B)
    return tenv.step(state, action_fn(state), pool, k_code)

  states, outs = [state], []
  for k in jax.random.split(jax.random.PRNGKey(1), steps):
    state, out = one(state, k)
    states.append(state)
    outs.append(out)
  return states, outs


def test_codes_fixed_within_episode_and_redrawn_at_truncation():
  tenv = _wrapped(episode_length=3)
  states, outs = _run(tenv, 6, lambda s: jnp.zeros((B, 1)))
  codes = [np.asarray(s.info["code"]) for s in states]
  # steps 1, 2 continue the episode; step 3 hits the limit and redraws every code
  np.testing.assert_array_equal(codes[0], codes[1])
  np.testing.assert_array_equal(codes[1], codes[2])
  assert np.all(codes[3] != codes[2])
  np.testing.assert_array_equal(np.asarray(outs[2].truncation), 1.0)
  np.testing.assert_array_equal(np.asarray(outs[1].truncation), 0.0)
  # the step output carries the code of the episode that produced it, not the new one
  np.testing.assert_array_equal(np.asarray(outs[2].code), codes[2])
  # two consecutive episodes of a slot get different codes, and slots differ from each other
  assert np.all(codes[6] != codes[3])
  assert len(np.unique(codes[3])) == B


def test_restart_state_is_fresh_not_the_first_one():
  tenv = _wrapped(episode_length=2)
  states, _ = _run(tenv, 4, lambda s: jnp.zeros((B, 1)))
  starts = [np.asarray(s.info["start"]) for s in (states[0], states[2], states[4])]
  assert np.all(starts[0] != starts[1]) and np.all(starts[1] != starts[2])
  # the restarted obs is the new episode's initial obs, and the step counter restarted
  np.testing.assert_allclose(np.asarray(states[2].obs[:, 0]), starts[1], rtol=1e-6)
  np.testing.assert_array_equal(np.asarray(states[2].info["steps"]), 0.0)


def test_termination_resets_only_finished_slots():
  tenv = _wrapped(episode_length=1000)
  # push half the slots hard so they leave |q| <= 2 and terminate within a few steps
  push = jnp.where(jnp.arange(B)[:, None] < B // 2, 1.0, 0.0)
  states, outs = _run(tenv, 12, lambda s: push)
  term = np.stack([np.asarray(o.termination) for o in outs])
  assert term[:, : B // 2].any(axis=0).all()
  assert not term[:, B // 2:].any()
  codes_end = np.asarray(states[-1].info["code"])
  np.testing.assert_array_equal(codes_end[B // 2:], np.asarray(states[0].info["code"])[B // 2:])


def test_nan_physics_resets_env_and_is_counted():
  tenv = _wrapped(episode_length=1000)
  bad = jnp.where(jnp.arange(B)[:, None] < 5, 10.0, 0.0)  # 10 >= nan_above
  states, outs = _run(tenv, 1, lambda s: bad)
  out, state = outs[0], states[1]
  np.testing.assert_array_equal(np.asarray(out.nan[:5]), 1.0)
  np.testing.assert_array_equal(np.asarray(out.nan[5:]), 0.0)
  assert float(out.nan.sum()) == 5
  assert np.all(np.isfinite(np.asarray(out.next_obs)))
  assert np.all(np.isfinite(np.asarray(state.obs)))
  assert np.all(np.isfinite(np.asarray(state.pipeline_state.q)))
  np.testing.assert_array_equal(np.asarray(out.termination[:5]), 1.0)
  np.testing.assert_array_equal(np.asarray(out.reward[:5]), 0.0)


def test_categorical_codes_are_one_hot_per_slot():
  tenv = _wrapped(kind="categorical", dim=3, episode_length=1)
  states, _ = _run(tenv, 3, lambda s: jnp.zeros((B, 1)))
  for s in states:
    c = np.asarray(s.info["code"])
    np.testing.assert_array_equal(c.sum(-1), 1.0)
  firsts = np.stack([np.asarray(s.info["code"]) for s in states]).argmax(-1)  # [steps, B]
  assert (firsts[1:] != firsts[:-1]).any()  # redrawn every step (episode_length 1)
