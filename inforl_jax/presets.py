"""What `train.py --env X` trains: each env's recipe, and the paper's posterior as one switch.

A recipe is the paper's algorithm with the deviations each env needs (`DEVIATIONS` says which
and why), at a batch that trains on a 2-core CPU (128 envs, many updates per sample) and runs
the same on a GPU, where `python -m inforl_jax.reproduce` trains all seeds as one vmapped
program. `posterior="paper"` restores the paper's Q'(s, a) and reward, for the ablation.
`BRAX` holds Brax's published PPO settings at 4096-env scale, which the benchmarks compare.
"""

from __future__ import annotations

from typing import Any

import envs_mjx
from inforl_jax.config import Config, ConfigError

POSTERIORS = ("recipe", "paper")

# fmt: off
_BATCH = dict(num_envs=128, batch_size=128, num_minibatches=8, unroll_length=10,
              num_updates_per_batch=4, log_every=5, checkpoint_every=25)
# fmt: on
"""128 envs, 10,240 steps and 32 minibatch updates per iteration."""

# fmt: off
_BRAX_FIELDS = ("total_steps", "num_envs", "unroll_length", "batch_size", "num_minibatches",
                "num_updates_per_batch", "discounting", "entropy_cost", "reward_scaling",
                "episode_length")
_BRAX_ROWS = {  # steps    envs   T  batch  mb  epochs  gamma  entropy scale  episode
  "ant_direction":  (50_000_000,  4096,  5, 2048, 32, 4, 0.97,  1e-2, 10.0, 1000),
  "walker2d_speed": (50_000_000,  2048, 20,  512, 32, 8, 0.997, 1e-3,  1.0, 1000),
  "humanoid_speed": (100_000_000, 2048, 10, 1024, 32, 8, 0.97,  1e-3,  0.1, 1000),
  "fetch":          (20_000_000,  2048, 10, 1024, 16, 4, 0.95,  1e-3,  1.0,   50),
}
# fmt: on
BRAX: dict[str, dict[str, Any]] = {
  env: dict(
    zip(_BRAX_FIELDS, _BRAX_ROWS["fetch" if env.startswith("fetch") else env], strict=True),
    learning_rate=3e-4,
    anneal_learning_rate=False,
  )
  for env in envs_mjx.names()
}
"""Brax's published PPO settings for the same robots (4096 envs for Ant), with the paper's
posterior: the scale of the throughput benchmarks."""

PPO_FIELDS = (
  "discounting",
  "learning_rate",
  "anneal_learning_rate",
  "entropy_cost",
  "reward_scaling",
  "episode_length",
)
"""The PPO settings a recipe takes from Brax's for its robot (`PPO_CHANGES` names any it
changes)."""
_VELOCITY = dict(
  posterior_action=False, center_posterior_reward=True, nonnegative_posterior_reward=True
)
"""Q'(s) on the torso velocity, its reward centered (0 at chance) and never negative."""
_NEAREST_GOAL = dict(
  posterior_action=False,
  posterior_raw_obs=True,
  posterior_nearest_goal=True,
  posterior_input_noise=0.1,
  posterior_final_share=0.1,
  posterior_fall_start_steps=128_000,
  posterior_fall_steps=256_000,
)
"""Q'(s) on how much nearer the gripper is to each goal than to the others, with noise; lambda
large while the codes spread, then falling to a tenth, so that the env reward brings each code
to its goal."""

_NEAREST_GOAL_WIDE = dict(_NEAREST_GOAL, posterior_input_noise=0.3, posterior_score_noise=False)
"""Noise 0.3, so that a code between two goals (its features 0.71 from either goal's, where two
goals' are 1.41 apart) is read worse than one on a goal; Q' scores the clean features, so that
r_post carries no noise that would drown the env reward, which alone holds the gripper at the
goals' height (the features do not change with it)."""

_NEAREST_GOAL_SPREAD = dict(
  _NEAREST_GOAL_WIDE,
  posterior_cell_novelty=True,
  posterior_final_share=0.03,
  posterior_fall_start_steps=256_000,
  posterior_fall_steps=384_000,
  posterior_nearest_goal_linear=True,
  posterior_nearest_goal_scale=0.05,
)
"""Three and four goals: the wide posterior, plus a reward for goal cells the batch visits rarely
(else two codes can stay in one cell, where a cell no code has visited pays Q''s chance), and
lambda falling later (until the cells are even) and further, to 0.3: at lambda 1
r_post's pull inside a cell keeps the codes off their goals, at 0 the codes come together.
The softmax is over the distance (over 5 cm), not its square, so that a goal's feature is
largest at that goal and lower on the table under it: r_post then pays a code for its goal's
height too, where the squared softmax is the same at every height."""


def _recipe(env: str, steps: int, weight: float, **fields: Any) -> dict[str, Any]:
  """The recipe batch with Brax's PPO settings for `env`, a budget, lambda, then `fields` (the
  posterior, and any PPO setting the recipe changes: `PPO_CHANGES` says why)."""
  ppo = {k: BRAX[env][k] for k in PPO_FIELDS}
  return {**_BATCH, **ppo, "total_steps": steps, "posterior_weight": weight, **fields}


# fmt: off
RECIPES: dict[str, dict[str, Any]] = {
  "ant_direction": _recipe("ant_direction", 22_528_000, 60.0, **_VELOCITY,
                           posterior_obs_indices=(13, 14), posterior_raw_obs=True,
                           posterior_input_noise=1.0, posterior_periodic=True),
  "walker2d_speed": _recipe("walker2d_speed", 24_576_000, 60.0, **_VELOCITY,
                            posterior_obs_indices=(8,), posterior_monotone=True,
                            forward_ramp=True, posterior_delay_steps=10_240_000,
                            posterior_ramp_steps=2_048_000, posterior_hold_during_delay=True,
                            learning_rate=1e-3, anneal_learning_rate=True),
  "humanoid_speed": _recipe("humanoid_speed", 24_576_000, 30.0, **_VELOCITY,
                            posterior_obs_indices=(22,), posterior_monotone=True,
                            posterior_delay_steps=6_144_000, posterior_hold_during_delay=True),
  "fetch_reach_2goal": _recipe("fetch_reach_2goal", 768_000, 10.0, **_NEAREST_GOAL),
  "fetch_reach_3goal": _recipe("fetch_reach_3goal", 1_177_600, 10.0, **_NEAREST_GOAL_SPREAD,
                               learning_rate=1e-3),
  "fetch_reach_4goal": _recipe("fetch_reach_4goal", 1_177_600, 10.0, **_NEAREST_GOAL_SPREAD,
                               learning_rate=1e-3),
}
# fmt: on

# fmt: off
PAPER_POSTERIOR: dict[str, Any] = dict(
  posterior_obs_indices=(), posterior_action=True, posterior_monotone=False,
  posterior_raw_obs=False, posterior_nearest_goal=False,
  posterior_nearest_goal_scale=Config.posterior_nearest_goal_scale,
  posterior_nearest_goal_softmax=True, posterior_nearest_goal_reach=0.0,
  posterior_nearest_goal_linear=False,
  posterior_nearest_goal_final_scale=0.0, posterior_sharpen_start_steps=0,
  posterior_sharpen_steps=0, posterior_cell_novelty=False,
  posterior_input_noise=0.0, posterior_score_noise=True,
  center_posterior_reward=False, nonnegative_posterior_reward=False,
  posterior_delay_steps=0, posterior_ramp_steps=0,
  posterior_final_share=1.0, posterior_fall_start_steps=0, posterior_fall_steps=0,
  forward_ramp=False, velocity_average_s=0.0, posterior_periodic=False,
  posterior_hold_during_delay=False)
# fmt: on
"""The paper's Q'(s, a) on the whole observation and the action, and its reward (the env's
too), from the first step."""

DEVIATIONS: dict[str, str] = {
  "posterior_obs_indices": "Q' sees only the torso velocity (DIAYN's x-y prior): codes can then "
  "differ only in where and how fast the robot goes, not in details of its gait",
  "posterior_action": "Q'(s), not Q'(s, a): with the action Q' could read the code from how the "
  "robot moves (a gait) rather than from where it goes",
  "center_posterior_reward": "r_post + d/12, 0 at chance: uncentered, ending episodes early pays",
  "nonnegative_posterior_reward": "r_post clipped at 0: a code Q' cannot yet read costs nothing",
  "posterior_monotone": "Q' increasing in the speed: a larger code must mean faster",
  "posterior_raw_obs": "Q' reads raw units (m/s, m), so the noise has a fixed size",
  "posterior_nearest_goal": "Q' reads only which goal the gripper is nearest (softly): codes can "
  "then differ only in the goal they reach, not in where they stop near one",
  "posterior_cell_novelty": "r_post also pays for goal cells the batch visits rarely (the H(S) "
  "half of I(S; C)): a goal no code takes then pays more than one two codes share",
  "posterior_input_noise": "noise on Q''s inputs: only clearly different behaviours earn r_post "
  "(where scored without it, r_post has no noise of its own)",
  "posterior_delay_steps": "lambda = 0 at first (learn to walk), then ramped up or whole",
  "posterior_hold_during_delay": "Q' untrained while lambda = 0: fitted to a policy that ignores "
  "its code, Q' reads every speed as the prior mean and its reward then pays no speed more",
  "posterior_final_share": "a large lambda at first (spread the codes), then falling (reach)",
  "forward_ramp": "the env's forward reward rises linearly to 1 at the threshold speed (the "
  "paper's: a step), so that PPO is paid for its first slow steps and learns to walk",
  "posterior_periodic": "the code is an angle: the networks read, and Q' predicts, its point on "
  "the circle, so that codes 0 and 1 are one heading and the headings can close the circle",
  "velocity_average_s": "Q' reads the forward velocity averaged over about this long (an added "
  "observation entry): the speed of a gait, where one step's velocity swings with the stride",
}
"""Why a recipe departs from the paper, per Config field (README's paper-vs-recipe table)."""
_ROW_OF = {
  "posterior_score_noise": "posterior_input_noise",
  "posterior_ramp_steps": "posterior_delay_steps",
  "posterior_fall_start_steps": "posterior_final_share",
  "posterior_fall_steps": "posterior_final_share",
  "posterior_nearest_goal_scale": "posterior_nearest_goal",
  "posterior_nearest_goal_softmax": "posterior_nearest_goal",
  "posterior_nearest_goal_reach": "posterior_nearest_goal",
  "posterior_nearest_goal_linear": "posterior_nearest_goal",
  "posterior_nearest_goal_final_scale": "posterior_nearest_goal",
  "posterior_sharpen_start_steps": "posterior_nearest_goal",
  "posterior_sharpen_steps": "posterior_nearest_goal",
}
"""Fields of `PAPER_POSTERIOR` that share another field's row of the table (one schedule)."""

PPO_CHANGES: dict[str, str] = {
  "learning_rate": "a larger Adam step moves a code stopped short of its goal on to it within "
  "the budget (at Brax's, one code of a seed can stay at a fixed point 7 cm off); with the "
  "annealing, 2 of 3 walker seeds meet every target (3 of 3 with Q' held through the delay), "
  "1 of 3 at Brax's step",
  "anneal_learning_rate": "the step falls linearly over the run, to 1/N of it in the last of N "
  "iterations (CleanRL's anneal_lr): at a constant 1e-3 one walker seed's last update broke its "
  "gait",
}
"""Why a recipe changes one of Brax's PPO settings for its robot (`PPO_FIELDS`), per field."""


def _check(env: str) -> None:
  if env not in envs_mjx.names():
    raise ConfigError(f"unknown env {env!r}; valid names: {', '.join(envs_mjx.names())}")


def preset(env: str, posterior: str = "recipe") -> dict[str, Any]:
  """`env`'s recipe as Config field overrides; `posterior="paper"`: with the paper's Q'(s, a)
  and reward instead of the recipe's. An env without a recipe gets the Config defaults at the
  recipe batch."""
  _check(env)
  if posterior not in POSTERIORS:
    raise ConfigError(f"posterior must be one of {POSTERIORS}, got {posterior!r}")
  p = dict(RECIPES.get(env, _BATCH))
  if posterior == "paper":
    p.update(PAPER_POSTERIOR)
  return p


def brax_preset(env: str) -> dict[str, Any]:
  """Brax's PPO settings for `env` at GPU scale, with the paper's posterior."""
  _check(env)
  return dict(BRAX.get(env, {}))


def config_for(env: str, posterior: str = "recipe", **overrides: Any) -> Config:
  """`Config` of `env`'s recipe (`posterior="paper"`: the paper's posterior), then
  `overrides`."""
  return Config(env=env, **{**preset(env, posterior), **overrides})


def deviations(config: Config) -> dict[str, str]:
  """The recipe's departures from the paper in `config`: field -> why, for every field of
  `PAPER_POSTERIOR` whose value differs from the paper's."""
  out = {}
  for name, paper in PAPER_POSTERIOR.items():
    if getattr(config, name) != paper:
      key = _ROW_OF.get(name, name)
      out[key] = DEVIATIONS[key]
  return out


def _setting(value: Any) -> str:
  """One setting as a table cell: a switch as yes/no, a number in its shortest form."""
  if isinstance(value, bool):
    return "yes" if value else "no"
  return f"{value:g}"


def recipe_table() -> str:
  """The README's paper-vs-recipe table: one row per setting a recipe changes, one column per
  env (envs with the same recipe share a column), and why."""
  envs: dict[str, list[str]] = {}
  for env in sorted(RECIPES):
    key = repr(sorted(RECIPES[env].items()))
    envs.setdefault(key, []).append(env)
  columns = [(names, RECIPES[names[0]]) for names in envs.values()]

  def cell(recipe: dict, name: str) -> str:
    value = recipe.get(name, PAPER_POSTERIOR[name])
    if value == PAPER_POSTERIOR[name]:
      return "–"
    if name == "posterior_obs_indices":
      return "obs " + " ".join(map(str, value))
    if name == "posterior_delay_steps":
      ramp = recipe.get("posterior_ramp_steps", 0) / 1e6
      return f"λ = 0 for {value / 1e6:g}M, " + (f"ramp {ramp:g}M" if ramp else "then all of λ")
    if name == "posterior_final_share":
      start = recipe.get("posterior_fall_start_steps", 0) / 1e6
      fall = recipe.get("posterior_fall_steps", 0) / 1e6
      return f"falls to {value:g} λ from {start:g}M over {fall:g}M"
    if name == "posterior_nearest_goal":
      scale = recipe.get(
        "posterior_nearest_goal_scale", PAPER_POSTERIOR["posterior_nearest_goal_scale"]
      )
      kind = (
        "softmax" if recipe.get("posterior_nearest_goal_softmax", True) else "each goal's closeness"
      )
      if recipe.get("posterior_nearest_goal_linear", False):
        kind = "softmax of the distance"
      reach = recipe.get("posterior_nearest_goal_reach", 0.0)
      fade = f", fading over {reach * 100:g} cm from the goals" if reach else ""
      final = recipe.get("posterior_nearest_goal_final_scale", 0.0)
      start = recipe.get("posterior_sharpen_start_steps", 0) / 1e6
      length = recipe.get("posterior_sharpen_steps", 0) / 1e6
      sharpen = (
        f", sharpening to {final * 100:g} cm from {start:g}M over {length:g}M" if final else ""
      )
      return f"yes, {kind} over {scale * 100:g} cm{sharpen}{fade}"
    if name == "posterior_input_noise":
      clean = not recipe.get("posterior_score_noise", True)
      return f"{value:g}, r_post scored without it" if clean else f"{value:g}"
    if name == "velocity_average_s":
      return f"{value:g} s"
    return _setting(value)

  head = "| | " + " | ".join(" ".join(f"`{n}`" for n in names) for names, _ in columns)
  lines = [head + " | why |", "| --- |" + " --- |" * len(columns) + " --- |"]
  for name, why in DEVIATIONS.items():
    cells = [cell(r, name) for _, r in columns]
    if any(c != "–" for c in cells):  # a switch no recipe turns on is not a departure
      lines.append(f"| `{name}` | " + " | ".join(cells) + f" | {why} |")
  for name in PPO_FIELDS:  # PPO's own settings are Brax's for the robot, except where a row says
    cells = [
      "–"
      if r[name] == BRAX[names[0]][name]
      else f"{_setting(r[name])} (Brax {_setting(BRAX[names[0]][name])})"
      for names, r in columns
    ]
    if any(c != "–" for c in cells):
      lines.append(f"| `{name}` | " + " | ".join(cells) + f" | {PPO_CHANGES[name]} |")
  lines.append(
    "| λ | "
    + " | ".join(f"{r['posterior_weight']:g}" for _, r in columns)
    + " | the posterior reward's weight |"
  )
  lines.append(
    "| steps | "
    + " | ".join(f"{r['total_steps'] / 1e6:g}M" for _, r in columns)
    + " | the budget (≤ 25M) |"
  )
  return "\n".join(lines)
