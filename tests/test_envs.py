"""Every registered env: builds, resets and steps under jit with finite, well-shaped output."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs_mjx

from conftest import MJX_ENVS


def test_registry_lists_every_env_and_rejects_unknown():
  assert {
    "ant_direction",
    "walker2d_speed",
    "humanoid_speed",
    "fetch_reach_2goal",
    "fetch_reach_3goal",
    "fetch_reach_4goal",
  } <= set(envs_mjx.names())
  with pytest.raises(ValueError, match="valid names: .*ant_direction"):
    envs_mjx.make("no_such_env")


@pytest.mark.parametrize("name", MJX_ENVS)
def test_reset_step_jit_smoke(name, compiled_env):
  env, reset, step = compiled_env(name)
  s0 = reset(jax.random.PRNGKey(0))
  assert s0.obs.shape == (env.observation_size,)
  action = jax.random.uniform(jax.random.PRNGKey(1), (env.action_size,), minval=-1, maxval=1)
  s1 = step(s0, action)
  s2 = step(s1, -action)
  for s in (s0, s1, s2):
    assert np.all(np.isfinite(np.asarray(s.obs)))
    assert np.isfinite(float(s.reward))
    assert all(np.all(np.isfinite(np.asarray(v))) for v in s.metrics.values())
  # reset and step produce the same pytree type, so one compiled function serves both
  sig = lambda s: jax.tree.map(lambda x: (x.shape, x.dtype, x.weak_type), s)  # noqa: E731
  assert sig(s0) == sig(s1)
  assert set(s0.metrics) == set(s1.metrics) and set(s0.info) == set(s1.info)
  assert not np.allclose(np.asarray(s1.obs), np.asarray(s0.obs))  # the step did something
  assert env.backend == "mjx"


@pytest.mark.parametrize("name", [n for n in MJX_ENVS if envs_mjx.spec(n).latent == "continuous"])
def test_locomotion_metrics_present(name, compiled_env):
  env, reset, step = compiled_env(name)
  s = step(reset(jax.random.PRNGKey(0)), jnp.zeros(env.action_size))
  for k in ("forward_reward", "x_position", "y_position"):
    assert k in s.metrics, k
