"""Shared fixtures: MJX compiles slowly on CPU, so every env and its jitted reset/step is built
once per session and reused by every test that asks for it."""

import functools

import jax
import pytest

import envs_mjx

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
