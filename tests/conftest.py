"""Shared fixtures: MJX compiles slowly on CPU, so every env and its jitted reset/step is built
once per session and reused by every test that asks for it."""

import functools
import os

# Tests compile many MJX programs and run each only briefly: LLVM's backend optimizations cost
# more compile time than they save at run time here. Set before jax creates its CPU client.
if "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
  os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0").strip()

import jax  # noqa: E402
import pytest  # noqa: E402

import envs_mjx  # noqa: E402

# Physics-free env for fast wrapper/trainer tests (tests/toy_env.py); registered here only.
envs_mjx.register("toy_point", envs_mjx.EnvSpec("toy_env", "PointEnv"))
MJX_ENVS = [n for n in envs_mjx.names() if n != "toy_point"]


@functools.cache
def _compiled(name: str):
  env = envs_mjx.make(name)
  return env, jax.jit(env.reset), jax.jit(env.step)


@pytest.fixture(scope="session")
def compiled_env():
  """`compiled_env(name) -> (env, jit_reset, jit_step)`, cached across the session."""
  return _compiled
