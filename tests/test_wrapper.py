"""Auto-reset semantics of the training wrapper: fresh state and fresh code per episode."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs_mjx
from inforl_jax.latent import make_prior
from inforl_jax.wrapper import TrainingEnv, restart, restart_fields

from conftest import MJX_ENVS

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
  assert not term[:, B // 2 :].any()
  codes_end = np.asarray(states[-1].info["code"])
  np.testing.assert_array_equal(codes_end[B // 2 :], np.asarray(states[0].info["code"])[B // 2 :])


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


@pytest.mark.parametrize("name", MJX_ENVS)
def test_partial_restart_steps_exactly_as_the_whole_fresh_state(name, compiled_env):
  """A restart selects only `restart_fields` of the physics state; the rest keeps the finished
  episode's values. Set those to NaN: the restarted slot must still step bit for bit as the
  fresh state itself, so the next step reads none of them before recomputing it."""
  env, reset, step = compiled_env(name)
  actions = jax.random.uniform(jax.random.PRNGKey(5), (13, env.action_size), minval=-1, maxval=1)
  finished = reset(jax.random.PRNGKey(1))
  for a in actions[:10]:
    finished = step(finished, a)
  fresh = reset(jax.random.PRNGKey(2))
  fields = restart_fields(env, fresh.pipeline_state)
  assert fields is not None and {"qpos", "qvel", "qacc_warmstart"} <= set(fields)
  stale = finished.replace(
    pipeline_state=jax.tree.map(
      lambda x: jnp.full_like(x, jnp.nan) if jnp.issubdtype(x.dtype, jnp.floating) else x,
      finished.pipeline_state,
    )
  )
  batch = lambda s: jax.tree.map(lambda x: x[None], s)  # noqa: E731
  restarted = jax.tree.map(
    lambda x: x[0], restart(jnp.array([True]), batch(fresh), batch(stale), fields)
  )
  a_fresh, a_restarted = fresh, restarted
  for a in actions[10:]:
    a_fresh, a_restarted = step(a_fresh, a), step(a_restarted, a)
  same = lambda x, y: np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True)  # noqa: E731
  untouched = []
  for (path, x), y, x0, y0 in zip(
    jax.tree_util.tree_leaves_with_path(a_fresh),
    jax.tree.leaves(a_restarted),
    jax.tree.leaves(fresh),
    jax.tree.leaves(restarted),
    strict=True,
  ):
    if same(x, y):
      continue
    # A field no step ever writes (e.g. inverse-dynamics outputs) keeps its NaN; had the step
    # read it, the NaN would have reached the fields compared above.
    assert same(x, x0) and same(y, y0), jax.tree_util.keystr(path)
    untouched.append(jax.tree_util.keystr(path))
  assert len(untouched) <= 8, untouched
  assert np.all(np.isfinite(np.asarray(a_restarted.obs)))
  assert np.isfinite(float(a_restarted.reward))


def test_toy_env_restarts_whole_states():
  tenv = _wrapped()
  assert (
    restart_fields(tenv.env, tenv.fresh_states(jax.random.PRNGKey(0), 2).pipeline_state) is None
  )
