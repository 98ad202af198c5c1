"""Generalized advantage estimation with termination and truncation kept apart."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def compute_gae(
  rewards: jax.Array,
  values: jax.Array,
  next_values: jax.Array,
  termination: jax.Array,
  truncation: jax.Array,
  discount: float,
  gae_lambda: float,
) -> tuple[jax.Array, jax.Array]:
  """Advantages and value targets, all `[T, B]`.

  Args:
    rewards: r_t `[T, B]`.
    values: V(s_t) `[T, B]`.
    next_values: V(s'_t) `[T, B]`, the value of the observation *after* step t, before any
      auto-reset. Using it (rather than V(s_{t+1}), which after a reset belongs to the next
      episode) is what lets a truncated step bootstrap correctly instead of being dropped.
    termination: 1 where s'_t is terminal: no bootstrap `[T, B]`.
    truncation: 1 where the episode was cut by the time limit at t: bootstrap from s'_t, but the
      advantage recursion must not run into the next episode `[T, B]`.
    discount: gamma.
    gae_lambda: lambda.

  Returns:
    `(advantages, value_targets)`, `[T, B]` each, gradients stopped.
  """
  not_term = 1.0 - termination
  not_done = 1.0 - jnp.maximum(termination, truncation)
  deltas = rewards + discount * not_term * next_values - values

  def backward(acc, x):
    delta, nd = x
    acc = delta + discount * gae_lambda * nd * acc
    return acc, acc

  _, adv = jax.lax.scan(backward, jnp.zeros_like(deltas[0]), (deltas, not_done), reverse=True)
  return jax.lax.stop_gradient(adv), jax.lax.stop_gradient(adv + values)
