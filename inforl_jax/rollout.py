"""Collecting experience: one unroll of T steps of every env, as a `lax.scan`."""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
from brax.envs.base import State
from flax import struct

from inforl_jax.wrapper import StepOutput, TrainingEnv


@struct.dataclass
class Transition:
  """One step of every env; leaves `[T, B, ...]` after an unroll."""

  obs: jax.Array
  """Raw (unnormalized) observation the action was taken in `[..., obs_size]`."""
  code: jax.Array
  """Code of the episode `[..., code_size]`."""
  raw_action: jax.Array
  """Pre-tanh action `u` (PPO ratios are taken on it) `[..., action_size]`."""
  action: jax.Array
  """tanh(u), what the env received (the posterior's input) `[..., action_size]`."""
  log_prob: jax.Array
  """log pi_old(u | s, c) `[...]`."""
  reward: jax.Array
  """Env reward `[...]` (the posterior reward is added later, per iteration)."""
  termination: jax.Array
  truncation: jax.Array
  next_obs: jax.Array
  """Observation after the step, before auto-reset `[..., obs_size]`."""
  episode_return: jax.Array
  episode_length: jax.Array
  nan: jax.Array
  metrics: dict


# (key, obs [B, obs], code [B, code]) -> (raw_action, action, log_prob)
ActFn = Callable[[jax.Array, jax.Array, jax.Array], tuple[jax.Array, jax.Array, jax.Array]]


def unroll(
  env: TrainingEnv,
  state: State,
  act: ActFn,
  key: jax.Array,
  length: int,
  pool: State,
  split: Callable = lambda tree: tree,
) -> tuple[State, Transition]:
  """Steps all envs `length` times with `act`; returns the final state and `[T, B]` data.

  Slots whose episode ends restart from the same slot of `pool` (fresh reset states, see
  `envs.py`) with a new code. `split` marks the env axis of a `[B, ...]` pytree as sharded over
  devices (identity on one device).
  """

  def one_step(state: State, key_t: jax.Array):
    state = split(state)
    key_act, key_reset = jax.random.split(key_t)
    code = state.info["code"]
    raw_action, action, log_prob = act(key_act, state.obs, code)
    nxt, out = env.step(state, action, pool, key_reset)
    return nxt, _transition(state.obs, code, raw_action, action, log_prob, out)

  return jax.lax.scan(one_step, state, jax.random.split(key, length))


def _transition(obs, code, raw_action, action, log_prob, out: StepOutput) -> Transition:
  return Transition(
    obs=obs,
    code=code,
    raw_action=raw_action,
    action=action,
    log_prob=log_prob,
    reward=out.reward,
    termination=out.termination,
    truncation=out.truncation,
    next_obs=out.next_obs,
    episode_return=out.episode_return,
    episode_length=out.episode_length,
    nan=out.nan,
    metrics=out.metrics,
  )


def finished_episode_stats(data: Transition) -> dict[str, jax.Array]:
  """Mean return/length over episodes that ended in `data`, and how many did (NaN if none)."""
  done = jnp.maximum(data.termination, data.truncation)
  n = jnp.sum(done)
  mean = lambda x: jnp.where(n > 0, jnp.sum(x * done) / jnp.maximum(n, 1.0), jnp.nan)  # noqa: E731
  return {
    "episode_return": mean(data.episode_return),
    "episode_length": mean(data.episode_length),
    "episodes": n,
  }
