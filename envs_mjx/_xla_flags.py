"""CPU XLA flag that MJX needs on deep kinematic chains.

XLA:CPU is pathologically slow on long chains of dependent small ops (mujoco#2957): the Fetch
arm ran at 37 physics steps/s over 64 envs without fast math and 12.7k with it, with identical
trajectories. XLA reads `XLA_FLAGS` when the CPU client is created (first computation), so this
must run before jax touches a device; importing `envs_mjx` or `inforl_jax` does it. A flag the user
already set (either value) is left alone; `INFORL_NO_FAST_MATH=1` opts out entirely.
"""

import os

_FLAG = "--xla_cpu_enable_fast_math"


def enable_cpu_fast_math() -> None:
  if os.environ.get("INFORL_NO_FAST_MATH") == "1":
    return
  flags = os.environ.get("XLA_FLAGS", "")
  if _FLAG in flags:
    return
  os.environ["XLA_FLAGS"] = (flags + f" {_FLAG}=true").strip()
