"""Shared fixtures: MJX compiles slowly on CPU, so every env and its jitted reset/step is built
once per test process (pytest-xdist runs one per core) and reused by every test there that asks
for it."""

import functools
import os
import signal

# Tests compile many MJX programs and run each only briefly: LLVM's backend optimizations cost
# more compile time than they save at run time here. Set before jax creates its CPU client.
if "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
  os.environ["XLA_FLAGS"] = (
    os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0"
  ).strip()

import jax  # noqa: E402
import pytest  # noqa: E402

import envs_mjx  # noqa: E402
import inforl_jax  # noqa: E402
from inforl_jax import training  # noqa: E402

# Physics-free envs for fast wrapper/trainer tests (tests/toy_env.py); registered here only.
# toy_cost: every action costs reward, so only the posterior reward makes a code worth using.
_POSITION = envs_mjx.final_metric("position")
envs_mjx.register("toy_point", envs_mjx.EnvSpec("toy_env", "PointEnv", outcome=_POSITION))
envs_mjx.register(
  "toy_cost", envs_mjx.EnvSpec("toy_env", "PointEnv", {"action_cost": 1.0}, outcome=_POSITION)
)
MJX_ENVS = [n for n in envs_mjx.names() if not n.startswith("toy_")]

TINY_NETS = dict(policy_hidden=(32, 32), value_hidden=(32, 32), posterior_hidden=(32, 32))


def tiny_config(
  env: str, envs: int, minibatches: int, unroll: int, epochs: int, iterations: int, **kw
) -> inforl_jax.Config:
  """A config of `iterations` iterations, each one unroll of `envs` envs cut into
  `minibatches` minibatches of `envs` segments."""
  batch = dict(num_envs=envs, batch_size=envs, num_minibatches=minibatches, unroll_length=unroll)
  steps = envs * minibatches * unroll * iterations
  return inforl_jax.Config(env=env, num_updates_per_batch=epochs, total_steps=steps, **batch, **kw)


def toy_config(**kw):
  """A few iterations of 16 toy envs with tiny networks."""
  base = dict(
    episode_length=20,
    reward_scaling=1.0,
    log_every=1,
    checkpoint_every=1,
    eval_episodes=4,
    **TINY_NETS,
  )
  return tiny_config("toy_point", 16, 2, 4, epochs=2, iterations=3).replace(**{**base, **kw})


def toy_cost_config(**kw):
  """The toy task where every action costs reward, 40 iterations of 64 envs: long enough for
  the posterior reward to shape the policy."""
  base = dict(
    episode_length=50,
    entropy_cost=1e-3,
    learning_rate=1e-3,
    posterior_learning_rate=1e-3,
    reward_scaling=1.0,
    log_every=1,
    checkpoint_every=1,
    eval_episodes=4,
    **TINY_NETS,
  )
  return tiny_config("toy_cost", 64, 4, 8, epochs=4, iterations=40).replace(**{**base, **kw})


@functools.cache
def _compiled(name: str):
  env = envs_mjx.make(name)
  return env, jax.jit(env.reset), jax.jit(env.step)


@pytest.fixture(scope="session")
def compiled_env():
  """`compiled_env(name) -> (env, jit_reset, jit_step)`, cached for the test process."""
  return _compiled


@pytest.fixture
def sigterm_at_row(monkeypatch):
  """`sigterm_at_row(it)`: the process gets SIGTERM (a time limit) as training logs iteration
  `it`'s row; returns a function that disarms it (before a `--resume`)."""

  def arm(iteration: int):
    real_row = training.chunk_row

    def row_then_sigterm(metrics, it, *a, **k):
      if it == iteration:
        os.kill(os.getpid(), signal.SIGTERM)
      return real_row(metrics, it, *a, **k)

    monkeypatch.setattr(training, "chunk_row", row_then_sigterm)
    return lambda: monkeypatch.setattr(training, "chunk_row", real_row)

  return arm
