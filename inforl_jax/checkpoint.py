"""Orbax checkpoints of everything needed to resume learning.

Saved: network and posterior params, both optimizer states, observation statistics and the
iteration count. Not saved: the env batch (MJX states are large: ~0.5 GB at 4096 Ant envs);
a resumed run starts fresh episodes, drawn from the run's key stream at that iteration.
"""

from __future__ import annotations

import os

import jax
import orbax.checkpoint as ocp

from inforl_jax.learner import LearnerState


class CheckpointError(RuntimeError):
  """A checkpoint that is missing or cannot be read; the message says what to do."""


PARAMS_ONLY = "PARAMS_ONLY"
"""Marker file in a checkpoints directory whose steps hold only the trained networks and
observation statistics (`export.py`: small enough to commit; enough to evaluate, not to resume)."""


def _policy_part(ts: LearnerState) -> dict:
  return {
    "params": ts.params,
    "posterior_params": ts.posterior_params,
    "obs_stats": ts.obs_stats,
    "iteration": ts.iteration,
  }


def _learner_part(ts: LearnerState) -> dict:
  return {
    **_policy_part(ts),
    "opt_state": ts.opt_state,
    "posterior_opt_state": ts.posterior_opt_state,
  }


def is_params_only(ckpt_dir: str) -> bool:
  return os.path.exists(os.path.join(ckpt_dir, PARAMS_ONLY))


def save_params_only(ckpt_dir: str, ts: LearnerState) -> int:
  mngr = manager(ckpt_dir, max_to_keep=1)
  step = int(jax.device_get(ts.iteration))
  mngr.save(step, args=ocp.args.StandardSave(_policy_part(ts)), force=True)
  mngr.wait_until_finished()
  mngr.close()
  with open(os.path.join(ckpt_dir, PARAMS_ONLY), "w") as f:
    f.write("networks and observation statistics only (no optimizer state): evaluate, not resume\n")
  return step


def manager(ckpt_dir: str, max_to_keep: int | None = 3) -> ocp.CheckpointManager:
  """(`max_to_keep` None: keep every step.)"""
  return ocp.CheckpointManager(
    os.path.abspath(ckpt_dir),
    options=ocp.CheckpointManagerOptions(
      max_to_keep=max_to_keep, create=True, enable_async_checkpointing=False
    ),
  )


def save(mngr: ocp.CheckpointManager, ts: LearnerState) -> int:
  step = int(jax.device_get(ts.iteration))
  mngr.save(step, args=ocp.args.StandardSave(_learner_part(ts)), force=True)
  mngr.wait_until_finished()
  return step


def latest_step(ckpt_dir: str) -> int | None:
  if not os.path.isdir(ckpt_dir):
    return None
  return manager(ckpt_dir).latest_step()


def all_steps(ckpt_dir: str) -> list[int]:
  """The iterations checkpointed in `ckpt_dir`, oldest first ([] if none)."""
  if not os.path.isdir(ckpt_dir):
    return []
  return sorted(manager(ckpt_dir).all_steps())


def restore(
  ckpt_dir: str,
  template: LearnerState,
  step: int | None = None,
  sharding: jax.sharding.Sharding | None = None,
) -> LearnerState:
  """Fills `template` (a state of the same config, concrete or `jax.eval_shape`) from the
  checkpoint (a params-only one leaves the template's optimizer states). Arrays are placed with
  `sharding` (default: this process's first device), not with the layout they were saved from,
  so a checkpoint restores on any device count."""
  steps = all_steps(ckpt_dir)
  if not steps:
    raise CheckpointError(
      f"no checkpoint in {ckpt_dir}: nothing to resume from (start a new run without --resume)"
    )
  step = steps[-1] if step is None else step
  if step not in steps:
    raise CheckpointError(f"no checkpoint of iteration {step} in {ckpt_dir}: it holds {steps}")
  sharding = sharding or jax.sharding.SingleDeviceSharding(jax.local_devices()[0])
  part = _policy_part if is_params_only(ckpt_dir) else _learner_part
  abstract = jax.tree.map(
    lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=sharding), part(template)
  )
  try:
    got = manager(ckpt_dir).restore(step, args=ocp.args.StandardRestore(abstract))
  except Exception as e:  # orbax raises many types for truncated/garbled files
    raise CheckpointError(
      f"checkpoint {ckpt_dir}/{step} is unreadable or does not match this config "
      f"({type(e).__name__}); delete that step directory to fall back to an earlier one"
    ) from e
  return template.replace(**got)
