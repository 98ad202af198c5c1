"""Presets: every env's recipe is a valid config within the budget, `posterior="paper"` changes
only the posterior, and every departure from the paper is named in the README's table."""

import dataclasses

import pytest

import envs_mjx
from inforl_jax import presets
from inforl_jax.config import ConfigError
from inforl_jax.learner import make_env

PAPER_ENVS = [n for n in envs_mjx.names() if n in presets.BRAX]


def test_every_paper_env_has_a_recipe_within_the_budget():
  assert set(PAPER_ENVS) == set(presets.RECIPES)
  for env in PAPER_ENVS:
    cfg = presets.config_for(env)
    assert cfg.total_steps <= 25_000_000, env
    assert cfg.posterior_weight > 0, env


@pytest.mark.parametrize("env", PAPER_ENVS)
def test_paper_posterior_changes_the_posterior_only(env):
  recipe, paper = presets.config_for(env), presets.config_for(env, "paper")
  for name, value in presets.PAPER_POSTERIOR.items():
    assert getattr(paper, name) == value, name
  assert presets.deviations(paper) == {}
  others = [f.name for f in dataclasses.fields(recipe) if f.name not in presets.PAPER_POSTERIOR]
  assert {n: getattr(recipe, n) for n in others} == {n: getattr(paper, n) for n in others}


def test_every_departure_is_named_in_the_recipe_table():
  table = presets.recipe_table()
  rows = {line.split("|")[1].strip(): line for line in table.splitlines()[2:]}
  for env in PAPER_ENVS:
    for name, why in presets.deviations(presets.config_for(env)).items():
      assert f"`{name}`" in rows and why in rows[f"`{name}`"], (env, name)
  # a setting no recipe changes has no row
  for name in presets.DEVIATIONS:
    used = [name in presets.deviations(presets.config_for(e)) for e in PAPER_ENVS]
    assert (f"`{name}`" in rows) == any(used), name


def test_every_change_to_brax_ppo_settings_is_named_in_the_recipe_table():
  rows = {line.split("|")[1].strip(): line for line in presets.recipe_table().splitlines()[2:]}
  for name in presets.PPO_FIELDS:
    changed = [getattr(presets.config_for(e), name) != presets.BRAX[e][name] for e in PAPER_ENVS]
    assert (f"`{name}`" in rows) == any(changed), name
    if any(changed):
      assert presets.PPO_CHANGES[name] in rows[f"`{name}`"]


def test_bad_env_or_posterior_says_what_is_valid():
  with pytest.raises(ConfigError, match="valid names"):
    presets.preset("ant_directio")
  with pytest.raises(ConfigError, match="posterior must be one of"):
    presets.preset(PAPER_ENVS[0], "papr")


def test_velocity_average_reaches_the_speed_envs_only():
  for env in PAPER_ENVS:
    if envs_mjx.accepts(env, "velocity_average_s"):
      assert make_env(presets.config_for(env, velocity_average_s=0.5), 1)._velocity_average_s == 0.5
      assert make_env(presets.config_for(env, "paper"), 1)._velocity_average_s == 0.0
    else:
      with pytest.raises(ConfigError, match="velocity_average_s applies to the speed envs"):
        presets.config_for(env, velocity_average_s=0.5).resolved()
  with pytest.raises(ConfigError, match="finite number of seconds"):
    presets.config_for("walker2d_speed", velocity_average_s=-1.0).resolved()


def test_forward_ramp_reaches_the_speed_envs_only():
  for env in PAPER_ENVS:
    if envs_mjx.accepts(env, "forward_ramp"):
      learner_env = make_env(presets.config_for(env, forward_ramp=True), 1)
      assert learner_env._forward_ramp, env
      assert not make_env(presets.config_for(env, "paper"), 1)._forward_ramp, env
    else:
      with pytest.raises(ConfigError, match="forward_ramp applies to the speed envs"):
        presets.config_for(env, forward_ramp=True).resolved()
