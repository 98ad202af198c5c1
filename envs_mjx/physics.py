"""Which MJX implementation steps an env: MJX's JAX one (Brax's pipeline) or MuJoCo Warp.

    env = envs_mjx.make("ant_direction", physics="warp", worlds=4096)

Both implementations run the same env code (rewards, observations, resets, metrics); only the
object behind `PipelineEnv._pipeline` changes. Brax's MJX pipeline builds its data with
`mjx.make_data(sys)`, which takes no Warp model, so `WarpPipeline` owns init and step here:
the Warp model is built from a copy of the System's MjModel carrying the System's solver
options (Brax's envs change those on the System only), and its data has room for
`worlds` x the per-world contacts and constraints. A Warp step that overflows that room sets
the `physics_overflow` metric (`overflowed`) instead of stepping wrong physics silently.
"""

from __future__ import annotations

import copy
import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from brax.base import Motion, System, Transform
from brax.mjx.base import State
from mujoco import mjx
from mujoco.mjx._src import math as mjx_math
from mujoco.mjx.warp import WARP_INSTALLED

IMPLEMENTATIONS = ("jax", "warp")
INSTALL_WARP = "pip install -e '.[warp]'"
OVERFLOW_METRIC = "physics_overflow"
"""The env metric that is 1.0 in a world whose Warp step overflowed a capacity, else 0.0."""

if WARP_INSTALLED:
  import warp

  # Kernel-module load lines and the start-up banner would otherwise open every run.
  warp.config.log_level = warp.LOG_WARNING
  from mujoco.mjx.third_party.mujoco_warp._src.types import OverflowType

  CAPACITY_OVERFLOWS = int(
    OverflowType.NEFC
    | OverflowType.NJMAX_NNZ
    | OverflowType.BROADPHASE
    | OverflowType.NARROWPHASE
    | OverflowType.CCD
    | OverflowType.NVMAX
  )
  """MuJoCo Warp's overflow bits that mean a full buffer (dropped contacts or constraints); its
  ITERATIONS and LS_ITERATIONS bits only say the solver used all its (here 1 and 4) iterations."""


@dataclasses.dataclass(frozen=True)
class Physics:
  """The implementation an env steps with and, for Warp, the capacity of its program."""

  impl: str = "jax"
  """`jax` (MJX's JAX implementation, through Brax's pipeline) or `warp` (MuJoCo Warp)."""
  worlds: int = 1
  """Worlds (env copies) the program that steps this env vmaps over, all vmaps together."""
  contacts_per_world: int = 0
  """Contacts per world the Warp data holds; 0 = MuJoCo Warp's default for the model."""
  constraints_per_world: int = 0
  """Constraint rows per world the Warp data holds; 0 = MuJoCo Warp's default for the model."""

  def __post_init__(self):
    if self.impl not in IMPLEMENTATIONS:
      raise ValueError(f"physics must be one of {IMPLEMENTATIONS}, got {self.impl!r}")
    if self.impl == "warp" and not WARP_INSTALLED:
      raise ValueError(f"physics 'warp' needs warp-lang, which is not installed: {INSTALL_WARP}")
    if self.worlds < 1 or self.contacts_per_world < 0 or self.constraints_per_world < 0:
      raise ValueError(
        f"worlds must be >= 1 and capacities >= 0 (0 = MuJoCo Warp's default), got {self}"
      )


WARP_RESTART_READS = (
  "xpos",
  "xquat",
  "geom_xpos",
  "geom_xmat",
  "cvel",
  "cdof_dot",
  "_impl.efc__J",
  "_impl.efc__D",
)
"""Fields a MuJoCo Warp step reads before it rewrites them (beyond those MJX's JAX step reads),
so that a restarted slot takes them from its fresh state (`inforl_jax.wrapper.restart_fields`):
entries it computes once (the world body's and static geoms' poses and velocities) and the
constraint rows past the step's constraints. Found by setting each field of a finished state to
NaN; tests/test_physics.py checks that a restart then steps exactly as the fresh state."""


def use_physics(env, physics: Physics | str) -> None:
  """Steps the Brax MJX `env` with `physics` (a `Physics`, or an implementation name for one
  world): Warp puts a `WarpPipeline` behind `env._pipeline`, JAX keeps Brax's."""
  physics = Physics(physics) if isinstance(physics, str) else physics
  env.physics = physics
  if physics.impl == "warp":
    if env.backend != "mjx":
      raise ValueError(f"physics 'warp' needs backend 'mjx', not {env.backend!r}")
    env._pipeline = WarpPipeline(env.sys, physics)
    reads = (*getattr(env, "restart_reads", ()), *WARP_RESTART_READS)
    env.restart_reads = tuple(dict.fromkeys(reads))


def overflowed(pipeline_state) -> jax.Array:
  """float32 1.0 where a Warp step of this world overflowed a capacity, else 0.0 (always 0.0 on
  the JAX implementation, whose buffers are sized per step)."""
  impl = getattr(pipeline_state, "_impl", None)
  if not hasattr(impl, "overflow"):
    return jnp.zeros((), jnp.float32)
  return ((impl.overflow & CAPACITY_OVERFLOWS) != 0).astype(jnp.float32)


def warp_mj_model(sys: System) -> mujoco.MjModel:
  """A copy of `sys.mj_model` whose options are `sys.opt`'s (Brax's envs change the solver on
  the System only; the Warp model must solve as the JAX one does)."""
  mj = copy.deepcopy(sys.mj_model)
  for f in dataclasses.fields(sys.opt):
    if f.name == "_impl" or not hasattr(mj.opt, f.name):
      continue
    value = np.asarray(getattr(sys.opt, f.name))
    if value.ndim:
      getattr(mj.opt, f.name)[:] = value
    else:
      setattr(mj.opt, f.name, value.item())
  return mj


def default_capacity(mj: mujoco.MjModel) -> tuple[int, int]:
  """MuJoCo Warp's default (contacts, constraint rows) per world for the model `mj`."""
  d = mjx.make_data(mj, impl="warp")._impl
  return int(d.naconmax), int(d.njmax)


def _brax_state(sys: System, d: mjx.Data) -> State:
  """Brax's MJX pipeline state of `d` (its q, qd, x, xd as `brax.mjx.pipeline` fills them; no
  Brax contact, which no env here reads)."""
  x = Transform(pos=d.xpos[1:], rot=d.xquat[1:])
  cvel = Motion(vel=d.cvel[1:, 3:], ang=d.cvel[1:, :3])
  offset = Transform.create(pos=d.xpos[1:] - d.subtree_com[sys.body_rootid[1:]])
  xd = offset.vmap().do(cvel)
  fields = {f.name: getattr(d, f.name) for f in dataclasses.fields(mjx.Data)}
  return State(q=d.qpos, qd=d.qvel, x=x, xd=xd, contact=None, **fields)


def _quaternion_slices(mj: mujoco.MjModel) -> list[int]:
  """qpos addresses of the model's joint quaternions (free and ball joints)."""
  free, ball = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)
  return [
    int(adr) + (3 if t == free else 0)
    for t, adr in zip(mj.jnt_type, mj.jnt_qposadr, strict=True)
    if t in (free, ball)
  ]


def _mjx_data(state) -> mjx.Data:
  """The plain `mjx.Data` of a Brax pipeline state (what MJX's Warp calls take)."""
  return mjx.Data(**{f.name: getattr(state, f.name) for f in dataclasses.fields(mjx.Data)})


class WarpPipeline:
  """Brax's `brax.mjx.pipeline` interface (`init`, `step`) on MuJoCo Warp, for `PipelineEnv`.

  The Warp data holds `worlds * contacts_per_world` contacts (one buffer shared by every world
  of the vmapped program) and `constraints_per_world` constraint rows per world."""

  def __init__(self, sys: System, physics: Physics):
    mj = warp_mj_model(sys)
    model = mjx.put_model(mj, impl="warp")
    # Overflows reach the `physics_overflow` metric; the kernels' own printf would flood stdout.
    self.model = model.tree_replace({"opt._impl.warn_overflow": 0})
    contacts, constraints = default_capacity(mj)
    self.worlds = physics.worlds
    self.contacts_per_world = physics.contacts_per_world or contacts
    self.constraints_per_world = physics.constraints_per_world or constraints
    self.data = mjx.make_data(
      mj,
      impl="warp",
      naconmax=self.worlds * self.contacts_per_world,
      njmax=self.constraints_per_world,
    )
    self._quats = _quaternion_slices(mj)

  def forward(self, sys: System, state) -> State:
    """`mj_forward` of a state: every derived field of its qpos, qvel, ctrl, mocap pose."""
    return _brax_state(sys, mjx.forward(self.model, _mjx_data(state)))

  def init(
    self,
    sys: System,
    q: jax.Array,
    qd: jax.Array,
    act: jax.Array | None = None,
    ctrl: jax.Array | None = None,
    unused_debug: bool = False,
  ) -> State:
    """As `brax.mjx.pipeline.init`: a forward pass at (q, qd), with q's joint quaternions
    normalized as MJX's JAX kinematics writes them back (MuJoCo's forward leaves them)."""
    for i in self._quats:
      q = q.at[i : i + 4].set(mjx_math.normalize(q[i : i + 4]))
    d = self.data.replace(qpos=q, qvel=qd)
    if act is not None:
      d = d.replace(act=act)
    if ctrl is not None:
      d = d.replace(ctrl=ctrl)
    return _brax_state(sys, mjx.forward(self.model, d))

  def step(self, sys: System, state, act: jax.Array, unused_debug: bool = False) -> State:
    """As `brax.mjx.pipeline.step`: one `mjx.step` with control `act`."""
    return _brax_state(sys, mjx.step(self.model, _mjx_data(state).replace(ctrl=act)))
