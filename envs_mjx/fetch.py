"""Fetch multi-goal reach (InfoRL section 4.3) on MJX.

FetchReachDense (gymnasium-robotics 1.4.2) with N fixed goals instead of one random goal: the
dense reward is minus the distance to the NEAREST goal, so reaching any goal is equally good and
the latent code is free to pick one.

Kept from FetchReach: 0.04 s control step (20 substeps of 0.002 s), 50-step episodes (truncation
only), actions in [-1, 1]^4 that move a mocap target welded to the gripper to the gripper's current
position + 0.05 * a[:3] (a[3], the gripper, is ignored: FetchReach blocks it), the fixed mocap
orientation, the deterministic reset state FetchReach reaches after its setup, grip position and
grip velocity * dt in the observation, success = distance < 0.05.

The model is `assets/fetch_reach.xml`, a primitive-geom rewrite of the Fetch arm; its header
comment lists what differs from FetchReach and why.

`physics` picks the MJX implementation (`envs_mjx.physics`): JAX runs the substeps below (with
MuJoCo 4's weld term that MJX 3.17's JAX solver lacks), MuJoCo Warp runs `mjx.step`.
"""

import functools
import os

import jax
import mujoco
import numpy as np
from brax.base import Motion, Transform
from brax.envs.base import PipelineEnv, State
from brax.io import mjcf
from brax.mjx import pipeline as mjx_pipeline
from jax import numpy as jnp
from mujoco import mjx
from mujoco.mjx._src import forward as mjx_forward
from mujoco.mjx._src import math as mjx_math
from mujoco.mjx._src import solver as mjx_solver

from envs_mjx import physics as physics_impl
from envs_mjx._shapes import ShapeObservationSize
from envs_mjx.physics import Physics

XML_PATH = os.path.join(os.path.dirname(__file__), "assets", "fetch_reach.xml")

# Reset state: FetchReach's `_env_setup` (arm at qpos0 with the torso lift at 0, mocap target =
# grip site + (-0.498, 0.005, -0.431 + 0.2) with quat (1, 0, 1, 0), then 10 x 20 substeps) run by
# `compute_reset_state` with native MuJoCo 4.0.1 on XML_PATH. scripts/fetch_reset_state.py
# recomputes it and compares it with gymnasium-robotics' own FetchReach.
# qpos/qvel order: torso_lift, shoulder_pan, shoulder_lift, upperarm_roll, elbow_flex,
# forearm_roll, wrist_flex, wrist_roll.
RESET_QPOS = np.array(
  [
    0.0015383107225961934,
    0.009657578608908113,
    -0.8251776772865136,
    -0.0030516212722257706,
    1.4438237299076158,
    0.002579414462543817,
    0.9530837799855625,
    0.005924760297170658,
  ]
)
RESET_QVEL = np.array(
  [
    0.004128090886115441,
    0.000725620960733022,
    0.0067689775051483604,
    -0.001389651551463516,
    0.002790558703235083,
    0.001174968411190169,
    -0.009517460542686608,
    -0.000989205680155756,
  ]
)
RESET_MOCAP_POS = np.array([1.3418000000000003, 0.7491, 0.555])
RESET_MOCAP_QUAT = np.array([0.7071067811865475, 0.0, 0.7071067811865475, 0.0])
RESET_GRIP_POS = np.array([1.3417981128125924, 0.7491007360005275, 0.534794356014839])
"""robot0:grip at the reset state (FetchReach's: 1.3418, 0.7491, 0.5347)."""

RESET_NOISE_SCALE = 0.03
"""Default half-width (rad) of the uniform noise on each arm joint at reset: the grip starts
about 2 cm (up to ~5 cm) from FetchReach's rest position."""
DISTANCE_THRESHOLD = 0.05
"""FetchReach's success radius (m)."""
ACTION_SCALE = 0.05
"""FetchReach's `pos_ctrl *= 0.05`: metres of mocap offset per unit action."""
EPISODE_LENGTH = 50
"""FetchReach's max_episode_steps."""
NEAREST_GOAL_SCALE = 0.1
"""Length (m) of `nearest_goal_features`' softmax: 5 cm nearer one of two goals 30 cm apart
than the other (the middle of them at the start) gives it 0.95."""
_ROT_CTRL = np.array([1.0, 0.0, 1.0, 0.0], np.float32)
_SETUP_TARGET_OFFSET = np.array([-0.498, 0.005, -0.431 + 0.2])  # gripper_extra_height = 0.2


def compute_reset_state(xml_path: str = XML_PATH) -> dict[str, np.ndarray]:
  """Runs FetchReach's setup with native MuJoCo on `xml_path`.

  Returns:
    dict of float64 arrays: qpos [nq], qvel [nv], mocap_pos [3], mocap_quat [4] (normalised, as
    MuJoCo uses it), grip_pos [3] (robot0:grip after the setup).
  """
  m = mujoco.MjModel.from_xml_path(xml_path)
  d = mujoco.MjData(m)
  mujoco.mj_forward(m, d)
  d.mocap_pos[0] = d.site("robot0:grip").xpos + _SETUP_TARGET_OFFSET
  d.mocap_quat[0] = _ROT_CTRL
  mujoco.mj_step(m, d, nstep=10 * 20)
  mujoco.mj_forward(m, d)
  return {
    "qpos": d.qpos.copy(),
    "qvel": d.qvel.copy(),
    "mocap_pos": d.mocap_pos[0].copy(),
    "mocap_quat": d.mocap_quat[0] / np.linalg.norm(d.mocap_quat[0]),
    "grip_pos": d.site("robot0:grip").xpos.copy(),
  }


def goal_layout(
  n_goals: int,
  radius: float = 0.15,
  first_angle: float = np.pi / 2,
  center: np.ndarray = RESET_GRIP_POS,
) -> np.ndarray:
  """Goals on a horizontal circle around the reset grip position.

  Goal k sits at angle `first_angle + 2 pi k / n_goals` from +x, counter-clockwise seen from
  above; the default puts goal 0 at +y (the robot's left), so N = 2 gives +y, -y and N = 4 gives
  +y, -x, -y, +x. All goals are at the start height (z ~ 0.535, 12 cm above where the table stops
  the grip), inside FetchReach's +-0.15 goal box, and `radius` from the start, so the start is
  equally far from every goal.

  Returns:
    (n_goals, 3) float64 goal positions (m).
  """
  angles = first_angle + 2 * np.pi * np.arange(n_goals) / n_goals
  offsets = np.stack([np.cos(angles), np.sin(angles), np.zeros(n_goals)], axis=-1)
  return np.asarray(center, np.float64) + radius * offsets


@functools.cache
def _reset_pipeline_state(xml_path: str):
  """Brax/MJX pipeline state at the reset constants, with numpy leaves.

  Computed once per process (one forward-pass compile, shared by every N) so that reset returns
  a constant and jitting it compiles nothing. Must run outside any jax transformation.
  """
  sys = mjcf.load_model(mujoco.MjModel.from_xml_path(xml_path))
  ps = jax.jit(mjx_pipeline.init)(
    sys, jnp.asarray(RESET_QPOS, jnp.float32), jnp.asarray(RESET_QVEL, jnp.float32)
  )
  ps = jax.device_get(ps)
  return ps.replace(
    mocap_pos=RESET_MOCAP_POS.astype(np.float32)[None],
    mocap_quat=RESET_MOCAP_QUAT.astype(np.float32)[None],
  )


class FetchMultiGoalReach(ShapeObservationSize, PipelineEnv):
  """Fetch arm reaching any of `n_goals` fixed goals; reward = -distance to the nearest goal.

  Observation, float32 [6 + 6N]:
    [0:3]          grip position (m, world frame)
    [3:6]          grip linear velocity * dt (m per control step), as FetchReach
    [6:6+3N]       goal positions, goal 0 first (constant; FetchReach has its goal in the obs too)
    [6+3N:6+6N]    goal - grip for each goal, goal 0 first
  Action [4] in [-1, 1] (clipped): mocap offset (x, y, z) * 0.05 m from the gripper; a[3] ignored.
  state.info: `grip_pos` [3], `goals` [N, 3].
  state.metrics: `distance` (to the nearest goal), `nearest_goal` (its index, float32),
    `success` (1.0 if distance < 0.05, else 0.0), `grip_x`, `grip_y`, `grip_z` (the grip
    position, m), `physics_overflow` (see `envs_mjx.physics`).
  `done` is always 0: episodes end by truncation after `episode_length` steps, done by the
  trainer's episode wrapper.

  Reset: FetchReach's rest state with each of the 7 arm joints moved by U(-s, s) rad
  (`reset_noise_scale` s), the mocap target put on the moved gripper, so that episodes start
  a few cm apart (FetchReach's own randomness is its goal, fixed here). s = 0 is FetchReach's
  deterministic start.
  """

  episode_length = EPISODE_LENGTH

  def __init__(
    self,
    n_goals: int = 2,
    goal_radius: float = 0.15,
    first_goal_angle: float = np.pi / 2,
    reset_noise_scale: float = RESET_NOISE_SCALE,
    physics: Physics | str = "jax",
    **kwargs,
  ):
    """Args:
    n_goals: number of goals N.
    goal_radius: distance (m) of every goal from the reset grip position.
    first_goal_angle: angle (rad, from +x, counter-clockwise from above) of goal 0.
    reset_noise_scale: half-width (rad) of the uniform noise on the arm joints at reset.
    physics: the MJX implementation (`envs_mjx.physics`).
    **kwargs: passed to PipelineEnv (e.g. debug). n_frames defaults to FetchReach's 20 substeps;
      backend must be 'mjx' (the substep is MJX's, see _substep).
    """
    if kwargs.setdefault("backend", "mjx") != "mjx":
      raise ValueError(f"FetchMultiGoalReach runs on MJX only, not {kwargs['backend']!r}")
    kwargs.setdefault("n_frames", 20)
    # Not brax.io.mjcf.load: it fuses jointless bodies, which would delete the mocap body.
    mj_model = mujoco.MjModel.from_xml_path(XML_PATH)
    sys = mjcf.load_model(mj_model)
    super().__init__(sys, **kwargs)
    physics_impl.use_physics(self, physics)
    self.n_goals = n_goals
    self._goals = goal_layout(n_goals, goal_radius, first_goal_angle).astype(np.float32)
    self._gripper_body = mj_model.body("robot0:gripper_link").id
    self._grip_site = mj_model.site("robot0:grip").id
    # _weld_jdot_qdot assumes the only equality is this weld (MJX puts its 6 rows first), from
    # the mocap to the gripper, with zero anchor, identity relpose and torquescale 1.
    assert mj_model.nu == 0 and mj_model.nmocap == 1
    assert mj_model.neq == 1 and mj_model.eq_type[0] == mujoco.mjtEq.mjEQ_WELD
    assert mj_model.body_mocapid[mj_model.eq_obj1id[0]] == 0
    assert mj_model.eq_obj2id[0] == self._gripper_body
    assert np.allclose(mj_model.eq_data[0, :11], [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1])
    ancestors, b = set(), self._gripper_body
    while b:
      ancestors.add(b)
      b = mj_model.body_parentid[b]
    self._gripper_dof_mask = np.isin(mj_model.dof_bodyid, list(ancestors)).astype(np.float32)
    self._reset_ps = _reset_pipeline_state(XML_PATH)
    self._reset_noise_scale = float(reset_noise_scale)
    # qpos entries of the 7 arm joints (the first joint is the torso lift)
    self._arm_qpos = np.arange(1, mj_model.nq)

  @property
  def action_size(self) -> int:
    return 4

  @property
  def goals(self) -> np.ndarray:
    """(N, 3) float32 goal positions, in observation order."""
    return self._goals.copy()

  def nearest_goal_features(
    self,
    obs: jax.Array,
    scale: float = NEAREST_GOAL_SCALE,
    softmax: bool = True,
    reach: float = 0.0,
    linear: bool = False,
  ) -> jax.Array:
    """How much nearer the grip is to each goal than to the others: softmax over goals of
    -|grip - goal|^2 / scale^2 (`scale` in m), from the raw observation `[..., obs_size]`, as
    `[..., N]`. Near 1 for the nearest goal anywhere well inside its half (its cell), so only
    going to different goals tells codes apart (`Config.posterior_nearest_goal`).

    `softmax=False`: each goal's closeness exp(-|grip - goal|^2 / scale^2) on its own, 1 at the
    goal and near 0 far from it. Far from every goal all are near 0, so going far out in a
    goal's direction reads as the start does, not as that goal.

    `reach` > 0 (m): the softmax is mixed with the uniform 1/N by the closeness to the nearest
    goal, g = exp(-min |grip - goal|^2 / reach^2): one-hot at a goal, 1/N far from every goal,
    so the features grow toward the goal of the cell and going far out reads as the start.

    `linear`: the softmax of -|grip - goal| / scale (the distance, not its square). The gap
    between two goals' logits is at most their distance apart (the triangle inequality), reached
    at the goal itself, so a goal's feature is nowhere larger than at that goal, and lower above
    or below it (with 3 or more goals, beyond it too); the squared distance's gap does not
    change with the height and keeps growing out past the goal."""
    d2 = jnp.sum((obs[..., None, 0:3] - jnp.asarray(self._goals)) ** 2, axis=-1)
    if not softmax:
      return jnp.exp(-d2 / scale**2)
    if linear:
      cell = jax.nn.softmax(-jnp.sqrt(d2 + 1e-12) / scale, axis=-1)
    else:
      cell = jax.nn.softmax(-d2 / scale**2, axis=-1)
    if reach <= 0:
      return cell
    g = jnp.exp(-jnp.min(d2, axis=-1, keepdims=True) / reach**2)
    return g * cell + (1.0 - g) / self.n_goals

  restart_reads = ("xpos", "xquat")
  """Pipeline-state fields `step` reads before the physics recomputes them (the gripper pose the
  mocap target is set from), which a restarted slot must therefore take from its fresh state
  (see `inforl_jax.wrapper.MJX_RESTART_FIELDS`)."""

  def reset(self, rng: jax.Array) -> State:
    ps = self._rest_state()
    if self._reset_noise_scale > 0:
      s = self._reset_noise_scale
      dq = jax.random.uniform(rng, self._arm_qpos.shape, minval=-s, maxval=s)
      ps = self._kinematics(ps.replace(qpos=ps.qpos.at[self._arm_qpos].add(dq)))
      ps = ps.replace(mocap_pos=ps.xpos[self._gripper_body][None])
    return self._state(ps)

  def step(self, state: State, action: jax.Array) -> State:
    action = jnp.clip(action, -1.0, 1.0)
    ps = state.pipeline_state
    # Relative target from where the gripper is now (FetchReach's mocap_set_action), so nothing
    # accumulates; the un-normalised quat sum is normalised by mjx kinematics, as by MuJoCo.
    ps = ps.replace(
      mocap_pos=(ps.xpos[self._gripper_body] + ACTION_SCALE * action[:3])[None],
      mocap_quat=(ps.xquat[self._gripper_body] + _ROT_CTRL)[None],
    )
    ps = self._physics(ps)
    return self._state(ps, state)

  def _rest_state(self):
    """The pipeline state at the reset constants (a constant on JAX; a forward pass on Warp)."""
    if self.physics.impl == "jax":
      return jax.tree.map(jnp.asarray, self._reset_ps)
    rest = {k: getattr(self._reset_ps, k) for k in ("qpos", "qvel", "mocap_pos", "mocap_quat")}
    return self._pipeline.forward(self.sys, self._pipeline.data.replace(**rest))

  def _weld_jdot_qdot(self, d) -> jax.Array:
    """J_dot @ qvel of the mocap weld's 6 constraint rows, (6,).

    MuJoCo 4 (C) subtracts this from the weld's reference acceleration; MJX 3.17 does not, which
    alone moved the grip ~1.4 cm away from native MuJoCo over 50 steps (with it: < 0.1 mm). The
    mocap is static, so only the gripper's motion enters: rows 0:3 are minus the classical bias
    acceleration of the gripper origin, rows 3:6 the second time derivative (at qacc = 0) of
    imag(q_gripper^-1 * q_mocap), the weld's orientation error.
    """
    b = self._gripper_body
    bias = d.cdof_dot.T @ (d.qvel * self._gripper_dof_mask)  # spatial [ang, lin] at root com
    w, v = d.cvel[b, :3], d.cvel[b, 3:]
    r = d.xpos[b] - d.subtree_com[self.sys.body_rootid[b]]
    alpha = bias[:3]
    acc = bias[3:] + jnp.cross(alpha, r) + jnp.cross(w, v + jnp.cross(w, r))
    q_inv = mjx_math.quat_inv(d.xquat[b])
    q_target = mjx_math.normalize(d.mocap_quat[0])
    rot = -0.25 * jnp.dot(w, w) * mjx_math.quat_mul(q_inv, q_target) - 0.5 * mjx_math.quat_mul(
      mjx_math.quat_mul_axis(q_inv, alpha), q_target
    )
    return jnp.concatenate([-acc, rot[1:]])

  def _substep(self, d):
    """mjx.step (Euler, no sensors) with MuJoCo 4's J_dot q_dot term in the weld's aref."""
    m = self.sys
    d = mjx_forward.fwd_position(m, d)
    d = mjx_forward.fwd_velocity(m, d)
    aref = d._impl.efc_aref.at[:6].add(-self._weld_jdot_qdot(d))
    d = d.tree_replace({"_impl.efc_aref": aref})
    d = mjx_forward.fwd_actuation(m, d)
    d = mjx_forward.fwd_acceleration(m, d)
    d = mjx_solver.solve(m, d)
    return mjx_forward.euler(m, d)

  def _physics(self, ps):
    """n_frames substeps, then the positions and velocities of the new state.

    A substep leaves xpos & co. at the pre-integration state; FetchReach's step callback runs
    mj_forward before observing (and before the next step reads the gripper pose), so redo the
    kinematic part of that here; nothing else needs the solver. The brax fields (q, qd, x, xd,
    contact) are filled as brax's mjx pipeline does, once per env step instead of per substep.
    On Warp: n_frames `mjx.step`s and a forward pass, as FetchReach's step.
    """
    if self.physics.impl == "warp":
      return self._pipeline.forward(self.sys, self.pipeline_step(ps, ps.ctrl))

    def substep(d, _):
      return self._substep(d), None

    d = jax.lax.scan(substep, ps, (), self._n_frames)[0]
    return self._kinematics(d)

  def _kinematics(self, d):
    """Positions and velocities of `d`'s qpos and qvel, and the brax fields (q, qd, x, xd,
    contact) as brax's mjx pipeline fills them (on Warp: the whole forward pass)."""
    if self.physics.impl == "warp":
      return self._pipeline.forward(self.sys, d)
    m = self.sys
    d = mjx.kinematics(m, d)
    d = mjx.com_pos(m, d)
    d = mjx.com_vel(m, d)
    x = Transform(pos=d.xpos[1:], rot=d.xquat[1:])
    cvel = Motion(vel=d.cvel[1:, 3:], ang=d.cvel[1:, :3])
    offset = Transform.create(pos=d.xpos[1:] - d.subtree_com[m.body_rootid[1:]])
    xd = offset.vmap().do(cvel)
    contact = mjx_pipeline._reformat_contact(m, d._impl.contact)
    return d.replace(q=d.qpos, qd=d.qvel, x=x, xd=xd, contact=contact)

  def _grip_vel(self, ps) -> jax.Array:
    """World-frame linear velocity of robot0:grip, as mj_objectVelocity gives it, (3,)."""
    body = self.sys.site_bodyid[self._grip_site]
    cvel = ps.cvel[body]
    offset = ps.site_xpos[self._grip_site] - ps.subtree_com[self.sys.body_rootid[body]]
    return cvel[3:] + jnp.cross(cvel[:3], offset)

  def _state(self, ps, prev: State | None = None) -> State:
    goals = jnp.asarray(self._goals)
    grip = ps.site_xpos[self._grip_site]
    velp = self._grip_vel(ps) * self.dt
    rel = goals - grip
    dists = jnp.linalg.norm(rel, axis=-1)
    nearest = jnp.argmin(dists)
    distance = dists[nearest]
    obs = jnp.concatenate([grip, velp, goals.ravel(), rel.ravel()]).astype(jnp.float32)
    metrics = {
      "distance": distance,
      "nearest_goal": nearest.astype(jnp.float32),
      "success": (distance < DISTANCE_THRESHOLD).astype(jnp.float32),
      "grip_x": grip[0],
      "grip_y": grip[1],
      "grip_z": grip[2],
      physics_impl.OVERFLOW_METRIC: physics_impl.overflowed(ps),
    }
    info = {"grip_pos": grip, "goals": goals}
    zero = jnp.zeros((), jnp.float32)
    if prev is None:
      return State(ps, obs, -distance, zero, metrics, info)
    # Merge so keys that wrappers added to info/metrics survive.
    return prev.replace(
      pipeline_state=ps,
      obs=obs,
      reward=-distance,
      done=zero,
      metrics={**prev.metrics, **metrics},
      info={**prev.info, **info},
    )
