"""The InfoRL paper's locomotion envs (section 4): Brax Ant/Walker2d/Humanoid, new forward reward.

Each class subclasses Brax's env and keeps its physics, observation, healthy reward, control cost
and termination; only the forward reward changes, so that several behaviours earn the same return
and a latent code can choose between them:

* `AntDirection`: moving away from the origin in any direction pays the planar speed.
* `Walker2dSpeed`, `HumanoidSpeed`: moving forward (+x) faster than `d_threshold` per step pays 1,
  whatever the speed.

The formulas are the pure functions `direction_forward_reward` and `speed_forward_reward`.
The speed envs can also append to the observation an exponential average of the forward
velocity (`velocity_average_s`), for a posterior that reads a gait's speed; off by default.

`physics` picks the MJX implementation that steps them (`envs_mjx.physics`: JAX, Brax's pipeline,
or MuJoCo Warp); every step also writes the `physics_overflow` metric (1.0 where a Warp step ran
out of contact or constraint room, always 0.0 on JAX).

Unlike Brax's originals, `reset` and `step` return states whose leaves have identical shapes,
dtypes and weak types (reward, done and every metric are float32 scalars, never weakly-typed
Python floats): the trainer feeds both to the same jitted functions and `lax.scan` carries, where a
weak-type mismatch means a recompile (~10 s per MJX function on CPU) or a carry-type error.
"""

from typing import Any

import jax
import jax.numpy as jnp
import mujoco
from brax import math
from brax.envs import ant, humanoid, walker2d
from brax.envs.base import State

from envs_mjx import physics as physics_impl
from envs_mjx._shapes import ShapeObservationSize
from envs_mjx.physics import Physics

_F32 = jnp.float32


def _f32(x: Any) -> jax.Array:
  """`x` as a strongly-typed float32 array (Python floats and bools would be weak / bool)."""
  return jnp.asarray(x, _F32)


def direction_forward_reward(
  pos_prev_xy: jax.Array, pos_xy: jax.Array, dt: float | jax.Array
) -> jax.Array:
  """AntDirection's forward reward: planar speed when moving away from the origin, else 0.

  `‖pos − pos_prev‖ / dt` if `‖pos‖ > ‖pos_prev‖` (strictly: equal norms pay 0), else 0.

  Args:
    pos_prev_xy: (..., 2) planar position before the step.
    pos_xy: (..., 2) planar position after the step.
    dt: env step duration (s).

  Returns:
    (...) float32 reward (m/s).
  """
  pos_prev_xy, pos_xy = _f32(pos_prev_xy), _f32(pos_xy)
  # Squared norms give the same ordering as norms and keep the "equal norm" case exact.
  moved_away = jnp.sum(jnp.square(pos_xy), -1) > jnp.sum(jnp.square(pos_prev_xy), -1)
  speed = jnp.linalg.norm(pos_xy - pos_prev_xy, axis=-1) / _f32(dt)
  return jnp.where(moved_away, speed, 0.0).astype(_F32)


def speed_forward_reward(
  x_prev: jax.Array, x: jax.Array, d_threshold: float | jax.Array, ramp: bool = False
) -> jax.Array:
  """Walker2dSpeed/HumanoidSpeed's forward reward: 1 if `x − x_prev > d_threshold` (strict), else 0.

  With `ramp` (not the paper's): `clip((x − x_prev) / d_threshold, −1, 1)`, which rises linearly
  from 0 standing still to the same 1 at the threshold and beyond, and is as negative backward, so
  that a first slow step forward already pays a little and rocking in place nets nothing.

  Args:
    x_prev: (...) x position before the step (m).
    x: (...) x position after the step (m).
    d_threshold: per-step displacement (m) above which the robot counts as moving forward.
    ramp: the linear ramp instead of the step.

  Returns:
    (...) float32 reward in {0, 1} (with `ramp`: in [−1, 1]).
  """
  dx, d = _f32(x) - _f32(x_prev), _f32(d_threshold)
  if ramp:
    return jnp.clip(dx / d, -1.0, 1.0).astype(_F32)
  return jnp.where(dx > d, 1.0, 0.0).astype(_F32)


class AntDirection(ShapeObservationSize, ant.Ant):
  """Brax Ant, rewarded for moving away from the origin in any planar direction (paper §4).

  Reward = `direction_forward_reward(torso_xy_prev, torso_xy, dt)` + healthy_reward − ctrl_cost
  (the contact cost is 0, as in Brax), dt = 0.05 s. Termination when the torso height leaves
  `healthy_z_range`, as in Brax.

  The formula pays the outward half of any radial jitter, so flailing in place earns forward
  reward: measured over 64 episodes, uniform random actions earn 0.96 per step while their net
  radial speed is 0.26 m/s (zero action: 0.04 per step). That is the paper's definition and is
  kept; a policy still gains most by moving straight out, which is what the latent code varies.

  The observation is Brax's (27,) with the torso (x, y) excluded by default
  (`exclude_current_positions_from_observation=True`); the heading (torso quaternion) is observed,
  which after moving straight out from the origin tells the direction of travel.

  Metrics (Brax's names, float32 scalars): `reward_forward` and `forward_reward` (both the new
  forward reward), `reward_survive`, `reward_ctrl`, `reward_contact`, `x_position`, `y_position`
  (torso), `distance_from_origin` (3-D torso norm, as in Brax), `x_velocity`, `y_velocity` (torso,
  m/s).
  """

  velocity_obs_indices = (13, 14)
  """Observation entries holding the torso's (x, y) velocity (`qvel[:2]`): what
  `Config.posterior_obs_indices` gives Q' for a posterior on where the ant goes."""

  def __init__(
    self,
    backend: str = "mjx",
    physics: Physics | str = "jax",
    lift_only_reset: bool = True,
    **kwargs: Any,
  ):
    """`physics`: the MJX implementation (`envs_mjx.physics`); `lift_only_reset`: the reset's
    noise on the torso height only lifts it (`reset`), False: Brax's reset; `kwargs` go to
    `brax.envs.ant.Ant` (ctrl_cost_weight=0.5, healthy_reward=1.0, terminate_when_unhealthy=True,
    healthy_z_range=(0.2, 1.0), reset_noise_scale=0.1,
    exclude_current_positions_from_observation=True, n_frames=5, ...)."""
    super().__init__(backend=backend, **kwargs)
    physics_impl.use_physics(self, physics)
    self._lift_only_reset = bool(lift_only_reset)

  def reset(self, rng: jax.Array) -> State:
    """Brax's reset (uniform q noise, normal qd noise, the same draws from `rng`), except that
    the torso's height noise is |u|: the ant starts 0-10 cm above its standing pose (0.55 m)
    and drops onto its feet. Brax's u < 0 puts the feet up to 10 cm into the floor, and MJX's
    contacts then throw it out of its healthy range within a second: with zero action, 13-15%
    of Brax's starts end within 60 steps, under 1% of these (measured over 512 starts twice;
    the paper's Gym Ant-v2 also starts the torso above its standing height, at 0.75 m).
    Returns a fresh state."""
    if not self._lift_only_reset:
      return _zero_metrics(super().reset(rng), _ANT_METRICS)
    _, rng1, rng2 = jax.random.split(rng, 3)
    hi = self._reset_noise_scale
    noise = jax.random.uniform(rng1, (self.sys.q_size(),), minval=-hi, maxval=hi)
    q = self.sys.init_q + noise.at[2].set(jnp.abs(noise[2]))
    qd = hi * jax.random.normal(rng2, (self.sys.qd_size(),))
    ps = self.pipeline_init(q, qd)
    zero = jnp.zeros((), _F32)
    return _zero_metrics(State(ps, self._get_obs(ps), zero, zero, {}), _ANT_METRICS)

  def step(self, state: State, action: jax.Array) -> State:
    """One env step; `action`: (8,) in [-1, 1]."""
    ps0 = state.pipeline_state
    assert ps0 is not None
    ps = self.pipeline_step(ps0, action)

    velocity = (ps.x.pos[0] - ps0.x.pos[0]) / self.dt
    forward_reward = direction_forward_reward(ps0.x.pos[0, :2], ps.x.pos[0, :2], self.dt)

    z = ps.x.pos[0, 2]
    min_z, max_z = self._healthy_z_range
    is_healthy = _f32((z >= min_z) & (z <= max_z))
    healthy_reward, done = _healthy_and_done(self, is_healthy)
    ctrl_cost = self._ctrl_cost_weight * jnp.sum(jnp.square(action))
    contact_cost = 0.0  # Brax's Ant does not implement contact forces either.

    reward = forward_reward + healthy_reward - ctrl_cost - contact_cost
    metrics = dict(
      reward_forward=forward_reward,
      reward_survive=healthy_reward,
      reward_ctrl=-ctrl_cost,
      reward_contact=-contact_cost,
      x_position=ps.x.pos[0, 0],
      y_position=ps.x.pos[0, 1],
      distance_from_origin=math.safe_norm(ps.x.pos[0]),
      x_velocity=velocity[0],
      y_velocity=velocity[1],
      forward_reward=forward_reward,
    )
    return _finish(state, ps, self._get_obs(ps), reward, done, metrics)


_ANT_METRICS = (
  "reward_forward",
  "reward_survive",
  "reward_ctrl",
  "reward_contact",
  "x_position",
  "y_position",
  "distance_from_origin",
  "x_velocity",
  "y_velocity",
  "forward_reward",
)
_WALKER_METRICS = (
  "reward_forward",
  "reward_ctrl",
  "reward_healthy",
  "x_position",
  "x_velocity",
  "forward_reward",
  "y_position",
)
_HUMANOID_METRICS = (
  "forward_reward",
  "reward_linvel",
  "reward_quadctrl",
  "reward_alive",
  "x_position",
  "y_position",
  "distance_from_origin",
  "x_velocity",
  "y_velocity",
)


class _SpeedEnv:
  """What the speed envs share: their own constructor options, `d_threshold`, and a reset with
  their metrics (`_METRICS`) zeroed and the velocity average started. Between
  `ShapeObservationSize` and the Brax env among the bases."""

  _METRICS: tuple[str, ...] = ()

  def _set_speed_options(
    self, d_threshold: float, forward_ramp: bool, velocity_average_s: float
  ) -> None:
    """The speed envs' own constructor arguments, checked, onto the env."""
    if velocity_average_s < 0:
      raise ValueError(f"velocity_average_s must be >= 0 (0 = none), got {velocity_average_s}")
    self._d_threshold = d_threshold
    self._forward_ramp = forward_ramp
    self._velocity_average_s = float(velocity_average_s)

  @property
  def d_threshold(self) -> float:
    return self._d_threshold

  def reset(self, rng: jax.Array) -> State:
    """Brax's reset (uniform q and qd noise); `rng`: PRNG key. Returns a fresh state."""
    state = _zero_metrics(super().reset(rng), self._METRICS)  # type: ignore[misc]
    return state.replace(obs=_with_average(self, state.obs))


class Walker2dSpeed(ShapeObservationSize, _SpeedEnv, walker2d.Walker2d):
  """Brax Walker2d, rewarded 1 per step for moving forward faster than a threshold (paper §4).

  Reward = `forward_reward_weight * speed_forward_reward(x_prev, x, d_threshold)` + healthy_reward
  − ctrl_cost, with x the TORSO x position (what Brax's Walker2d uses for its velocity) and
  dt = 4 × 0.002 = 0.008 s. Termination as in Brax (torso height outside `healthy_z_range` or torso
  pitch outside `healthy_angle_range`).

  `d_threshold` default 0.005 m per step = 0.625 m/s (speed = d_threshold / dt). Measured on this
  env (with Brax's Walker2d solver, before `fast_solver`), 64 episodes per policy from Brax's
  reset noise, per-step torso dx while alive:
    * zero action (stands, then topples backward after ~105 steps): max dx 0.00007 m (0.008 m/s);
    * uniform random actions in [-1, 1] (falls in ~18 steps): max 0.00427 m (0.53 m/s), 99th
      percentile 0.0019 m;
    * zero action from a 0.2 rad forward lean (falls forward, ~75 steps): max 0.00352 m (0.44 m/s).
  None of these steps pays at 0.005 m (at 0.004 m random flailing already scores), so standing,
  flailing and toppling from a lean earn nothing, while a slow walk (~0.6–1 m/s for a body with
  ~1 m legs) and every faster gait pay the same 1, which is what lets the latent code pick the
  speed. A hard fall cannot be told from walking by speed (from a 0.5 rad lean the torso reaches
  1.57 m/s and 28 of its 57 steps pay), but it ends the episode and with it the healthy reward.

  Brax's healthy reward (1.0) is kept: Brax's forward reward pays 1 at 1 m/s, so the 0/1 forward
  reward keeps Brax's balance between surviving and moving forward, and walking doubles the
  per-step reward of standing still (measured zero-action return: 110 over ~105 steps).

  Walker2d is planar (x–z), so the `y_position` metric is identically 0.

  Solver: with the MJX backend the constraint solver gets the settings Brax already gives its MJX
  Ant and Humanoid (Newton, 1 iteration, 4 line-search iterations, Euler damping off); Brax's
  Walker2d keeps its XML's 4 iterations and MuJoCo's 50 line-search iterations. Measured on the
  2-core CPU (64 envs, random actions): 1.6k → 18k env steps/s, and a zero-action episode still
  topples after ~100 steps (104 against 102). `fast_solver=False` restores Brax's solver.

  Metrics (float32 scalars): Brax's `reward_forward` (the new forward reward, weighted),
  `reward_ctrl`, `reward_healthy`, `x_position` (torso), `x_velocity` (torso, m/s), plus
  `forward_reward` (= `reward_forward`) and `y_position` (0).
  """

  velocity_obs_indices = (8,)
  """Observation entry holding the torso's x velocity (`qvel[0]`)."""

  _METRICS = _WALKER_METRICS

  def __init__(
    self,
    d_threshold: float = 0.005,
    forward_ramp: bool = False,
    velocity_average_s: float = 0.0,
    backend: str = "mjx",
    fast_solver: bool = True,
    physics: Physics | str = "jax",
    **kwargs: Any,
  ):
    """Args:
    d_threshold: per-step torso x displacement (m) above which the step pays the forward reward.
    forward_ramp: the forward reward rises linearly to 1 at the threshold
      (`speed_forward_reward(..., ramp=True)`) instead of the paper's step.
    velocity_average_s: > 0 appends to the observation (as its last entry) an exponential
      average of the torso's x velocity with this time constant (s), 0 after a reset: the speed
      of a gait, where one step's velocity swings with the stride. 0 = Brax's observation.
    backend: Brax physics backend.
    fast_solver: with `backend="mjx"`, Brax's MJX solver settings of Ant/Humanoid (see above).
    physics: the MJX implementation (`envs_mjx.physics`).
    **kwargs: to `brax.envs.walker2d.Walker2d` (forward_reward_weight=1.0, ctrl_cost_weight=1e-3,
      healthy_reward=1.0, terminate_when_unhealthy=True, healthy_z_range=(0.8, 2.0),
      healthy_angle_range=(-1.0, 1.0), reset_noise_scale=5e-3, n_frames=4, ...).
    """
    super().__init__(backend=backend, **kwargs)
    if backend == "mjx" and fast_solver:
      self.sys = self.sys.tree_replace(
        {
          "opt.solver": mujoco.mjtSolver.mjSOL_NEWTON,
          "opt.disableflags": mujoco.mjtDisableBit.mjDSBL_EULERDAMP,
          "opt.iterations": 1,
          "opt.ls_iterations": 4,
        }
      )
    physics_impl.use_physics(self, physics)
    self._set_speed_options(d_threshold, forward_ramp, velocity_average_s)

  def step(self, state: State, action: jax.Array) -> State:
    """One env step; `action`: (6,) in [-1, 1]."""
    ps0 = state.pipeline_state
    assert ps0 is not None
    ps = self.pipeline_step(ps0, action)

    x0, x = ps0.x.pos[0, 0], ps.x.pos[0, 0]
    x_velocity = (x - x0) / self.dt
    forward_reward = self._forward_reward_weight * speed_forward_reward(
      x0, x, self._d_threshold, self._forward_ramp
    )

    z, angle = ps.x.pos[0, 2], ps.q[2]
    min_z, max_z = self._healthy_z_range
    min_angle, max_angle = self._healthy_angle_range
    is_healthy = _f32((z > min_z) & (z < max_z) & (angle > min_angle) & (angle < max_angle))
    healthy_reward, done = _healthy_and_done(self, is_healthy)
    ctrl_cost = self._ctrl_cost_weight * jnp.sum(jnp.square(action))

    reward = forward_reward + healthy_reward - ctrl_cost
    metrics = dict(
      reward_forward=forward_reward,
      reward_ctrl=-ctrl_cost,
      reward_healthy=healthy_reward,
      x_position=x,
      x_velocity=x_velocity,
      forward_reward=forward_reward,
      y_position=0.0,  # planar model: no y degree of freedom
    )
    obs = _with_average(self, self._get_obs(ps), state, x_velocity)
    return _finish(state, ps, obs, reward, done, metrics)


class HumanoidSpeed(ShapeObservationSize, _SpeedEnv, humanoid.Humanoid):
  """Brax Humanoid, rewarded 1 per step for moving forward faster than a threshold (paper §4).

  Reward = `forward_reward_weight * speed_forward_reward(com_x_prev, com_x, d_threshold)`
  + healthy_reward − ctrl_cost, with x the CENTER OF MASS x position (what Brax's Humanoid uses for
  its velocity) and dt = 5 × 0.003 = 0.015 s. Termination as in Brax (torso height outside
  `healthy_z_range`). Actions in [-1, 1] are scaled to the actuators' ctrl range as in Brax.

  `forward_reward_weight` defaults to 1.0, not Brax's 1.25: Brax's weight scales a velocity in m/s,
  the paper's forward reward is exactly 1 per forward step.

  `d_threshold` default 0.012 m per step = 0.8 m/s (speed = d_threshold / dt). Measured on this
  env, 64 episodes per policy from Brax's reset noise, per-step center-of-mass dx while alive:
    * zero action (collapses, terminated after ~41 steps): max dx 0.0062 m (0.42 m/s);
    * uniform random actions in [-1, 1] (falls in ~22 steps): max 0.0104 m (0.69 m/s), 99th
      percentile 0.0078 m;
    * zero action from a 0.2 rad forward lean (falls forward, ~38 steps): max 0.0142 m (0.95 m/s).
  No standing, collapsing or flailing step pays at 0.012 m (at 0.0075 m = 0.5 m/s, 1.3% of random
  steps and 44% of lean-fall steps would); a fall from a 0.2 rad lean still pays 7.4 of its 38 steps
  (from 0.5 rad, 9 of 26: falls reach 1.1 m/s and cannot be told from walking by speed) but ends
  the episode and with it 5 per step of healthy reward. Walking at a slow human pace (~1 m/s) and
  anything faster pays the same 1.

  Brax's healthy reward (5.0) is kept: Brax's forward reward `1.25 * v` equals this env's 1 at
  v = 0.8 m/s, the threshold, so the balance between surviving and moving forward is Brax's
  (measured zero-action return: 206 over ~41 steps).

  Metrics (Brax's names, float32 scalars): `forward_reward` and `reward_linvel` (both the new
  forward reward, weighted), `reward_quadctrl`, `reward_alive`, `x_position`, `y_position`,
  `distance_from_origin` (3-D), `x_velocity`, `y_velocity` — all of the center of mass, as in Brax.
  """

  velocity_obs_indices = (22,)
  """Observation entry holding the torso's x velocity (`qvel[0]`, the free joint's)."""

  _METRICS = _HUMANOID_METRICS

  def __init__(
    self,
    d_threshold: float = 0.012,
    forward_reward_weight: float = 1.0,
    forward_ramp: bool = False,
    velocity_average_s: float = 0.0,
    backend: str = "mjx",
    physics: Physics | str = "jax",
    **kwargs: Any,
  ):
    """Args:
    d_threshold: per-step center-of-mass x displacement (m) above which the step pays the
      forward reward.
    forward_reward_weight: scale of the 0/1 forward reward (see the class docstring).
    forward_ramp: the forward reward rises linearly to 1 at the threshold
      (`speed_forward_reward(..., ramp=True)`) instead of the paper's step.
    velocity_average_s: > 0 appends to the observation (as its last entry) an exponential
      average of the center of mass's x velocity with this time constant (s), 0 after a reset.
      0 = Brax's observation.
    backend: Brax physics backend.
    physics: the MJX implementation (`envs_mjx.physics`).
    **kwargs: to `brax.envs.humanoid.Humanoid` (ctrl_cost_weight=0.1, healthy_reward=5.0,
      terminate_when_unhealthy=True, healthy_z_range=(1.0, 2.0), reset_noise_scale=1e-2,
      exclude_current_positions_from_observation=True, n_frames=5, ...).
    """
    super().__init__(forward_reward_weight=forward_reward_weight, backend=backend, **kwargs)
    physics_impl.use_physics(self, physics)
    self._set_speed_options(d_threshold, forward_ramp, velocity_average_s)

  def step(self, state: State, action: jax.Array) -> State:
    """One env step; `action`: (17,) in [-1, 1]."""
    # Brax's Humanoid takes actions in [-1, 1] and maps them to the actuator ctrl range.
    action_min = self.sys.actuator.ctrl_range[:, 0]
    action_max = self.sys.actuator.ctrl_range[:, 1]
    action = (action + 1) * (action_max - action_min) * 0.5 + action_min

    ps0 = state.pipeline_state
    assert ps0 is not None
    ps = self.pipeline_step(ps0, action)

    com_before, *_ = self._com(ps0)
    com_after, *_ = self._com(ps)
    velocity = (com_after - com_before) / self.dt
    forward_reward = self._forward_reward_weight * speed_forward_reward(
      com_before[0], com_after[0], self._d_threshold, self._forward_ramp
    )

    z = ps.x.pos[0, 2]
    min_z, max_z = self._healthy_z_range
    is_healthy = _f32((z >= min_z) & (z <= max_z))
    healthy_reward, done = _healthy_and_done(self, is_healthy)
    ctrl_cost = self._ctrl_cost_weight * jnp.sum(jnp.square(action))

    reward = forward_reward + healthy_reward - ctrl_cost
    metrics = dict(
      forward_reward=forward_reward,
      reward_linvel=forward_reward,
      reward_quadctrl=-ctrl_cost,
      reward_alive=healthy_reward,
      x_position=com_after[0],
      y_position=com_after[1],
      distance_from_origin=jnp.linalg.norm(com_after),
      x_velocity=velocity[0],
      y_velocity=velocity[1],
    )
    obs = _with_average(self, self._get_obs(ps, action), state, velocity[0])
    return _finish(state, ps, obs, reward, done, metrics)


# Metric names per env (with `physics_overflow`, which `_finish` adds): reset zeroes exactly these
# and step writes exactly these, so both return the same pytree structure.


def _with_average(
  env: Any, obs: jax.Array, state: State | None = None, velocity: jax.Array | None = None
) -> jax.Array:
  """`obs` with the exponential average of the forward velocity appended, where the env keeps
  one: 0 after a reset (no `state`), else the last one (`state.obs`'s last entry) moved
  `dt / velocity_average_s` of the way to this step's `velocity`."""
  if not env._velocity_average_s > 0:
    return obs
  if state is None:
    return jnp.append(obs, _f32(0.0))
  rate = jnp.minimum(env.dt / env._velocity_average_s, 1.0)
  return jnp.append(obs, _f32(state.obs[-1] + rate * (velocity - state.obs[-1])))


def _healthy_and_done(env: Any, is_healthy: jax.Array) -> tuple[jax.Array, jax.Array]:
  """Brax's healthy reward and done from a float32 0/1 `is_healthy`, both float32 scalars.

  As in Brax, with termination the healthy reward is paid unconditionally (the episode ends
  instead); without it, it is paid only while healthy and done stays 0.
  """
  if env._terminate_when_unhealthy:
    return _f32(env._healthy_reward), 1.0 - is_healthy
  return env._healthy_reward * is_healthy, _f32(0.0)


def _zero_metrics(state: State, names: tuple[str, ...]) -> State:
  """`state` with float32 reward/done and the metrics `names` (plus any others it had) zeroed."""
  zero = jnp.zeros((), _F32)
  names = (*names, physics_impl.OVERFLOW_METRIC)
  metrics = {**jax.tree.map(_f32, state.metrics), **{k: zero for k in names}}
  return state.replace(reward=zero, done=zero, metrics=metrics)


def _finish(
  state: State, pipeline_state: Any, obs: jax.Array, reward: Any, done: Any, metrics: dict
) -> State:
  """The next state, every reward/done/metric cast to a float32 scalar, with `physics_overflow`
  added.

  Metrics not written by this step (e.g. added by a wrapper) are kept, as `dict.update` does in
  Brax.
  """
  metrics = {**metrics, physics_impl.OVERFLOW_METRIC: physics_impl.overflowed(pipeline_state)}
  metrics = {**state.metrics, **{k: _f32(v) for k, v in metrics.items()}}
  return state.replace(
    pipeline_state=pipeline_state, obs=obs, reward=_f32(reward), done=_f32(done), metrics=metrics
  )
