"""The evaluation's rollout (every episode of a plan in one jitted, vmapped program) and the
numbers of each episode: return, length, and the outcome the env declares
(`envs_mjx.Outcome`)."""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from envs_mjx import Outcome
from envs_mjx.physics import OVERFLOW_METRIC
from inforl_jax.learner import Learner, LearnerState
from inforl_jax.normalization import normalize
from inforl_jax.wrapper import physics_finite


def rollout(
  learner: Learner,
  ts: LearnerState,
  codes: jax.Array,
  key: jax.Array,
  deterministic: bool = True,
  record: tuple[int, ...] = (),
  env=None,
) -> dict:
  """Episodes with a per-step code: `codes [T, E, code_size]`, one env per column, no reset,
  stepped by `env` (default the learner's; on Warp physics one with room for E worlds).

  The code may change during an episode (paper fig. 4 right),
  and a step whose physics goes non-finite ends the episode (it is not counted) so one blown-up
  episode cannot turn a summary into NaN.

  Returns dict: `reward`, `alive` (1 while the episode runs, including its terminal step),
  `posterior_accuracy`, `metrics` {name: ...}, all `[T, E]` and 0 after the episode ended;
  `nonfinite [E]` 1 where the episode was ended by non-finite physics, `overflow [E]` 1 where a
  Warp step of the running episode overflowed its capacity; with `record` (episode
  indices) also `q0 [R, nq]` and `q [T, R, nq]`, the generalized positions after reset and after
  every step (for video).
  """
  env = learner.env.env if env is None else env
  prior = learner.prior
  norm = learner.config.normalize_observations
  act = learner.act_fn(ts.params, ts.obs_stats, deterministic)
  length, num = codes.shape[:2]
  key_reset, key_steps = jax.random.split(key)
  state = jax.vmap(env.reset)(jax.random.split(key_reset, num))
  idx = jnp.asarray(record, jnp.int32)

  def step(carry, xs):
    state, alive, bad, overflow = carry
    code, key_t = xs
    _, action, _ = act(key_t, state.obs, code)
    obs_n = normalize(ts.obs_stats, state.obs, norm)
    post = learner.networks.posterior_fn(
      ts.posterior_params, learner.posterior_obs(state.obs, obs_n, ts.iteration), action
    )
    nxt = jax.vmap(env.step)(state, action)
    finite = physics_finite(nxt)
    q = getattr(nxt.pipeline_state, "q", None)
    counted = alive * finite
    out = {
      "reward": counted * nxt.reward,
      "alive": counted,
      "posterior_accuracy": counted * prior.posterior_accuracy(post, code),
      "metrics": jax.tree.map(lambda m: jnp.where(counted > 0, m, 0.0), nxt.metrics),
    }
    if record:
      out["q"] = q[idx]
    bad = jnp.maximum(bad, alive * (1.0 - finite))
    overflow = jnp.maximum(overflow, alive * nxt.metrics.get(OVERFLOW_METRIC, 0.0))
    return (nxt, counted * (1.0 - nxt.done), bad, overflow), out

  ones, zeros = jnp.ones((num,), jnp.float32), jnp.zeros((num,), jnp.float32)
  (_, _, bad, overflow), traj = jax.lax.scan(
    step, (state, ones, zeros, zeros), (codes, jax.random.split(key_steps, length))
  )
  traj["nonfinite"] = bad
  traj["overflow"] = overflow
  if record:
    traj["q0"] = state.pipeline_state.q[idx]
  return traj


def episode_features(traj: dict, outcome: Outcome, dt: float) -> dict:
  """Per-episode numbers `[E]` from a (numpy) rollout: `return`, `length` (alive steps),
  `posterior_accuracy`, `nonfinite`, `outcome`, plus `end_x`, `end_y`, `distance` (direction),
  `success`, `final_distance` and, where the env reports the grip position, `end_x`, `end_y`,
  `end_z` (goal)."""
  alive = np.asarray(traj["alive"], np.float64)
  m = {k: np.asarray(v, np.float64) for k, v in traj["metrics"].items()}
  length = alive.sum(0)
  last = np.maximum(length.astype(np.int64) - 1, 0)
  cols = np.arange(alive.shape[1])

  def final(name):
    return m[name][last, cols]

  f = {
    "return": np.asarray(traj["reward"], np.float64).sum(0),
    "length": length,
    "posterior_accuracy": np.asarray(traj["posterior_accuracy"]).sum(0) / np.maximum(length, 1),
    "nonfinite": np.asarray(traj["nonfinite"], np.float64),
  }
  if outcome.kind == "direction":
    # x/y_velocity are (pos_t - pos_{t-1}) / dt, so their alive sum * dt is end - start exactly.
    dx = (m["x_velocity"] * alive).sum(0) * dt
    dy = (m["y_velocity"] * alive).sum(0) * dt
    f.update(
      outcome=np.rad2deg(np.arctan2(dy, dx)),
      distance=np.hypot(dx, dy),
      end_x=final("x_position"),
      end_y=final("y_position"),
    )
  elif outcome.kind == "speed":
    f["outcome"] = (m["x_velocity"] * alive).sum(0) / np.maximum(length, 1)
  elif outcome.kind == "goal":
    f.update(
      outcome=np.rint(final("nearest_goal")),
      success=final("success"),
      final_distance=final("distance"),
    )
    if "grip_x" in m:  # where each episode ends, to see where each code goes
      f.update(end_x=final("grip_x"), end_y=final("grip_y"), end_z=final("grip_z"))
  else:
    f["outcome"] = final(outcome.metric)
  return f


def positions(traj: dict, episodes: Sequence[int], dt: float) -> list[np.ndarray]:
  """Planar torso path `[length + 1, 2]` of each of `episodes`, start point first (the start is
  recovered from the first step's position and velocity)."""
  x, y = np.asarray(traj["metrics"]["x_position"]), np.asarray(traj["metrics"]["y_position"])
  vx, vy = np.asarray(traj["metrics"]["x_velocity"]), np.asarray(traj["metrics"]["y_velocity"])
  n = np.asarray(traj["alive"]).sum(0).astype(int)
  out = []
  for e in episodes:
    start = [x[0, e] - vx[0, e] * dt, y[0, e] - vy[0, e] * dt]
    out.append(np.concatenate([np.array([start]), np.stack([x[: n[e], e], y[: n[e], e]], 1)]))
  return out
