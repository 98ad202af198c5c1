"""Locomotion envs: the paper's forward-reward formulas, and env states that never recompile.

MJX compiles slowly on CPU, so env tests share the session's `compiled_env` and the one jitted
`pipeline_init` per env below; the hand-built states are fed to the same jitted step as reset's.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.base import State

import envs_mjx
from envs_mjx.locomotion import direction_forward_reward, speed_forward_reward

ENVS = ("ant_direction", "walker2d_speed", "humanoid_speed")
# Metrics every locomotion env reports beside its reward terms (the evaluation and the logs read
# them); `physics_overflow` is 1.0 where a Warp step ran out of room.
COMMON_METRICS = {"forward_reward", "x_position", "y_position", "x_velocity", "physics_overflow"}
# Metrics whose sum is the reward (control/contact metrics are stored negated, as in Brax).
REWARD_TERMS = {
  "ant_direction": ("reward_forward", "reward_survive", "reward_ctrl", "reward_contact"),
  "walker2d_speed": ("reward_forward", "reward_healthy", "reward_ctrl"),
  "humanoid_speed": ("reward_linvel", "reward_alive", "reward_quadctrl"),
}


def _types(tree):
  """Leaf (shape, dtype, weak_type) with its path: what decides a jit cache hit."""
  leaves = jax.tree_util.tree_flatten_with_path(tree)[0]
  return {jax.tree_util.keystr(p): (a.shape, a.dtype, a.weak_type) for p, a in leaves}


@functools.cache
def _jit_pipeline_init(env):
  return jax.jit(env.pipeline_init)


def _state_from(env, template: State, q, qd) -> State:
  """A state at (q, qd) with `template`'s (a reset state's) obs/reward/done/metrics types."""
  ps = _jit_pipeline_init(env)(jnp.asarray(q, jnp.float32), jnp.asarray(qd, jnp.float32))
  return template.replace(pipeline_state=ps)


def _step_from(compiled_env, name, q_edit, qd_edit):
  """Steps once with zero action from the env's init pose edited by `q_edit(q)`/`qd_edit(qd)`."""
  env, jit_reset, jit_step = compiled_env(name)
  template = jit_reset(jax.random.PRNGKey(0))
  q = q_edit(np.array(env.sys.init_q, np.float32))
  qd = qd_edit(np.zeros(env.sys.qd_size(), np.float32))
  state = _state_from(env, template, q, qd)
  assert _types(state) == _types(template)
  action = jnp.zeros(env.action_size)
  jit_step(template, action)  # compiled already unless this test runs first
  n_compiled = _cache_size(jit_step)
  next_state = jit_step(state, action)
  assert _cache_size(jit_step) == n_compiled, "a hand-built state recompiled the step"
  return state, next_state


def _cache_size(jitted) -> int:
  """Compiled variants of `jitted` (private jax API; -1 where it is missing)."""
  return jitted._cache_size() if hasattr(jitted, "_cache_size") else -1


# --- pure formulas -------------------------------------------------------------------------------


def test_direction_reward_away_toward_and_equal_norm():
  dt = 0.05
  away = direction_forward_reward(jnp.array([1.0, 0.0]), jnp.array([1.0, 0.1]), dt)
  np.testing.assert_allclose(away, 0.1 / dt, rtol=1e-5)
  # Moving away along any direction pays the same speed.
  diag = direction_forward_reward(jnp.array([-0.6, -0.8]), jnp.array([-0.66, -0.88]), dt)
  np.testing.assert_allclose(diag, 0.1 / dt, rtol=1e-4)
  assert direction_forward_reward(jnp.array([2.0, 0.0]), jnp.array([1.5, 0.0]), dt) == 0.0
  # Equal norms (tangential move on a circle) pay 0 despite the displacement.
  assert direction_forward_reward(jnp.array([3.0, 4.0]), jnp.array([4.0, 3.0]), dt) == 0.0
  assert direction_forward_reward(jnp.array([1.0, 0.0]), jnp.array([1.0, 0.0]), dt) == 0.0
  assert away.dtype == jnp.float32 and not away.weak_type


def test_direction_reward_batched():
  key1, key2 = jax.random.split(jax.random.PRNGKey(0))
  prev = jax.random.normal(key1, (64, 2))
  new = prev + 0.1 * jax.random.normal(key2, (64, 2))
  expected = np.where(
    np.linalg.norm(new, axis=-1) > np.linalg.norm(prev, axis=-1),
    np.linalg.norm(new - prev, axis=-1) / 0.05,
    0.0,
  )
  vmapped = jax.vmap(direction_forward_reward, in_axes=(0, 0, None))(prev, new, 0.05)
  np.testing.assert_allclose(vmapped, expected, rtol=1e-5)
  np.testing.assert_allclose(direction_forward_reward(prev, new, 0.05), expected, rtol=1e-5)
  assert 0 < (vmapped > 0).sum() < 64


def test_speed_reward_threshold():
  th = 0.5
  assert speed_forward_reward(1.0, 1.6, th) == 1.0  # above
  assert speed_forward_reward(1.0, 1.4, th) == 0.0  # below
  assert speed_forward_reward(1.0, 1.5, th) == 0.0  # exactly at (strict >)
  assert speed_forward_reward(1.0, 0.0, th) == 0.0  # backward
  assert speed_forward_reward(0.0, 1e-4, 0.0) == 1.0  # any forward move when the threshold is 0
  r = jax.jit(speed_forward_reward)(0.0, 1.0, th)  # traced threshold
  assert r == 1.0 and r.dtype == jnp.float32 and not r.weak_type


def test_speed_reward_batched():
  x_prev = jnp.zeros(5)
  x = jnp.array([-1.0, 0.0, 0.004, 0.005, 0.006])
  out = jax.vmap(speed_forward_reward, in_axes=(0, 0, None))(x_prev, x, 0.005)
  np.testing.assert_array_equal(out, [0, 0, 0, 0, 1])
  np.testing.assert_array_equal(speed_forward_reward(x_prev, x, 0.005), out)


def test_speed_reward_ramp():
  th = 0.5
  x = jnp.array([2.0, 1.6, 1.5, 1.25, 1.0, 0.75, 0.0])  # from x_prev = 1.0
  out = speed_forward_reward(1.0, x, th, ramp=True)
  np.testing.assert_allclose(out, [1.0, 1.0, 1.0, 0.5, 0.0, -0.5, -1.0])
  assert out.dtype == jnp.float32
  # at and above the threshold the ramp pays what the step pays
  step = speed_forward_reward(1.0, x, th)
  assert np.all(np.asarray(out)[:2] == np.asarray(step)[:2])


# --- env states ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ENVS)
def test_reset_and_step_have_identical_pytree_types(compiled_env, name):
  env, jit_reset, jit_step = compiled_env(name)
  s0 = jit_reset(jax.random.PRNGKey(1))
  action = jax.random.uniform(jax.random.PRNGKey(2), (env.action_size,), minval=-1, maxval=1)
  s1 = jit_step(s0, action)
  assert jax.tree.structure(s0) == jax.tree.structure(s1)
  assert _types(s0) == _types(s1)
  assert set(s0.metrics) == set(s1.metrics) >= COMMON_METRICS | set(REWARD_TERMS[name])
  assert set(s0.info) == set(s1.info)
  for s in (s0, s1):
    for leaf in [s.reward, s.done, *s.metrics.values()]:
      assert leaf.shape == () and leaf.dtype == jnp.float32 and not leaf.weak_type
    assert all(np.isfinite(a).all() for a in jax.tree.leaves(s))
  # A step state fed back to the step must hit the variant compiled for the reset state.
  n_compiled = _cache_size(jit_step)
  s2 = jit_step(s1, action)
  assert _types(s2) == _types(s0)
  assert _cache_size(jit_step) == n_compiled
  # The metrics describe the reward actually paid.
  np.testing.assert_allclose(
    s1.reward, sum(s1.metrics[k] for k in REWARD_TERMS[name]), rtol=1e-5, atol=1e-5
  )
  assert s1.metrics["forward_reward"] == s1.metrics[REWARD_TERMS[name][0]]


@pytest.mark.parametrize("name", ENVS)
def test_reset_is_random(compiled_env, name):
  _, jit_reset, _ = compiled_env(name)
  a, b = jit_reset(jax.random.PRNGKey(3)), jit_reset(jax.random.PRNGKey(4))
  assert not np.allclose(a.pipeline_state.q, b.pipeline_state.q)
  assert not np.allclose(a.obs, b.obs)


@functools.cache
def _brax_ant_reset():
  """Brax's own reset of the ant (`lift_only_reset=False`), jitted once."""
  return jax.jit(envs_mjx.make("ant_direction", lift_only_reset=False).reset)


def test_ant_reset_noise_only_lifts_the_torso(compiled_env):
  env, jit_reset, _ = compiled_env("ant_direction")
  init = np.array(env.sys.init_q)
  lifted, brax = [], []
  for i in range(16):
    key = jax.random.PRNGKey(100 + i)
    a, b = jit_reset(key), _brax_ant_reset()(key)
    qa, qb = np.array(a.pipeline_state.q), np.array(b.pipeline_state.q)
    # The same draws as Brax's reset, with the height's noise made |u|.
    np.testing.assert_allclose(qa[2] - init[2], abs(qb[2] - init[2]), atol=1e-6)
    np.testing.assert_allclose(np.delete(qa, 2), np.delete(qb, 2), atol=1e-6)
    np.testing.assert_allclose(a.pipeline_state.qd, b.pipeline_state.qd, atol=1e-6)
    assert _types(a) == _types(b)
    lifted.append(qa[2] - init[2])
    brax.append(qb[2] - init[2])
  assert min(lifted) >= 0.0 and max(lifted) <= env._reset_noise_scale + 1e-6
  assert min(brax) < -0.02  # the keys include starts Brax pushes into the floor


def test_ant_lifted_starts_stand_where_brax_starts_end(compiled_env):
  """Zero action for 15 steps (0.75 s) from 32 starts: some of Brax's starts, with the feet
  pushed into the floor, leave the healthy height range; none of the lifted ones does."""
  env, jit_reset, jit_step = compiled_env("ant_direction")
  zero = jnp.zeros(env.action_size)

  def ends_early(state) -> bool:
    for _ in range(15):
      state = jit_step(state, zero)
      if float(state.done):
        return True
    return False

  keys = [jax.random.PRNGKey(200 + i) for i in range(32)]
  assert sum(ends_early(_brax_ant_reset()(k)) for k in keys) >= 1
  assert sum(ends_early(jit_reset(k)) for k in keys) == 0


@pytest.mark.parametrize("vx", [5.0, -5.0])
def test_ant_direction_reward_in_env(compiled_env, vx):
  env, _, _ = compiled_env("ant_direction")

  # Torso at (1, 0), moving along +x (away from the origin) or -x (toward it); lifted from 0.75 to
  # 0.9 m so ground friction on the legs doesn't eat most of the push.
  def place(q):
    return _set(_set(q, 0, 1.0), 2, 0.9)

  s0, s1 = _step_from(compiled_env, "ant_direction", place, lambda qd: _set(qd, 0, vx))
  p0, p1 = s0.pipeline_state.x.pos[0, :2], s1.pipeline_state.x.pos[0, :2]
  dx = float(p1[0] - p0[0])
  fr = float(s1.metrics["forward_reward"])
  if vx > 0:
    assert dx > 0.05  # it did move out
    np.testing.assert_allclose(fr, np.linalg.norm(p1 - p0) / float(env.dt), rtol=1e-4)
    assert fr > 2.0
  else:
    assert dx < -0.05
    assert fr == 0.0
  assert s1.metrics["reward_forward"] == fr
  np.testing.assert_allclose(s1.metrics["x_position"], p1[0])
  np.testing.assert_allclose(s1.metrics["x_velocity"], dx / float(env.dt), rtol=1e-4)


@pytest.mark.parametrize("name", ["walker2d_speed", "humanoid_speed"])
def test_speed_reward_in_env(compiled_env, name):
  env, _, _ = compiled_env(name)
  vmax = 2.0 * env.d_threshold / float(env.dt)  # twice the threshold speed
  # qd[0] is the forward (x) velocity of the root: Walker2d's rootx slide, Humanoid's free joint.
  expected = {vmax: 1.0, 0.0: 0.0, -vmax: 0.0}
  for vx, want in expected.items():
    _, s1 = _step_from(compiled_env, name, lambda q: q, lambda qd, vx=vx: _set(qd, 0, vx))
    assert s1.metrics["forward_reward"] == want, (vx, s1.metrics)
    assert s1.metrics[REWARD_TERMS[name][0]] == want
    if want:
      assert s1.metrics["x_velocity"] * env.dt > env.d_threshold
  if name == "walker2d_speed":
    assert s1.metrics["y_position"] == 0.0  # planar


def test_forward_ramp_in_env(compiled_env):
  """`forward_ramp=True` pays half at half the threshold speed, where the paper's step pays 0."""
  name = "walker2d_speed"
  env, _, _ = compiled_env(name)
  ramp_env = envs_mjx.make(name, forward_ramp=True)
  vx = 0.5 * env.d_threshold / float(env.dt)
  state, s1 = _step_from(compiled_env, name, lambda q: q, lambda qd: _set(qd, 0, vx))
  assert s1.metrics["forward_reward"] == 0.0
  r1 = jax.jit(ramp_env.step)(state, jnp.zeros(env.action_size))
  dx = float(r1.metrics["x_velocity"]) * float(env.dt)
  assert 0.0 < dx < env.d_threshold
  np.testing.assert_allclose(r1.metrics["forward_reward"], dx / env.d_threshold, rtol=1e-5)
  np.testing.assert_allclose(r1.reward - s1.reward, r1.metrics["forward_reward"], rtol=1e-5)


def test_velocity_average_in_env(compiled_env):
  """`velocity_average_s` appends the exponential average of the forward velocity: 0 after reset,
  then moved dt / velocity_average_s of the way to each step's velocity."""
  name = "walker2d_speed"
  env, jit_reset, _ = compiled_env(name)
  avg_env = envs_mjx.make(name, velocity_average_s=5 * float(env.dt))  # a fifth per step
  assert avg_env.observation_size == env.observation_size + 1
  key = jax.random.PRNGKey(3)
  s = jax.jit(avg_env.reset)(key)
  np.testing.assert_array_equal(s.obs[:-1], jit_reset(key).obs)
  assert s.obs[-1] == 0.0
  step = jax.jit(avg_env.step)
  for i in range(4):
    a = jax.random.uniform(jax.random.PRNGKey(i), (env.action_size,), minval=-1, maxval=1)
    s1 = step(s, a)
    want = s.obs[-1] + 0.2 * (s1.metrics["x_velocity"] - s.obs[-1])
    np.testing.assert_allclose(s1.obs[-1], want, rtol=1e-5, atol=1e-7)
    s = s1
  assert s.obs[-1] != 0.0
  with pytest.raises(ValueError, match="velocity_average_s must be >= 0"):
    envs_mjx.make(name, velocity_average_s=-1.0)
  # The humanoid's, by shapes alone (compiling it is slow): one entry more, reset's = step's.
  plain, avg = (
    envs_mjx.make("humanoid_speed"),
    envs_mjx.make("humanoid_speed", velocity_average_s=1),
  )
  assert avg.observation_size == plain.observation_size + 1
  s0 = jax.eval_shape(avg.reset, key)
  assert _types(jax.eval_shape(avg.step, s0, jnp.zeros(avg.action_size))) == _types(s0)


@pytest.mark.parametrize("name", ENVS)
def test_velocity_obs_indices_hold_the_torso_velocity(compiled_env, name):
  """The entries `--posterior-obs-indices` is documented to take for a velocity posterior."""
  env, jit_reset, jit_step = compiled_env(name)
  idx = list(env.velocity_obs_indices)
  s = jit_reset(jax.random.PRNGKey(5))
  for i in range(3):
    s = jit_step(
      s, jax.random.uniform(jax.random.PRNGKey(i), (env.action_size,), minval=-1, maxval=1)
    )
    velocity = np.asarray(s.pipeline_state.qvel)[: len(idx)]
    np.testing.assert_array_equal(np.asarray(s.obs)[idx], velocity)
  assert float(np.abs(velocity).max()) > 0  # it moves


def _set(a, i, v):
  a = np.array(a)
  a[i] = v
  return a


def test_walker_uses_brax_mjx_solver_settings():
  """Walker2dSpeed's MJX solver is the one Brax gives its MJX Ant and Humanoid (11× faster on
  CPU than Brax's Walker2d XML settings); `fast_solver=False` keeps Brax's Walker2d solver."""
  import mujoco
  from brax.envs import humanoid

  from envs_mjx.locomotion import Walker2dSpeed

  fast, brax_like = Walker2dSpeed().sys.opt, Walker2dSpeed(fast_solver=False).sys.opt
  reference = humanoid.Humanoid(backend="mjx").sys.opt
  for field in ("solver", "iterations", "ls_iterations", "disableflags"):
    assert int(getattr(fast, field)) == int(getattr(reference, field)), field
  assert (int(fast.iterations), int(fast.ls_iterations)) == (1, 4)
  assert int(brax_like.iterations) == 4 and int(brax_like.ls_iterations) > 4
  assert not int(brax_like.disableflags) & int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
