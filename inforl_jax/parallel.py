"""Data parallelism over devices with `jax.sharding`, and multi-host start-up.

The env batch (every `[B, ...]` leaf of the env state, and the `[.., B, ..]` axis of the rollout
data and of each minibatch) is split over a one-axis `Mesh` named `data`; networks, optimizer
states and observation statistics are replicated. The iteration is the *same program* as on one
device: XLA's SPMD partitioner turns each minibatch's loss reduction into per-device partial
sums plus an all-reduce, so gradients are averaged over devices and a D-device run equals the
1-device run with the same total batch up to floating-point summation order (random numbers are
sharding-invariant: `jax_threefry_partitionable`).

Multi-host: call `initialize_distributed()` before anything else touches jax (train.py does).
It calls `jax.distributed.initialize()` when the usual variables are set (JAX_COORDINATOR_ADDRESS
with JAX_NUM_PROCESSES and JAX_PROCESS_ID, or a SLURM / Open MPI job of more than one task);
`jax.devices()` then lists every host's devices and the mesh spans them all.
"""

from __future__ import annotations

import os

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from inforl_jax.config import ConfigError

AXIS = "data"

_CLUSTER_SIZE_VARS = ("SLURM_NTASKS", "OMPI_COMM_WORLD_SIZE")


def distributed_requested(environ=None) -> bool:
  """True when the environment describes a multi-process jax job."""
  env = os.environ if environ is None else environ
  if env.get("JAX_COORDINATOR_ADDRESS"):
    return True
  return any(int(env.get(v, "1") or 1) > 1 for v in _CLUSTER_SIZE_VARS)


def initialize_distributed() -> bool:
  """Starts jax's distributed runtime if the environment asks for it; returns whether it did.
  Must run before the first jax computation of the process."""
  if not distributed_requested():
    return False
  kw = {}
  if os.environ.get("JAX_COORDINATOR_ADDRESS"):
    kw = {
      "coordinator_address": os.environ["JAX_COORDINATOR_ADDRESS"],
      "num_processes": int(os.environ["JAX_NUM_PROCESSES"]),
      "process_id": int(os.environ["JAX_PROCESS_ID"]),
    }
  jax.distributed.initialize(**kw)  # without arguments: SLURM / Open MPI auto-detection
  return True


def select_device(device: str) -> str:
  """Checks the requested device ('auto', 'gpu', 'cpu') against what jax sees; returns 'gpu'
  or 'cpu'."""
  backend = jax.default_backend()
  if device == "gpu" and backend != "gpu":
    raise ConfigError(
      "--device gpu but jax sees no GPU: install the CUDA build "
      "(pip install -e '.[cuda]') or use --device cpu"
    )
  if device == "cpu" and backend != "cpu":
    raise ConfigError("--device cpu must be chosen before jax starts: set JAX_PLATFORMS=cpu")
  return "gpu" if backend == "gpu" else "cpu"


def is_main_process() -> bool:
  """Only process 0 writes logs and config files (checkpoints are written by all, via orbax)."""
  return jax.process_index() == 0


def resolve_num_devices(requested: int) -> int:
  """`requested` devices (0 = all of them; >= 0, as `Config.validate` checks), checked against
  what jax sees."""
  available = jax.device_count()
  if requested > available:
    raise ConfigError(
      f"num_devices {requested} but jax sees {available} device(s) "
      f"({jax.default_backend()}): use --num-devices {available} or fewer"
    )
  return requested or available


class DataParallel:
  """A `data` mesh over `num_devices` devices and the shardings of the training state."""

  def __init__(self, num_devices: int):
    if jax.process_count() > 1 and num_devices != jax.device_count():
      raise ConfigError("multi-host runs must use every device (--num-devices 0)")
    self.num_devices = num_devices
    self.mesh = Mesh(np.array(jax.devices()[:num_devices]), (AXIS,))
    self.replicated = NamedSharding(self.mesh, PartitionSpec())

  def batch_sharding(self, ndim: int, axis: int) -> NamedSharding:
    spec = [None] * ndim
    spec[axis] = AXIS
    return NamedSharding(self.mesh, PartitionSpec(*spec))

  def constrain(self, tree, axis: int = 0):
    """Inside jit: splits axis `axis` of every array leaf over the devices."""

    def one(x):
      if not hasattr(x, "ndim") or x.ndim <= axis:
        return x
      return jax.lax.with_sharding_constraint(x, self.batch_sharding(x.ndim, axis))

    return jax.tree.map(one, tree)

  def state_shardings(self, ts, lead: int = 0):
    """Shardings for a `LearnerState` (or its abstract shape): the env state's batch axis (after
    `lead` grid axes) split, everything else replicated."""

    def env_leaf(x):
      return self.batch_sharding(x.ndim, lead) if x.ndim > lead else self.replicated

    rep = jax.tree.map(lambda _: self.replicated, ts.replace(env_state=()))
    return rep.replace(env_state=jax.tree.map(env_leaf, ts.env_state))


def make_parallel(num_devices: int, num_envs: int, batch_size: int) -> DataParallel | None:
  """The data-parallel layout for `num_devices` (0 = all), or None for a single device (the
  single-device program carries no sharding annotations at all)."""
  n = resolve_num_devices(num_devices)
  if n == 1:
    return None
  for name, v in (("num_envs", num_envs), ("batch_size", batch_size)):
    if v % n:
      raise ConfigError(
        f"{name} ({v}) must be a multiple of the device count ({n}) for data "
        f"parallelism: change --{name.replace('_', '-')} or pin one device "
        f"with --num-devices 1"
      )
  return DataParallel(n)
