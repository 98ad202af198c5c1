"""Env sizes from shapes alone."""

import functools

import jax


class ShapeObservationSize:
  """Mixin for Brax envs: `observation_size` from the traced shape of `reset`.

  Brax's `PipelineEnv.observation_size` runs `reset` eagerly, one op at a time: 67 s for
  Humanoid on a 2-core CPU, against well under a second to trace it. Put it first among the bases.
  """

  @functools.cached_property
  def observation_size(self) -> int:
    return int(jax.eval_shape(self.reset, jax.random.PRNGKey(0)).obs.shape[-1])
