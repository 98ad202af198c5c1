"""Fetch multi-goal reach: fidelity to gymnasium-robotics' FetchReach, reward/metrics, goals, types.

Compiles one jitted step per N (2, 3, 4) through the shared `compiled_env` fixture; everything
else is native MuJoCo or numpy.
"""

import dataclasses
import importlib.util
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs_mjx
import inforl_jax
from envs_mjx import fetch

NAMES = {n: f"fetch_reach_{n}goal" for n in (2, 3, 4)}
TABLE_TOP = 0.4
FIDELITY_TOL = 0.02
"""m; MJX here vs native FetchReach over 50 uniform random steps (measured over 100 sequences:
max 1.7 cm, median 0.8 mm; the larger ones touch the table; seeds 0-2 stay below 1 mm)."""


def _load_script():
  """scripts/fetch_reset_state.py as a module (it holds the gymnasium-robotics shim)."""
  path = pathlib.Path(__file__).parents[1] / "scripts" / "fetch_reset_state.py"
  spec = importlib.util.spec_from_file_location("fetch_reset_state", path)
  module = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(module)
  return module


@pytest.fixture(scope="module")
def gym_fetch():
  """Native FetchReachDense-v4 (unwrapped)."""
  pytest.importorskip("gymnasium_robotics")
  return _load_script().make_fetch_reach()


@pytest.fixture(scope="module")
def rest_reset():
  """FetchReach's deterministic reset (no joint noise), jitted; the shared env's jitted step
  steps its states."""
  return jax.jit(envs_mjx.make(NAMES[2], reset_noise_scale=0.0).reset)


def _tree_types(tree):
  return jax.tree.map(lambda a: (a.shape, a.dtype, a.weak_type), tree)


def _rollout(jit_reset, jit_step, actions):
  """MJX states after reset and after each action: list of len(actions) + 1 States."""
  states = [jit_reset(jax.random.PRNGKey(0))]
  for a in actions:
    states.append(jit_step(states[-1], jnp.asarray(a, jnp.float32)))
  return states


def _gym_rollout(env, actions):
  """FetchReach observations ['observation'] after reset and after each action, [T + 1, 10]."""
  obs, _ = env.reset(seed=0)
  out = [obs["observation"]]
  for a in actions:
    obs, *_ = env.step(np.asarray(a, np.float64))
    out.append(obs["observation"])
  return np.array(out)


def test_reset_constants_match_native_setup():
  r = fetch.compute_reset_state()
  for key in ("qpos", "qvel", "mocap_pos", "mocap_quat", "grip_pos"):
    np.testing.assert_allclose(
      r[key],
      getattr(fetch, f"RESET_{key.upper()}"),
      atol=1e-7,
      err_msg=f"{key}: rerun scripts/fetch_reset_state.py",
    )


def test_reset_matches_gymnasium(gym_fetch, compiled_env, rest_reset):
  obs, _ = gym_fetch.reset(seed=0)
  np.testing.assert_allclose(fetch.RESET_GRIP_POS, obs["observation"][:3], atol=5e-4)
  arm = [gym_fetch.data.joint(n).qpos[0] for n in _load_script().ARM_JOINTS[1:]]
  np.testing.assert_allclose(fetch.RESET_QPOS[1:], arm, atol=2e-3)
  s = rest_reset(jax.random.PRNGKey(3))
  np.testing.assert_allclose(s.obs[:3], obs["observation"][:3], atol=5e-4)
  np.testing.assert_allclose(s.obs[3:6], obs["observation"][5:8], atol=1e-4)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_grip_trajectory_matches_gymnasium(seed, gym_fetch, compiled_env, rest_reset):
  """Same reset, same uniform random actions: grip within 2 cm of FetchReach's over 50 steps."""
  actions = np.random.default_rng(seed).uniform(-1, 1, (fetch.EPISODE_LENGTH, 4))
  ref = _gym_rollout(gym_fetch, actions)
  _, _, jit_step = compiled_env(NAMES[2])
  states = _rollout(rest_reset, jit_step, actions)
  grip = np.array([s.obs[:3] for s in states])
  dev = np.linalg.norm(grip - ref[:, :3], axis=-1)
  print(f"seed {seed}: max grip deviation {1e3 * dev.max():.2f} mm (final {1e3 * dev[-1]:.2f})")
  assert dev.max() < FIDELITY_TOL
  # Observed grip velocity * dt: same meaning and scale as FetchReach's obs[5:8].
  velp = np.array([s.obs[3:6] for s in states])
  vdev = np.abs(velp - ref[:, 5:8]).max()
  print(f"seed {seed}: max grip velocity * dt deviation {1e3 * vdev:.2f} mm")
  assert vdev < 0.01


def test_gripper_moves_like_fetch_reach(compiled_env, rest_reset):
  """From rest a = +1 along x moves the grip ~2.9 cm in one step and ~0.3 m in ten."""
  _, _, jit_step = compiled_env(NAMES[2])
  states = _rollout(rest_reset, jit_step, [np.array([1.0, 0, 0, 0])] * 10)
  x = np.array([s.obs[0] for s in states])
  assert 0.02 < x[1] - x[0] < 0.04
  assert 0.25 < x[-1] - x[0] < 0.35


def test_table_contact_matches_gymnasium(gym_fetch, compiled_env, rest_reset):
  """Pressed onto the table, then dragged along +x while pressing: the fingertip contacts stand
  in for FetchReach's finger boxes (same resting height, same sliding)."""
  actions = np.array([[0, 0, -1.0, 0]] * 12 + [[1.0, 0, -0.5, 0]] * 8)
  ref = _gym_rollout(gym_fetch, actions)[:, :3]
  _, _, jit_step = compiled_env(NAMES[2])
  grip = np.array([s.obs[:3] for s in _rollout(rest_reset, jit_step, actions)])
  assert ref[12, 2] < 0.42 and (ref[:, 2] > TABLE_TOP).all()  # FetchReach rests at z 0.4169
  assert abs(grip[12, 2] - ref[12, 2]) < 0.002
  dev = np.linalg.norm(grip - ref, axis=-1)
  print(f"table contact: max grip deviation {1e3 * dev.max():.2f} mm")
  assert dev.max() < 0.01  # sliding under friction drifts faster than free motion


def test_action_clipping_and_ignored_gripper(compiled_env, rest_reset):
  _, _, jit_step = compiled_env(NAMES[2])
  s0 = rest_reset(jax.random.PRNGKey(0))
  a = jnp.array([0.3, -0.7, 0.5, 0.0])
  ref = jit_step(s0, a)
  for other in (
    a.at[3].set(1.0),
    a.at[3].set(-1.0),
    a * jnp.array([1, 1, 1, 0]) + jnp.array([0, 0, 0, 5.0]),
  ):
    np.testing.assert_array_equal(jit_step(s0, other).obs, ref.obs)
  big = jit_step(s0, jnp.array([3.0, -2.0, 7.0, 0.0]))
  np.testing.assert_array_equal(big.obs, jit_step(s0, jnp.array([1.0, -1.0, 1.0, 0.0])).obs)


def _check_reward_and_metrics(env, state):
  goals = np.asarray(env.goals)
  grip = np.asarray(state.info["grip_pos"])
  np.testing.assert_array_equal(state.info["goals"], goals)
  np.testing.assert_allclose(state.obs[:3], grip)
  dists = np.linalg.norm(goals - grip, axis=-1)
  np.testing.assert_allclose(state.reward, -dists.min(), rtol=1e-5, atol=1e-6)
  np.testing.assert_allclose(state.metrics["distance"], dists.min(), rtol=1e-5, atol=1e-6)
  nearest = int(state.metrics["nearest_goal"])
  assert state.metrics["nearest_goal"] == nearest and dists[nearest] <= dists.min() + 1e-6
  assert state.metrics["success"] == float(dists.min() < fetch.DISTANCE_THRESHOLD)
  np.testing.assert_array_equal([state.metrics[f"grip_{a}"] for a in "xyz"], grip)
  assert state.done == 0.0
  n = env.n_goals
  np.testing.assert_allclose(state.obs[6 : 6 + 3 * n], goals.ravel())
  np.testing.assert_allclose(state.obs[6 + 3 * n :], (goals - grip).ravel(), atol=1e-6)


def test_reward_and_metrics_along_a_rollout(compiled_env, rest_reset):
  env, jit_reset, jit_step = compiled_env(NAMES[2])
  actions = np.random.default_rng(7).uniform(-0.3, 0.3, (25, 4))
  actions[:5, 1] = 1.0  # through goal 0 (+y), then over towards goal 1 (-y)
  actions[5:, 1] = -1.0
  states = _rollout(jit_reset, jit_step, actions)
  for s in states:
    _check_reward_and_metrics(env, s)
  assert {float(s.metrics["nearest_goal"]) for s in states} == {0.0, 1.0}
  assert any(s.metrics["success"] == 1.0 for s in states)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_goal_layout(n):
  goals = fetch.goal_layout(n)
  start = fetch.RESET_GRIP_POS
  assert goals.shape == (n, 3)
  np.testing.assert_allclose(np.linalg.norm(goals - start, axis=-1), 0.15, atol=1e-9)
  pairwise = np.linalg.norm(goals[:, None] - goals[None], axis=-1)[np.triu_indices(n, 1)]
  assert pairwise.min() > 0.2  # >> 2 x the 0.05 success radius: no state succeeds at two goals
  assert (goals[:, 2] > TABLE_TOP + 0.1).all()
  assert (np.abs(goals - start) <= 0.15 + 1e-9).all()  # inside FetchReach's goal sampling box
  np.testing.assert_allclose(goals[0], start + [0, 0.15, 0], atol=1e-9)  # goal 0 at +y


@pytest.mark.parametrize("n", [3, 4])
def test_greedy_controller_reaches_every_goal(n, compiled_env):
  """a = clip(10 (goal - grip)) reaches each goal (success, right nearest_goal) within 50 steps."""
  env, jit_reset, jit_step = compiled_env(NAMES[n])
  for k, goal in enumerate(env.goals):
    s = jit_reset(jax.random.PRNGKey(0))
    steps = 0
    while s.metrics["success"] == 0.0 and steps < fetch.EPISODE_LENGTH:
      a = np.clip(10 * (goal - np.asarray(s.info["grip_pos"])), -1, 1)
      s = jit_step(s, jnp.asarray(np.append(a, 0.0), jnp.float32))
      steps += 1
    assert s.metrics["success"] == 1.0, f"goal {k} not reached"
    assert s.metrics["nearest_goal"] == k
    _check_reward_and_metrics(env, s)
    print(f"N={n} goal {k} reached after {steps} steps")


@pytest.mark.parametrize("n", [2, 3, 4])
def test_reset_and_step_types(n, compiled_env):
  """Identical pytree structure, shapes, dtypes and weak types (no recompiles in a scan)."""
  env, jit_reset, jit_step = compiled_env(NAMES[n])
  assert env.episode_length == fetch.EPISODE_LENGTH == 50
  assert env.action_size == 4
  np.testing.assert_allclose(env.dt, 0.04, rtol=1e-6)
  s0 = jit_reset(jax.random.PRNGKey(0))
  s = s0
  for a in np.random.default_rng(n).uniform(-1, 1, (5, 4)):
    s = jit_step(s, jnp.asarray(a, jnp.float32))
  assert jax.tree.structure(s0) == jax.tree.structure(s)
  assert _tree_types(s0) == _tree_types(s)
  metrics = {"distance", "nearest_goal", "success", "grip_x", "grip_y", "grip_z"}
  assert set(s0.metrics) == set(s.metrics) == metrics | {"physics_overflow"}
  assert set(s0.info) == set(s.info) == {"grip_pos", "goals"}
  assert s0.obs.shape == (6 + 6 * n,) and s0.obs.dtype == jnp.float32
  assert s0.info["goals"].shape == (n, 3) and s0.info["grip_pos"].shape == (3,)
  for leaf in jax.tree.leaves(
    (s.obs, s.reward, s.metrics, s.info, s.pipeline_state.qpos, s.pipeline_state.qvel)
  ):
    assert np.isfinite(np.asarray(leaf)).all()
  _check_reward_and_metrics(env, s)


def test_reset_starts_the_gripper_a_few_cm_off_rest(compiled_env, rest_reset):
  """The arm joints' reset noise: every key its own start, 1-5 cm from FetchReach's rest
  position, at rest (the mocap target on the gripper), and the same reset for the same key."""
  env, jit_reset, jit_step = compiled_env(NAMES[4])
  keys = jax.random.split(jax.random.PRNGKey(0), 64)
  grips = np.array([jit_reset(k).obs[:3] for k in keys])
  off = np.linalg.norm(grips - fetch.RESET_GRIP_POS, axis=-1)
  print(f"start offsets: mean {100 * off.mean():.1f} cm, max {100 * off.max():.1f} cm")
  assert 0.01 < off.mean() < 0.04 and off.max() < 0.07
  assert len(np.unique(grips.round(6), axis=0)) == 64
  np.testing.assert_array_equal(jit_reset(keys[3]).obs, jit_reset(keys[3]).obs)
  # a zero action leaves a reset gripper where it is (within 2 mm over 5 steps)
  s = jit_reset(keys[0])
  for _ in range(5):
    s = jit_step(s, jnp.zeros(4, jnp.float32))
  assert np.linalg.norm(s.obs[:3] - grips[0]) < 0.002
  np.testing.assert_allclose(rest_reset(keys[3]).obs[:3], fetch.RESET_GRIP_POS, atol=5e-4)


@pytest.mark.parametrize("n", [2, 4])
def test_nearest_goal_features_tell_only_the_goals_apart(n, compiled_env):
  """`nearest_goal_features`: about 1 for the goal the grip is at, 1/N each at the start (as
  far from every goal), and a place beyond a goal reads as that goal, so no place off the goals
  tells two codes apart better than two goals do."""
  env = compiled_env(NAMES[n])[0]
  goals = env.goals
  obs = np.zeros((n + 2, env.observation_size), np.float32)
  obs[:n, :3] = goals
  obs[n, :3] = fetch.RESET_GRIP_POS
  obs[n + 1, :3] = 2 * goals[0] - fetch.RESET_GRIP_POS  # 15 cm beyond goal 0
  f = np.asarray(env.nearest_goal_features(jnp.asarray(obs)))
  assert f.shape == (n + 2, n)
  np.testing.assert_allclose(f.sum(-1), 1.0, rtol=1e-6)
  np.testing.assert_array_equal(f[:n].argmax(-1), np.arange(n))
  assert f[:n].max(-1).min() > 0.95
  np.testing.assert_allclose(f[n], 1.0 / n, atol=1e-4)
  assert f[n + 1, 0] > 0.99
  if n == 2:  # 5 cm nearer goal 0 than the middle: 0.95 (NEAREST_GOAL_SCALE)
    toward = fetch.RESET_GRIP_POS + 0.05 * (goals[0] - fetch.RESET_GRIP_POS) / 0.15
    f5 = env.nearest_goal_features(jnp.asarray(np.append(toward, obs[0, 3:]), jnp.float32))
    np.testing.assert_allclose(f5[0], 0.953, atol=2e-3)
  # Stopped between goals 0 and 1, 1 cm nearer goal 0: a place of its own at the default
  # scale, goal 0 at a sharper 2 cm (`Config.posterior_nearest_goal_scale`).
  mid = (goals[0] + goals[1]) / 2
  off = mid + 0.01 * (goals[0] - goals[1]) / np.linalg.norm(goals[0] - goals[1])
  x = jnp.asarray(np.append(off, obs[0, 3:]), jnp.float32)
  assert 0.5 < env.nearest_goal_features(x)[0] < 0.8
  assert env.nearest_goal_features(x, 0.02)[0] > 0.99
  # Each goal's closeness on its own (`Config.posterior_nearest_goal_softmax` false): 1 at a
  # goal, exp(-(15 cm / 10 cm)^2) for every goal at the start, and the place beyond goal 0
  # reads as the start does, not as goal 0.
  b = np.asarray(env.nearest_goal_features(jnp.asarray(obs), softmax=False))
  assert b.shape == (n + 2, n)
  np.testing.assert_allclose(np.diagonal(b[:n]), 1.0, rtol=1e-5)
  assert (b[:n] * (1 - np.eye(n))).max() < 0.02  # the other goals, 21-30 cm away
  np.testing.assert_allclose(b[n], np.exp(-2.25), rtol=0.05)
  np.testing.assert_allclose(b[n + 1, 0], np.exp(-2.25), rtol=0.05)
  # The softmax faded over 10 cm (`Config.posterior_nearest_goal_reach`): still one-hot at the
  # goals and 1/N at the start, but the place beyond goal 0 now reads nearly as the start does,
  # and halfway to goal 0 reads as goal 0 more than beyond it does.
  r = np.asarray(env.nearest_goal_features(jnp.asarray(obs), 0.02, reach=0.1))
  np.testing.assert_allclose(r.sum(-1), 1.0, rtol=1e-6)
  np.testing.assert_allclose(r[:n], np.eye(n), atol=1e-4)
  np.testing.assert_allclose(r[n], 1.0 / n, atol=1e-4)
  g = np.exp(-2.25)  # 15 cm beyond goal 0, over a 10 cm reach
  np.testing.assert_allclose(r[n + 1], g * np.eye(n)[0] + (1 - g) / n, atol=2e-3)
  half = jnp.asarray(np.append((goals[0] + fetch.RESET_GRIP_POS) / 2, obs[0, 3:]), jnp.float32)
  assert env.nearest_goal_features(half, 0.02, reach=0.1)[0] > r[n + 1, 0] + 0.2
  # The softmax of the distance (`Config.posterior_nearest_goal_linear`), over 5 cm: 1/N at the
  # start, at a goal exactly the softmax of -|goal_k - goal_0| / 5 cm, and goal 0's feature
  # lower halfway there and 12 cm below it (on the table) than at it; 15 cm beyond it, lower
  # with 4 goals, and the same with 2 (on the line through both goals the gap stays 30 cm).
  lin = np.asarray(env.nearest_goal_features(jnp.asarray(obs), 0.05, linear=True))
  np.testing.assert_allclose(lin.sum(-1), 1.0, rtol=1e-6)
  np.testing.assert_allclose(lin[n], 1.0 / n, atol=1e-4)
  apart = np.linalg.norm(goals[:, None] - goals[None], axis=-1)
  at_goal = np.exp(-apart / 0.05) / np.exp(-apart / 0.05).sum(-1, keepdims=True)
  np.testing.assert_allclose(lin[:n], at_goal, rtol=1e-4, atol=1e-6)
  below = jnp.asarray(np.append(goals[0] - [0.0, 0.0, 0.12], obs[0, 3:]), jnp.float32)
  for x in (half, below):
    assert env.nearest_goal_features(x, 0.05, linear=True)[0] < lin[0, 0] - 0.01
  if n == 4:
    assert lin[n + 1, 0] < lin[0, 0] - 0.01
  else:
    np.testing.assert_allclose(lin[n + 1, 0], lin[0, 0], rtol=1e-5)
  # the squared distance's feature is the same on the table as at the goal
  sq_below = env.nearest_goal_features(below, 0.05)[0]
  sq_at = env.nearest_goal_features(jnp.asarray(obs[0]), 0.05)[0]
  np.testing.assert_allclose(sq_below, sq_at, rtol=1e-5)


def test_posterior_nearest_goal_feeds_q_the_goal_features_with_their_noise():
  """`posterior_nearest_goal`: Q' is built for N inputs, reads the env's features of the raw
  observation (whatever the normalized one holds), and its noise lands on those features."""
  cfg = inforl_jax.Config(
    env=NAMES[3],
    num_envs=4,
    batch_size=4,
    num_minibatches=1,
    posterior_nearest_goal=True,
    posterior_raw_obs=True,
    posterior_action=False,
    posterior_input_noise=0.1,
    posterior_hidden=(32, 32),
  )
  learner = inforl_jax.make_learner(cfg, data_parallel=False)
  _, post = learner.networks.init(jax.random.PRNGKey(0))
  assert (3, 32) in {x.shape for x in jax.tree.leaves(post)}
  env = learner.env.env
  obs = np.zeros((3, env.observation_size), np.float32)
  obs[:, :3] = env.goals
  obs_q = learner.posterior_obs(jnp.asarray(obs), jnp.full(obs.shape, 7.0), 0)
  np.testing.assert_array_equal(obs_q, env.nearest_goal_features(jnp.asarray(obs)))
  sharp = inforl_jax.make_learner(
    dataclasses.replace(cfg, posterior_nearest_goal_scale=0.02), data_parallel=False
  )
  between = jnp.asarray((obs[:1] + obs[1:2]) / 2 + np.eye(1, obs.shape[1], 0, np.float32) * 0.01)
  np.testing.assert_array_equal(
    sharp.posterior_obs(between, between, 0), env.nearest_goal_features(between, 0.02)
  )
  with pytest.raises(inforl_jax.ConfigError, match="posterior_nearest_goal_scale"):
    dataclasses.replace(cfg, posterior_nearest_goal_scale=0.0).resolved()
  closeness = inforl_jax.make_learner(
    dataclasses.replace(cfg, posterior_nearest_goal_softmax=False), data_parallel=False
  )
  np.testing.assert_array_equal(
    closeness.posterior_obs(between, between, 0),
    env.nearest_goal_features(between, softmax=False),
  )
  with pytest.raises(inforl_jax.ConfigError, match="--posterior-nearest-goal true"):
    dataclasses.replace(
      cfg, posterior_nearest_goal=False, posterior_nearest_goal_softmax=False
    ).resolved()
  faded = inforl_jax.make_learner(
    dataclasses.replace(cfg, posterior_nearest_goal_scale=0.02, posterior_nearest_goal_reach=0.1),
    data_parallel=False,
  )
  np.testing.assert_array_equal(
    faded.posterior_obs(between, between, 0), env.nearest_goal_features(between, 0.02, reach=0.1)
  )
  for bad in (dict(posterior_nearest_goal_softmax=False), dict(posterior_nearest_goal=False)):
    with pytest.raises(inforl_jax.ConfigError, match="posterior_nearest_goal_reach fades"):
      dataclasses.replace(cfg, posterior_nearest_goal_reach=0.1, **bad).resolved()
  with pytest.raises(inforl_jax.ConfigError, match="finite length >= 0"):
    dataclasses.replace(cfg, posterior_nearest_goal_reach=-0.1).resolved()
  linear = inforl_jax.make_learner(
    dataclasses.replace(cfg, posterior_nearest_goal_scale=0.05, posterior_nearest_goal_linear=True),
    data_parallel=False,
  )
  np.testing.assert_array_equal(
    linear.posterior_obs(between, between, 0),
    env.nearest_goal_features(between, 0.05, linear=True),
  )
  for bad in (dict(posterior_nearest_goal_softmax=False), dict(posterior_nearest_goal=False)):
    with pytest.raises(inforl_jax.ConfigError, match="posterior_nearest_goal_linear changes"):
      dataclasses.replace(cfg, posterior_nearest_goal_linear=True, **bad).resolved()
  # the scale shrinks geometrically from 10 to 2 cm over iterations 2 to 6
  spi = cfg.steps_per_iteration
  fall = dict(posterior_sharpen_start_steps=2 * spi, posterior_sharpen_steps=4 * spi)
  sharpening = inforl_jax.make_learner(
    dataclasses.replace(cfg, posterior_nearest_goal_final_scale=0.02, **fall),
    data_parallel=False,
  )
  for it, scale in ((0, 0.1), (1, 0.1), (3, (0.1 * 0.02) ** 0.5), (5, 0.02), (50, 0.02)):
    np.testing.assert_allclose(
      sharpening.posterior_obs(between, between, jnp.int32(it)),
      env.nearest_goal_features(between, scale),
      rtol=1e-5,
      atol=1e-6,
      err_msg=str(it),
    )
  with pytest.raises(inforl_jax.ConfigError, match="--posterior-sharpen-steps > 0"):
    dataclasses.replace(cfg, posterior_nearest_goal_final_scale=0.02).resolved()
  with pytest.raises(inforl_jax.ConfigError, match="finite length >= 0"):
    dataclasses.replace(cfg, posterior_nearest_goal_final_scale=-0.02, **fall).resolved()
  noisy, _ = learner.posterior_inputs(jax.random.PRNGKey(1), obs_q, jnp.zeros((3, 4)))
  assert noisy.shape == (3, 3) and np.all(noisy != obs_q)
  q = learner.networks.posterior_fn(post, noisy, jnp.zeros((3, 4)))
  assert q.shape == (3, 3)


@pytest.mark.parametrize(
  "kw,msg",
  [
    (dict(env=NAMES[2], posterior_nearest_goal=True), "--posterior-raw-obs true"),
    (dict(env="toy_point", posterior_nearest_goal=True, posterior_raw_obs=True), "no goals"),
  ],
)
def test_nearest_goal_posterior_needs_the_raw_obs_and_goals(kw, msg):
  with pytest.raises(inforl_jax.ConfigError, match=msg):
    inforl_jax.make_learner(inforl_jax.Config(**kw), data_parallel=False)


def test_cell_novelty_pays_a_goal_no_code_takes_more_than_a_shared_one():
  """`posterior_cell_novelty`: -sum_k f_k log p_k - log N with p the batch's visits to each
  goal's cell: 0 in a cell visited 1/N of the time, -log 2 in one visited twice as often, log N
  at most (a cell visited less than 1/N^2 of the time), 0 everywhere when visits are even."""
  from inforl_jax.learner import cell_novelty

  eye = np.eye(4, dtype=np.float32)
  r = np.asarray(cell_novelty(jnp.asarray(eye[[0, 1, 3, 3]])))
  np.testing.assert_allclose(r, [0.0, 0.0, -np.log(2), -np.log(2)], atol=1e-6)
  crowded = np.asarray(cell_novelty(jnp.asarray(eye[[0] * 19 + [1]])))
  np.testing.assert_allclose(crowded[-1], np.log(4), atol=1e-6)  # p = 1/20, floored at 1/16
  assert crowded[-1] > crowded[0] + 1.0
  even = cell_novelty(jnp.asarray(np.tile(eye, (3, 1)).reshape(3, 4, 4)))
  assert even.shape == (3, 4)
  np.testing.assert_allclose(even, 0.0, atol=1e-6)
  soft = jnp.asarray([[0.5, 0.5, 0.0, 0.0], [0.0, 0.0, 0.5, 0.5]])
  np.testing.assert_allclose(cell_novelty(soft), 0.0, atol=1e-6)
  cfg = inforl_jax.Config(
    env=NAMES[4], posterior_nearest_goal=True, posterior_raw_obs=True, posterior_cell_novelty=True
  )
  cfg.resolved()
  for bad in (dict(posterior_nearest_goal=False), dict(posterior_nearest_goal_softmax=False)):
    with pytest.raises(inforl_jax.ConfigError, match="posterior_cell_novelty counts visits"):
      dataclasses.replace(cfg, **bad).resolved()
