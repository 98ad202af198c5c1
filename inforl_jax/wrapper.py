"""Training wrapper around a batch of envs: episode limit, NaN guard, and auto-reset that gives
every finished episode a fresh random initial state AND a fresh latent code.

Brax's `AutoResetWrapper` restores the *first* state of each slot, so a code drawn at reset would
stay fixed per slot forever. Here a pool of freshly sampled reset states (one per slot) is
rebuilt at the start of every training iteration and finished episodes restart from their slot's
pool entry, with a new code drawn at the moment of the reset. (A slot whose episodes end twice
within one iteration starts both from the same pool state, with different codes; an iteration
is short against an episode.) A restart copies only the physics fields the next step reads
(`MJX_RESTART_FIELDS`), so right after one, a slot's derived physics fields (contacts, `xpos`,
...) still hold the finished episode's values; its obs, q, qd, x and xd are the fresh ones.

Wrapper bookkeeping lives in `state.info` next to the env's own entries:
  code            `[B, code_size]` the code of the episode now running in each slot
  steps           `[B]` steps taken in the current episode
  truncation      `[B]` 1 where the last step hit the episode limit
  episode_return  `[B]` undiscounted env return of the current episode so far
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs.base import State
from flax import struct
from mujoco import mjx

from envs_mjx.physics import OVERFLOW_METRIC
from inforl_jax.latent import LatentPrior

WRAPPER_KEYS = ("code", "steps", "truncation", "episode_return")

MJX_RESTART_FIELDS = (
  "time",
  "qpos",
  "qvel",
  "act",
  "qacc_warmstart",
  "ctrl",
  "qfrc_applied",
  "xfrc_applied",
  "mocap_pos",
  "mocap_quat",
  "eq_active",
  "userdata",
  "q",
  "qd",
  "x",
  "xd",
)
"""What a restarted slot takes from its fresh state in a Brax MJX pipeline state: the fields
that `mjx.step` reads before it overwrites them, and Brax's q, qd, x, xd, which the envs read
from the state they step from (an env adds any other such field in its `restart_reads`, e.g.
Fetch's gripper pose). Everything else (contacts, constraint Jacobians, mass matrix, ...; ~90 of
the ~104 leaves) is recomputed by the next step, so it may keep the finished episode's values:
tests/test_wrapper.py checks, for every registered env, that a restarted slot then steps
exactly as from the whole fresh state, even with those stale fields set to NaN (on MuJoCo Warp:
tests/test_physics.py, with `envs_mjx.physics.WARP_RESTART_READS` added)."""


@struct.dataclass
class StepOutput:
  """What one batched step tells the learner; all `[B, ...]`."""

  reward: jax.Array
  """Env reward (0 where physics went non-finite)."""
  termination: jax.Array
  """1 where the episode ended by a terminal state (or a NaN reset): no bootstrap."""
  truncation: jax.Array
  """1 where the episode hit the step limit: bootstrap from `next_obs`."""
  next_obs: jax.Array
  """Observation after the step, before any reset (finite)."""
  code: jax.Array
  """Code of the episode this step belongs to (before a reset redraws it)."""
  episode_return: jax.Array
  """Return of the episode including this step; meaningful where done."""
  episode_length: jax.Array
  """Length of the episode including this step; meaningful where done."""
  nan: jax.Array
  """1 where the physics produced a non-finite state and the env was reset."""
  metrics: dict
  """The env's own per-step metrics (pre-reset)."""


def strong_types(tree):
  """Drops weak types so reset- and step-produced states are the same jit/scan type."""
  return jax.tree.map(lambda x: jax.lax.convert_element_type(x, jnp.asarray(x).dtype), tree)


def _where(done: jax.Array, a, b):
  """Per-slot select over pytrees whose leaves are `[B, ...]`."""

  def sel(x, y):
    return jnp.where(done.reshape(done.shape + (1,) * (x.ndim - 1)), x, y)

  return jax.tree.map(sel, a, b)


def _field(tree, path: str):
  """The field `path` (dotted for nested ones, e.g. `_impl.efc__J`) of `tree`, or None."""
  for name in path.split("."):
    tree = getattr(tree, name, None)
  return tree


def restart_fields(env, pipeline_state) -> tuple[str, ...] | None:
  """The pipeline-state fields a restart must select (`MJX_RESTART_FIELDS` plus the env's
  `restart_reads`, dotted for nested ones), or None (select everything) for a pipeline other
  than MJX's."""
  if not isinstance(pipeline_state, mjx.Data):
    return None
  wanted = MJX_RESTART_FIELDS + tuple(getattr(env, "restart_reads", ()))
  return tuple(f for f in wanted if _field(pipeline_state, f) is not None)


def restart(done: jax.Array, fresh: State, state: State, fields: tuple[str, ...] | None) -> State:
  """`fresh` where `done`, else `state`, per slot; of the pipeline state only `fields` are
  selected (all if None), the rest keep `state`'s values for the next step to recompute."""
  if fields is None:
    return _where(done, fresh, state)
  ps = state.pipeline_state.tree_replace(
    {
      f: _where(done, _field(fresh.pipeline_state, f), _field(state.pipeline_state, f))
      for f in fields
    }
  )
  rest = _where(done, fresh.replace(pipeline_state=()), state.replace(pipeline_state=()))
  return rest.replace(pipeline_state=ps)


def _all_finite(x: jax.Array) -> jax.Array:
  return jnp.all(jnp.isfinite(x.reshape(x.shape[0], -1)), axis=-1)


def physics_finite(state: State) -> jax.Array:
  """`[B]` True where a batched state's obs, reward and generalized positions/velocities are all
  finite (the NaN guard shared by training and evaluation)."""
  ok = _all_finite(state.obs) & jnp.isfinite(state.reward)
  for field in ("q", "qd"):
    if hasattr(state.pipeline_state, field):
      ok = ok & _all_finite(getattr(state.pipeline_state, field))
  return ok


class TrainingEnv:
  """A batch of `num_envs` copies of `env` with codes from `prior`."""

  def __init__(self, env, prior: LatentPrior, episode_length: int, full_restart: bool = False):
    """`full_restart`: restart finished slots by selecting every field of the fresh physics
    state, as Brax's `AutoResetWrapper` does (the same trajectories, more selects per step;
    kept for speed comparisons)."""
    self.env = env
    self.prior = prior
    self.episode_length = episode_length
    self.full_restart = full_restart

  @property
  def obs_size(self) -> int:
    return int(self.env.observation_size)

  @property
  def action_size(self) -> int:
    return int(self.env.action_size)

  def fresh_states(self, key: jax.Array, num_envs: int) -> State:
    """`num_envs` independent fresh reset states (env entries only), batched."""
    return strong_types(jax.vmap(self.env.reset)(jax.random.split(key, num_envs)))

  def reset(self, key: jax.Array, num_envs: int) -> State:
    key_env, key_code = jax.random.split(key)
    s = self.fresh_states(key_env, num_envs)
    zeros = jnp.zeros((num_envs,), jnp.float32)
    info = dict(
      s.info,
      code=self.prior.sample(key_code, (num_envs,)),
      steps=zeros,
      truncation=zeros,
      episode_return=zeros,
    )
    return s.replace(info=info)

  def step(
    self, state: State, action: jax.Array, pool: State, key: jax.Array
  ) -> tuple[State, StepOutput]:
    """One step of every slot; finished slots restart from `pool` with a new code."""
    own = {k: state.info[k] for k in WRAPPER_KEYS}
    inner = state.replace(info={k: v for k, v in state.info.items() if k not in WRAPPER_KEYS})
    nxt = strong_types(jax.vmap(self.env.step)(inner, action))

    ok = physics_finite(nxt)
    bad = (~ok).astype(jnp.float32)
    reward = jnp.where(ok, nxt.reward, 0.0)
    # (an overflow stays visible where it also made the physics non-finite)
    metrics = {
      k: m if k == OVERFLOW_METRIC else jnp.where(ok, m, 0.0) for k, m in nxt.metrics.items()
    }
    next_obs = jnp.where(ok[:, None], nxt.obs, 0.0)

    steps = own["steps"] + 1.0
    termination = jnp.maximum(nxt.done, bad)
    truncation = ((steps >= self.episode_length) & (termination == 0)).astype(jnp.float32)
    done = (termination + truncation) > 0
    episode_return = own["episode_return"] + reward

    fields = None if self.full_restart else restart_fields(self.env, nxt.pipeline_state)
    restarted = restart(done, pool, nxt.replace(obs=next_obs), fields)
    info = dict(
      restarted.info,
      code=jnp.where(done[:, None], self.prior.sample(key, (done.shape[0],)), own["code"]),
      steps=jnp.where(done, 0.0, steps),
      truncation=truncation,
      episode_return=jnp.where(done, 0.0, episode_return),
    )
    new_state = restarted.replace(
      info=info, reward=reward, done=done.astype(jnp.float32), metrics=metrics
    )
    out = StepOutput(
      reward=reward,
      termination=termination,
      truncation=truncation,
      next_obs=next_obs,
      code=own["code"],
      episode_return=episode_return,
      episode_length=steps,
      nan=bad,
      metrics=metrics,
    )
    return strong_types(new_state), out
