"""Running observation statistics (parallel Welford update, one batch at a time)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

_STD_EPS = 1e-6
_CLIP = 10.0


@struct.dataclass
class RunningStats:
  count: jax.Array
  """Samples seen so far `[]` (float32: exact to 2^24 per batch, a relative error after)."""
  mean: jax.Array
  """`[obs_size]`."""
  m2: jax.Array
  """Sum of squared deviations from the mean `[obs_size]`."""

  @property
  def std(self) -> jax.Array:
    return jnp.sqrt(self.m2 / jnp.maximum(self.count, 1.0)) + _STD_EPS


def init_stats(obs_size: int) -> RunningStats:
  z = jnp.zeros((obs_size,), jnp.float32)
  return RunningStats(count=jnp.zeros((), jnp.float32), mean=z, m2=z)


def update_stats(
  stats: RunningStats, batch: jax.Array, mask: jax.Array | None = None
) -> RunningStats:
  """Folds `batch [..., obs_size]` into `stats` (Chan et al. parallel combination); entries
  where `mask [...]` is 0 are left out."""
  x = batch.reshape(-1, batch.shape[-1])
  w = jnp.ones(x.shape[0]) if mask is None else mask.reshape(-1).astype(jnp.float32)
  n_b = jnp.sum(w)
  mean_b = jnp.sum(x * w[:, None], 0) / jnp.maximum(n_b, 1.0)
  m2_b = jnp.sum(jnp.square(x - mean_b) * w[:, None], 0)
  n = stats.count + n_b
  delta = mean_b - stats.mean
  mean = stats.mean + delta * n_b / jnp.maximum(n, 1.0)
  m2 = stats.m2 + m2_b + jnp.square(delta) * stats.count * n_b / jnp.maximum(n, 1.0)
  return RunningStats(count=n, mean=mean, m2=m2)


def normalize(stats: RunningStats, obs: jax.Array, enabled: bool = True) -> jax.Array:
  if not enabled:
    return obs
  return jnp.clip((obs - stats.mean) / stats.std, -_CLIP, _CLIP)
