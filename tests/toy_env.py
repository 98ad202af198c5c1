"""A physics-free env with the Brax `Env` interface, for fast tests of the wrapper and trainer.

A point on a line: obs = [position, velocity]; the action pushes it. Reward = -action_cost * a^2, so any
behaviour that keeps actions small is near optimal and the only reason to use the code is the
posterior reward. The episode terminates when |position| > 2. An action >= `nan_above` (never
produced by a tanh policy) makes the physics return NaN, to test the NaN guard.
`hang_after_steps` > 0 makes the process hang (sleep) once that many env steps have been taken
(counted over the batch), to kill a run at a chosen point.
"""

import time

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.base import State
from flax import struct


@struct.dataclass
class PointState:
  q: jax.Array
  qd: jax.Array


class PointEnv:
  observation_size = 2
  action_size = 1

  def __init__(self, nan_above: float = 5.0, action_cost: float = 0.1, hang_after_steps: int = 0):
    self.nan_above = nan_above
    self.action_cost = action_cost
    self.hang_after_steps = hang_after_steps
    self._steps = 0

  def _count(self, x) -> None:
    self._steps += int(np.size(x))
    if self._steps > self.hang_after_steps:
      time.sleep(10**6)

  def reset(self, rng: jax.Array) -> State:
    q = jax.random.uniform(rng, (1,), minval=-0.5, maxval=0.5)
    ps = PointState(q=q, qd=jnp.zeros((1,)))
    zero = jnp.zeros((), jnp.float32)
    return State(
      pipeline_state=ps,
      obs=jnp.concatenate([ps.q, ps.qd]),
      reward=zero,
      done=zero,
      metrics={"position": zero},
      info={"start": q[0]},
    )

  def step(self, state: State, action: jax.Array) -> State:
    ps = state.pipeline_state
    if self.hang_after_steps:
      jax.debug.callback(self._count, ps.q[0])
    qd = 0.5 * ps.qd + 0.2 * action
    q = ps.q + qd
    q = jnp.where(action[0] >= self.nan_above, jnp.nan, q)
    ps = PointState(q=q, qd=qd)
    done = jnp.where(jnp.abs(q[0]) > 2.0, 1.0, 0.0)
    return state.replace(
      pipeline_state=ps,
      obs=jnp.concatenate([q, qd]),
      reward=-self.action_cost * jnp.sum(action**2),
      done=done,
      metrics={"position": q[0]},
    )
