"""Fetch multi-goal reach (InfoRL section 4.3) on MJX.

FetchReachDense (gymnasium-robotics 1.4.2) with N fixed goals instead of one random goal: the
dense reward is the negative distance to the NEAREST goal, so reaching any goal is equally good and
the latent code can pick which one.

Kept from FetchReach: 0.04 s control step (20 x 0.002 s substeps), 50-step episodes (truncation
only), actions in [-1, 1]^4 moving a mocap target welded to the gripper to gripper position +
0.05 * a[:3] each step (a[3], the gripper, is ignored: FetchReach blocks it), fixed mocap
orientation, the deterministic reset state FetchReach reaches after its setup, grip position and
grip velocity * dt in the observation, success = distance < 0.05.

The model is `assets/fetch_reach.xml`, a primitive-geom rewrite of the Fetch arm (see its header
comment for what differs and why).
"""

import os

import jax
import mujoco
import numpy as np
from brax.envs.base import PipelineEnv, State
from brax.io import mjcf
from jax import numpy as jnp
from mujoco import mjx
from mujoco.mjx._src import forward as mjx_forward
from mujoco.mjx._src import math as mjx_math
from mujoco.mjx._src import solver as mjx_solver

_XML = os.path.join(os.path.dirname(__file__), "assets", "fetch_reach.xml")

# Reset state: FetchReach's `_env_setup` (arm at qpos0, torso lift 0, mocap target = grip site +
# (-0.498, 0.005, -0.231) with quat (1, 0, 1, 0), then 10 x 20 substeps) run with native MuJoCo
# 4.0.1 on assets/fetch_reach.xml. Recompute with scripts/fetch_reset_state.py.
# Order: torso_lift, shoulder_pan, shoulder_lift, upperarm_roll, elbow_flex, forearm_roll,
# wrist_flex, wrist_roll.
RESET_QPOS = np.array([
    0.00153831072259619, 0.00965757860890811, -0.8251776772865136, -0.00305162127222577,
    1.4438237299076158, 0.00257941446254382, 0.9530837799855625, 0.00592476029717066,
])
RESET_QVEL = np.array([
    0.00412809088611544, 0.00072562096073302, 0.00676897750514836, -0.00138965155146352,
    0.00279055870323508, 0.00117496841119017, -0.00951746054268661, -0.00098920568015576,
])
RESET_MOCAP_POS = np.array([1.3418000000000003, 0.7491, 0.555])
RESET_MOCAP_QUAT = np.array([0.7071067811865476, 0.0, 0.7071067811865476, 0.0])
# robot0:grip at the reset state (FetchReach: 1.3418, 0.7491, 0.5347).
RESET_GRIP_POS = np.array([1.341798202107527, 0.7491007365103597, 0.5347943384814886])

DISTANCE_THRESHOLD = 0.05
"""FetchReach's success radius (m)."""
ACTION_SCALE = 0.05
"""FetchReach's `pos_ctrl *= 0.05`: metres of mocap offset per unit action."""
_ROT_CTRL = np.array([1.0, 0.0, 1.0, 0.0])


def goal_layout(
    n_goals: int,
    radius: float = 0.15,
    first_angle: float = np.pi / 2,
    center: np.ndarray = RESET_GRIP_POS,
) -> np.ndarray:
  """Goals on a horizontal circle around the reset grip position.

  Goal k sits at angle `first_angle + 2 pi k / n_goals` from +x (counter-clockwise seen from
  above), so the default puts goal 0 at +y (the robot's left) and, for N = 2, goal 1 at -y. All
  goals are at the start height (z ~ 0.535, 12 cm above where the table stops the grip) and
  `radius` away from the start, so the start is equally far from every goal.

  Returns:
    (n_goals, 3) float64 goal positions (m).
  """
  angles = first_angle + 2 * np.pi * np.arange(n_goals) / n_goals
  offsets = np.stack([np.cos(angles), np.sin(angles), np.zeros(n_goals)], axis=-1)
  return np.asarray(center) + radius * offsets


class FetchMultiGoalReach(PipelineEnv):
  """Fetch arm reaching any of `n_goals` fixed goals; reward -distance to the nearest goal.

  Observation, float32 [6 + 6 N]:
    [0:3]          grip position (m, world)
    [3:6]          grip linear velocity * dt (m per control step), as FetchReach
    [6:6+3N]       goal positions, goal 0 first (constant; kept for FetchReach parity)
    [6+3N:6+6N]    goal - grip for each goal, goal 0 first
  Action [4] in [-1, 1]: mocap offset (x, y, z) * 0.05 m; a[3] ignored.
  state.info: `grip_pos` [3], `goals` [N, 3].
  state.metrics: `distance` (to the nearest goal), `nearest_goal` (its index, float32),
    `success` (1.0 if distance < 0.05).
  `done` is always 0: episodes end by truncation after `episode_length` steps (the trainer's
  episode wrapper does that).
  """

  episode_length = 50

  def __init__(
      self,
      n_goals: int = 2,
      goal_radius: float = 0.15,
      first_goal_angle: float = np.pi / 2,
      n_frames: int = 20,
      backend: str = "mjx",
      **kwargs,
  ):
    # Not brax.io.mjcf.load: its body fusing would also fuse the (jointless) mocap body away.
    mj_model = mujoco.MjModel.from_xml_path(_XML)
    sys = mjcf.load_model(mj_model)
    super().__init__(sys, backend=backend, n_frames=n_frames, **kwargs)
    self.n_goals = n_goals
    self._goals = goal_layout(n_goals, goal_radius, first_goal_angle).astype(np.float32)
    self._gripper_body = mj_model.body("robot0:gripper_link").id
    self._grip_site = mj_model.site("robot0:grip").id
    # The weld fix-up in _substep assumes the model's only equality is this weld (MJX puts its 6
    # rows first), with identity relpose, zero anchor and torquescale 1.
    assert mj_model.neq == 1 and mj_model.eq_type[0] == mujoco.mjtEq.mjEQ_WELD
    assert mj_model.body_mocapid[mj_model.eq_obj1id[0]] == 0
    assert mj_model.eq_obj2id[0] == self._gripper_body
    assert np.allclose(mj_model.eq_data[0, :11], [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1])
    ancestors, b = set(), self._gripper_body
    while b:
      ancestors.add(b)
      b = mj_model.body_parentid[b]
    self._gripper_dof_mask = np.isin(mj_model.dof_bodyid, list(ancestors)).astype(np.float32)

  @property
  def action_size(self) -> int:
    return 4

  @property
  def goals(self) -> np.ndarray:
    """(N, 3) float32 goal positions."""
    return self._goals.copy()

  def reset(self, rng: jax.Array) -> State:
    """FetchReach's reset: the same robot state every episode (`rng` is unused)."""
    del rng
    ps = self.pipeline_init(jnp.asarray(RESET_QPOS, jnp.float32), jnp.asarray(RESET_QVEL, jnp.float32))
    ps = ps.replace(
        mocap_pos=jnp.asarray(RESET_MOCAP_POS, jnp.float32)[None],
        mocap_quat=jnp.asarray(RESET_MOCAP_QUAT, jnp.float32)[None],
    )
    return self._state(ps)

  def step(self, state: State, action: jax.Array) -> State:
    action = jnp.clip(action, -1.0, 1.0)
    ps = state.pipeline_state
    # Relative target from where the gripper is now, as FetchReach's mocap_set_action; MuJoCo
    # normalises the un-normalised quat sum (so does mjx kinematics).
    ps = ps.replace(
        mocap_pos=(ps.xpos[self._gripper_body] + ACTION_SCALE * action[:3])[None],
        mocap_quat=(ps.xquat[self._gripper_body] + _ROT_CTRL)[None],
    )
    ps = self._physics(ps)
    return self._state(ps, state)

  def _weld_jdot_qdot(self, d) -> jax.Array:
    """J_dot @ qvel of the mocap weld's 6 rows, (6,).

    MuJoCo 4 (C) subtracts this from the weld's reference acceleration; MJX 3.17 does not, which
    alone drifted the grip ~1.4 cm from native over 50 steps. The mocap is static, so only the
    gripper's motion enters: rows 0:3 are -(classical bias acceleration of the gripper origin),
    rows 3:6 the second time derivative of imag(q_grip^-1 * q_mocap) at qacc = 0.
    """
    b = self._gripper_body
    bias = d.cdof_dot.T @ (d.qvel * self._gripper_dof_mask)  # spatial [ang, lin] at the root com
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
    """mjx.step (Euler) with MuJoCo 4's J_dot q_dot term in the weld reference acceleration."""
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
    """n_frames substeps, then positions and velocities for the new qpos/qvel.

    A step leaves xpos & co. at the pre-integration positions; FetchReach's step callback runs
    mj_forward before observing, so do the kinematic part of that here (no solver needed).
    """

    def substep(d, _):
      return self._substep(d), None

    d = jax.lax.scan(substep, ps, (), self._n_frames)[0]
    d = mjx.kinematics(self.sys, d)
    d = mjx.com_pos(self.sys, d)
    d = mjx.com_vel(self.sys, d)
    return d.replace(q=d.qpos, qd=d.qvel)

  def _grip_vel(self, ps) -> jax.Array:
    """World linear velocity of robot0:grip (mj_objectVelocity, world frame), (3,)."""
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
    }
    info = {"grip_pos": grip, "goals": goals}
    zero = jnp.zeros((), jnp.float32)
    if prev is None:
      return State(ps, obs, -distance, zero, metrics, info)
    # Keep keys other wrappers added to info/metrics.
    return prev.replace(
        pipeline_state=ps,
        obs=obs,
        reward=-distance,
        done=zero,
        metrics={**prev.metrics, **metrics},
        info={**prev.info, **info},
    )
