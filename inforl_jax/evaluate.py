"""Interpretability evaluation of a trained run (paper section 4, figures 3-6).

    python -m inforl_jax.evaluate RUN_DIR [--episodes N] [--stochastic] [--episode-length T]
                                          [--seed S] [--video] [--out DIR]
    results = inforl_jax.evaluate.evaluate_run(RUN_DIR)   # the same numbers, as a dict

Runs the policy with chosen codes and asks: does the code control what the agent does?

* continuous codes: c is swept over [-0.25, 1.25] in steps of 0.05 (31 values, the paper's
  grid; the prior is U(0, 1), so the ends show extrapolation), `--episodes` (10) per value.
* categorical codes: every category, `--episodes` (100) each.

The outcome of an episode depends on the env:

  direction (ant_direction)        movement direction, degrees from +x, start -> end position
  speed (walker2d/humanoid_speed)  forward speed, m/s: mean x velocity over the alive steps
                                   = (x_end - x_start) / (alive steps * dt)
  goal (fetch_reach_*)             the goal nearest the gripper at the last step
  generic (anything else)          final value of one env metric (x_position, position, or the
                                   first metric; `--outcome-metric` picks)

All episodes of one evaluation (for ant also the paper's fig. 4 right code schedule) run in ONE
jitted, vmapped rollout, so an evaluation compiles one program. Everything goes to
`RUN_DIR/eval/`: PNG figures and `evaluation.json`, holding every number behind them.

What each number in `evaluation.json` means (`summary`; `per_code` has the same per code):

  spearman              Spearman rank correlation between code and outcome over all episodes
                        with c in [0, 1] (the prior's support). +-1: the outcome is a monotone
                        function of c; ~0 (within ~2/sqrt(N)): no monotone relation, as for a
                        policy that ignores c. For ant it is computed on directions unwrapped
                        along the code axis (see `eval_metrics.unwrap_directions`); its sign is
                        the sense of rotation. Not defined for categorical codes (null).
  spearman_code_means   the same on the per-code means (one point per code value).
  span                  outcome range covered by c in [0, 1]: max - min of the per-code means
                        (ant: the arc of directions, degrees, of the unwrapped means; speed: m/s).
  coverage_deg          ant only: 360 minus the largest gap between the per-code mean directions
                        on the circle (c in [0, 1]): the smallest sector holding every direction,
                        so a fan that wraps past 360 counts once. Max for 21 evenly spread
                        directions: 360 * 20/21 = 343.
  spread_mean           mean over codes in [0, 1] of the per-code std of the outcome (episode to
                        episode variation at a fixed code; small = the code alone decides).
  mutual_information    I(code; outcome) in bits, binned: the code values in [0, 1] are cut into
                        `bins` (7: 3 grid values each) equal-frequency bins, the outcome into 7
                        equal-frequency bins (rank based; circular outcomes are opened at their
                        largest gap first); categorical codes and goals are used as they are.
                        `mi_bits` is the plug-in estimate, at most `entropy_code_bits` (log2 7 =
                        2.81 bits; log2 K for K categories) reached when the outcome determines
                        the code bin; `mi_normalized` = mi_bits / entropy_code_bits. The plug-in
                        estimate is biased upwards for few episodes per cell (~(B-1)^2/(2 N ln 2)
                        bits for independent variables, 0.12 bits at 210 episodes, 7x7 cells), so
                        `mi_bits_corrected` (Miller-Madow) and the chance level from 200
                        shuffles of the codes (`null_mi_bits_mean`, `null_mi_bits_p95`,
                        `p_value`, `mi_above_chance_bits`) are given too: a policy that ignores
                        the code has mi_above_chance ~ 0 and p_value well above 0.05.
  assignment_accuracy   categorical codes: fraction of episodes on the diagonal of the
                        code x outcome confusion matrix after the best one-to-one relabelling of
                        codes to goals (Hungarian algorithm), so arbitrary code names do not
                        matter: 1 = each code reaches its own goal; 1/K for an ignored code with
                        goals visited evenly, and the most frequent goal's share for a policy that
                        always goes to one goal. `assignment[k]` = goal matched to code k. For a
                        non-goal outcome the classes are the K quantiles of the outcome.
  success_rate          Fetch: fraction of episodes that end within 5 cm of a goal (any goal).
  return_mean           mean undiscounted env return per episode (does every code still solve the
                        task?); `length_mean`: mean episode length in steps (healthy robots last
                        the whole episode).
  posterior_accuracy    Q'(s, a) accuracy on these episodes, over alive steps (categorical: argmax
                        right; continuous: 1 - |error|).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import inspect
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from inforl_jax import eval_metrics as em
from inforl_jax.envs import physics_finite
from inforl_jax.export import code_reflected
from inforl_jax.normalization import normalize
from inforl_jax.update import Learner, TrainState

SWEEP_CODES = np.round(-0.25 + 0.05 * np.arange(31), 2)
"""Continuous code values of the sweep (paper figs. 3-5): [-0.25, 1.25] in steps of 0.05."""
SCHEDULE_INCREMENT, SCHEDULE_EVERY, SCHEDULE_TOP = 0.05, 50, 1.25
"""Paper fig. 4 right: the code starts at each sweep value and grows by 0.05 every 50 steps up
to 1.25."""
DEFAULT_EPISODES = {"continuous": 10, "categorical": 100}
MI_BINS = 7
MI_PERMUTATIONS = 200
VIDEO_CODES_CONTINUOUS = (0.0, 0.25, 0.5, 0.75, 1.0)
GL_BACKENDS = ("egl", "osmesa", "glfw")
SPEED_ENVS = ("walker2d_speed", "humanoid_speed")
SCHEMA = "inforl-evaluation/1"


# --- what an episode's outcome is -------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Outcome:
  """The behaviour a code should control, for one env kind."""

  kind: str
  """'direction', 'speed', 'goal' or 'generic'."""
  name: str
  unit: str
  definition: str
  circular: bool = False
  discrete: bool = False
  num_classes: int = 0
  """Discrete outcomes: number of classes (goals)."""
  metric: str = ""
  """Generic outcome: the env metric whose final value it is."""


def outcome_for(env_name: str, metric_names: Sequence[str], env=None,
                outcome_metric: str | None = None) -> Outcome:
  """The outcome of `env_name`'s episodes (see the module docstring)."""
  if outcome_metric is None:
    if env_name == "ant_direction":
      return Outcome("direction", "direction", "deg",
                     "movement direction from start to end position, degrees from +x",
                     circular=True)
    if env_name in SPEED_ENVS:
      return Outcome("speed", "forward speed", "m/s",
                     "mean x velocity over the alive steps = (x_end - x_start) / (alive steps * dt)")
    if "nearest_goal" in metric_names:
      n = int(getattr(env, "n_goals", 0))  # 0: taken from the outcomes seen
      return Outcome("goal", "nearest goal", "index",
                     "index of the goal nearest the gripper at the episode's last step",
                     discrete=True, num_classes=n)
    for m in ("x_position", "position"):
      if m in metric_names:
        outcome_metric = m
        break
    else:
      outcome_metric = sorted(metric_names)[0]
  if outcome_metric not in metric_names:
    raise ValueError(f"--outcome-metric {outcome_metric!r} is not a metric of {env_name}; "
                     f"its metrics: {', '.join(sorted(metric_names))}")
  return Outcome("generic", outcome_metric, "", f"final value of the env metric {outcome_metric!r}",
                 metric=outcome_metric)


# --- which episodes to run --------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Plan:
  """The episodes of one evaluation: `num_codes * episodes` fixed-code episodes (code-major),
  then, for ant, one episode per schedule start."""

  latent: str
  code_values: np.ndarray
  """`[C]` continuous: the swept value; categorical: the category index."""
  code_vectors: np.ndarray
  """`[C, code_size]` the code given to the policy."""
  episodes: int
  swept_dim: int
  schedule: np.ndarray | None
  """`[T, S, code_size]` codes per step of the schedule episodes, or None."""
  schedule_starts: np.ndarray | None

  @property
  def num_fixed(self) -> int:
    return len(self.code_values) * self.episodes

  def in_prior(self) -> np.ndarray:
    """`[C]` True for codes the prior can draw (c in [0, 1]; every category)."""
    if self.latent == "categorical":
      return np.ones(len(self.code_values), bool)
    return (self.code_values >= -1e-9) & (self.code_values <= 1 + 1e-9)

  def code_schedule(self, length: int) -> np.ndarray:
    """`[T, E, code_size]` float32 code of every episode at every step."""
    fixed = np.repeat(self.code_vectors, self.episodes, axis=0)
    sched = np.broadcast_to(fixed[None], (length, *fixed.shape))
    if self.schedule is not None:
      sched = np.concatenate([sched, self.schedule], axis=1)
    return np.ascontiguousarray(sched, np.float32)


def schedule_codes(starts: np.ndarray, length: int, increment: float = SCHEDULE_INCREMENT,
                   every: int = SCHEDULE_EVERY, top: float = SCHEDULE_TOP) -> np.ndarray:
  """`[T, S]` code at step t of an episode starting at `starts[s]`: start + increment *
  floor(t / every), capped at `top` (starts above `top` stay where they are)."""
  t = np.arange(length)[:, None]
  c = np.asarray(starts, np.float64)[None] + increment * (t // every)
  return np.minimum(c, np.maximum(top, starts[None]))


def make_plan(latent: str, dim: int, episodes: int, length: int, with_schedule: bool,
              swept_dim: int = 0) -> Plan:
  """Codes of an evaluation. Continuous codes with dim > 1 sweep `swept_dim`, the other entries
  held at the prior mean 0.5."""
  if latent == "categorical":
    values = np.arange(dim)
    vectors = np.eye(dim, dtype=np.float32)
    return Plan(latent, values, vectors, episodes, 0, None, None)
  values = SWEEP_CODES.copy()
  vectors = np.full((len(values), dim), 0.5, np.float32)
  vectors[:, swept_dim] = values
  schedule = starts = None
  if with_schedule:
    starts = values.copy()
    s = schedule_codes(starts, length)  # [T, S]
    schedule = np.broadcast_to(vectors[None], (length, *vectors.shape)).copy()
    schedule[..., swept_dim] = s
  return Plan(latent, values, vectors, episodes, swept_dim, schedule, starts)


# --- the rollout ------------------------------------------------------------------------
def rollout(learner: Learner, ts: TrainState, codes: jax.Array, key: jax.Array,
            deterministic: bool = True, record: tuple[int, ...] = ()) -> dict:
  """Episodes with a per-step code: `codes [T, E, code_size]`, one env per column, no reset.

  The code may change during an episode (paper fig. 4 right),
  and a step whose physics goes non-finite ends the episode (it is not counted) so one blown-up
  episode cannot turn a summary into NaN.

  Returns dict: `reward`, `alive` (1 while the episode runs, including its terminal step),
  `posterior_accuracy`, `metrics` {name: ...}, all `[T, E]` and 0 after the episode ended;
  `nonfinite [E]` 1 where the episode was ended by non-finite physics; with `record` (episode
  indices) also `q0 [R, nq]` and `q [T, R, nq]`, the generalized positions after reset and after
  every step (for video).
  """
  env = learner.env.env
  prior = learner.prior
  norm = learner.config.normalize_observations
  act = learner.act_fn(ts.params, ts.obs_stats, deterministic)
  length, num = codes.shape[:2]
  key_reset, key_steps = jax.random.split(key)
  state = jax.vmap(env.reset)(jax.random.split(key_reset, num))
  idx = jnp.asarray(record, jnp.int32)

  def step(carry, xs):
    state, alive, bad = carry
    code, key_t = xs
    _, action, _ = act(key_t, state.obs, code)
    obs_n = normalize(ts.obs_stats, state.obs, norm)
    post = learner.networks.posterior_fn(ts.posterior_params,
                                         learner.posterior_obs(state.obs, obs_n), action)
    nxt = jax.vmap(env.step)(state, action)
    finite = physics_finite(nxt)
    q = getattr(nxt.pipeline_state, "q", None)
    counted = alive * finite
    out = {"reward": counted * nxt.reward, "alive": counted,
           "posterior_accuracy": counted * prior.posterior_accuracy(post, code),
           "metrics": jax.tree.map(lambda m: jnp.where(counted > 0, m, 0.0), nxt.metrics)}
    if record:
      out["q"] = q[idx]
    bad = jnp.maximum(bad, alive * (1.0 - finite))
    return (nxt, counted * (1.0 - nxt.done), bad), out

  ones, zeros = jnp.ones((num,), jnp.float32), jnp.zeros((num,), jnp.float32)
  (_, _, bad), traj = jax.lax.scan(step, (state, ones, zeros),
                                   (codes, jax.random.split(key_steps, length)))
  traj["nonfinite"] = bad
  if record:
    traj["q0"] = state.pipeline_state.q[idx]
  return traj


# --- per-episode features ---------------------------------------------------------------
def episode_features(traj: dict, outcome: Outcome, dt: float) -> dict:
  """Per-episode numbers `[E]` from a (numpy) rollout: `return`, `length` (alive steps),
  `posterior_accuracy`, `nonfinite`, `outcome`, plus `end_x`, `end_y`, `distance` (direction),
  `success`, `final_distance` (goal)."""
  alive = np.asarray(traj["alive"], np.float64)
  m = {k: np.asarray(v, np.float64) for k, v in traj["metrics"].items()}
  length = alive.sum(0)
  last = np.maximum(length.astype(np.int64) - 1, 0)
  cols = np.arange(alive.shape[1])

  def final(name):
    return m[name][last, cols]

  f = {"return": np.asarray(traj["reward"], np.float64).sum(0), "length": length,
       "posterior_accuracy": np.asarray(traj["posterior_accuracy"]).sum(0) / np.maximum(length, 1),
       "nonfinite": np.asarray(traj["nonfinite"], np.float64)}
  if outcome.kind == "direction":
    # x/y_velocity are (pos_t - pos_{t-1}) / dt, so their alive sum * dt is end - start exactly.
    dx = (m["x_velocity"] * alive).sum(0) * dt
    dy = (m["y_velocity"] * alive).sum(0) * dt
    f.update(outcome=np.rad2deg(np.arctan2(dy, dx)), distance=np.hypot(dx, dy),
             end_x=final("x_position"), end_y=final("y_position"))
  elif outcome.kind == "speed":
    f["outcome"] = (m["x_velocity"] * alive).sum(0) / np.maximum(length, 1)
  elif outcome.kind == "goal":
    f.update(outcome=np.rint(final("nearest_goal")), success=final("success"),
             final_distance=final("distance"))
  else:
    f["outcome"] = final(outcome.metric)
  return f


def positions(traj: dict, episodes: Sequence[int], dt: float) -> list[np.ndarray]:
  """Planar torso path `[length + 1, 2]` of each of `episodes`, start point first (the start is
  recovered from the first step's position and velocity)."""
  x, y = np.asarray(traj["metrics"]["x_position"]), np.asarray(traj["metrics"]["y_position"])
  vx, vy = np.asarray(traj["metrics"]["x_velocity"]), np.asarray(traj["metrics"]["y_velocity"])
  n = np.asarray(traj["alive"]).sum(0).astype(int)
  out = []
  for e in episodes:
    start = [x[0, e] - vx[0, e] * dt, y[0, e] - vy[0, e] * dt]
    out.append(np.concatenate([np.array([start]), np.stack([x[:n[e], e], y[:n[e], e]], 1)]))
  return out


# --- analysis (pure numpy) --------------------------------------------------------------
def _stats(per_code: np.ndarray) -> tuple[list, list]:
  mean, std = em.per_code_mean_std(per_code)
  return mean.tolist(), std.tolist()


def analyse(features: dict, plan: Plan, outcome: Outcome, mi_bins: int = MI_BINS,
            permutations: int = MI_PERMUTATIONS, seed: int = 0) -> dict:
  """The numbers of `evaluation.json` (`per_code`, `episodes`, `summary`, `confusion`) from
  per-episode features `[E]` (fixed-code episodes first, code-major, as `Plan` orders them)."""
  c, n = len(plan.code_values), plan.episodes
  per = {k: np.asarray(v[:plan.num_fixed], np.float64).reshape(c, n) for k, v in features.items()}
  inp = plan.in_prior()
  code_idx = np.repeat(np.arange(c), n).reshape(c, n)
  out = per["outcome"]
  res_per: dict = {}
  summary: dict = {}
  episodes: dict = {"outcome": out.tolist()}

  if outcome.circular:
    episodes["outcome_wrapped"] = em.wrap_deg(out).tolist()
    out, means = em.unwrap_directions(out)
    episodes["outcome"] = out.tolist()
    res_per["outcome_mean"] = means.tolist()
    res_per["outcome_std"] = out.std(1).tolist()
  else:
    res_per["outcome_mean"], res_per["outcome_std"] = _stats(out)
  for k in ("return", "length", "posterior_accuracy"):
    res_per[f"{k}_mean"], res_per[f"{k}_std"] = _stats(per[k])
    episodes[k] = per[k].tolist()
  res_per["nonfinite_episodes"] = per["nonfinite"].sum(1).astype(int).tolist()
  for k in ("distance", "end_x", "end_y", "final_distance", "success"):
    if k in per:
      episodes[k] = per[k].tolist()

  means = np.asarray(res_per["outcome_mean"])
  std = np.asarray(res_per["outcome_std"])
  summary["return_mean"] = float(per["return"][inp].mean())
  summary["length_mean"] = float(per["length"][inp].mean())
  summary["posterior_accuracy"] = float(per["posterior_accuracy"][inp].mean())
  summary["nonfinite_episodes"] = int(per["nonfinite"].sum())
  confusion = None

  if plan.latent == "continuous":
    cv = np.repeat(plan.code_values[:, None], n, 1)
    summary["spearman"] = em.spearman(cv[inp], out[inp])
    summary["spearman_code_means"] = em.spearman(plan.code_values[inp], means[inp])
    summary["span"] = float(np.ptp(means[inp]))
    if outcome.circular:
      summary["coverage_deg"] = em.circular_coverage_deg(means[inp])
    summary["spread_mean"] = float(std[inp].mean())
    labels = em.rank_bins(cv[inp], mi_bins)
    summary["mutual_information"] = dict(
        em.mutual_information(labels, per["outcome"][inp], mi_bins, outcome.discrete,
                              outcome.circular, permutations, seed), code_bins=mi_bins)
    if outcome.discrete:
      k = max(outcome.num_classes, int(out.max()) + 1)
      dist = np.stack([(out == g).mean(1) for g in range(k)], 1)
      res_per["outcome_distribution"] = dist.tolist()
  else:
    summary["spearman"] = summary["spearman_code_means"] = None  # categories are unordered
    summary["spread_mean"] = float(std.mean())
    if outcome.discrete:
      k = max(outcome.num_classes, int(out.max()) + 1)
      classes, cols = out.astype(np.int64), "goal nearest the gripper at the last step"
    else:
      k = c
      classes = em.rank_bins(out.ravel(), k).reshape(c, n)
      cols = f"quantile class of the outcome ({outcome.name}), low to high"
    m = em.confusion_matrix(code_idx.ravel(), classes.ravel(), c, k)
    acc, assignment = em.best_assignment_accuracy(m)
    summary["assignment_accuracy"] = acc
    summary["assignment"] = assignment
    summary["span"] = float(np.ptp(means)) if not outcome.discrete else None
    summary["mutual_information"] = dict(em.mutual_information(
        code_idx.ravel(), per["outcome"].ravel(), mi_bins, outcome.discrete, outcome.circular,
        permutations, seed), code_bins=c)
    confusion = {"matrix": m.tolist(), "rows": "code (category index)", "columns": cols}
    res_per["outcome_distribution"] = (m / np.maximum(m.sum(1, keepdims=True), 1)).tolist()
  if "success" in per:
    res_per["success_rate"] = per["success"].mean(1).tolist()
    summary["success_rate"] = float(per["success"][inp].mean())
  identical = bool(np.all(np.ptp(per["outcome"], axis=1) == 0) and np.all(np.ptp(per["return"], 1) == 0))
  summary["episodes_identical_per_code"] = identical and n > 1
  return {"per_code": res_per, "episodes": episodes, "summary": summary, "confusion": confusion}


# --- figures ----------------------------------------------------------------------------
def _figure(*size):
  # The object API (no pyplot): no global backend or figure state, safe inside other programs.
  from matplotlib.figure import Figure
  return Figure(figsize=size, dpi=110, layout="constrained")


def _title(res: dict, what: str, episodes: str | None = None) -> str:
  r, s = res["run"], res["settings"]
  mode = "deterministic" if s["deterministic"] else "stochastic"
  episodes = episodes or f"{s['episodes_per_code']} {mode} episodes per code"
  # three short lines: long run names must not push the title past the figure's edge
  name = r["run_name"] + (", code reflected (c → 1 − c)" if r.get("code_reflected") else "")
  return (f"{r['env']} — {what}\nrun {name}\n(λ = {r['posterior_weight']:g}, "
          f"iteration {r['iteration']}, {episodes})")


def _mi_line(summary: dict) -> str:
  mi = summary["mutual_information"]
  return (f"I(code; outcome) = {mi['mi_bits']:.2f} / {mi['entropy_code_bits']:.2f} bits, "
          f"chance {mi['null_mi_bits_mean']:.2f}, p = {mi['p_value']:.3g}")


def _shade_prior(ax) -> None:
  ax.axvspan(0.0, 1.0, color="0.92", zorder=0, label="prior support c ∈ [0, 1]")


def _save(fig, out_dir: str, name: str) -> str:
  path = os.path.join(out_dir, name)
  fig.savefig(path)
  return name


def plot_outcome_vs_code(res: dict, out_dir: str) -> str:
  """Paper figs. 3 and 5: outcome of every episode against its code, per-code mean +- std."""
  o, plan_codes = res["outcome"], np.asarray(res["codes"])
  ep = np.asarray(res["episodes"]["outcome"])
  mean, std = np.asarray(res["per_code"]["outcome_mean"]), np.asarray(res["per_code"]["outcome_std"])
  s = res["summary"]
  fig = _figure(7.5, 5.6)
  # The numbers go in a strip under the plot, where they cannot hide data.
  ax, text_ax = fig.subplots(2, 1, height_ratios=[6.0, 1.0])
  text_ax.axis("off")
  unit = f" ({o['unit']})" if o["unit"] else ""
  if res["latent"]["kind"] == "continuous":
    _shade_prior(ax)
    x = np.repeat(plan_codes[:, None], ep.shape[1], 1)
    ax.scatter(x.ravel(), ep.ravel(), s=9, color="tab:blue", alpha=0.35, lw=0, label="episodes")
    ax.errorbar(plan_codes, mean, yerr=std, color="tab:red", marker="o", ms=3.5, capsize=2.5,
                lw=1.2, label="per-code mean ± std")
    ax.set_xlabel("code c")
    lines = [f"Spearman ρ (c ∈ [0, 1]) = {s['spearman']:.2f}",
             f"span over c ∈ [0, 1] = {s['span']:.3g} {o['unit']}".rstrip()]
    if "coverage_deg" in s:
      lines.append(f"circular coverage = {s['coverage_deg']:.0f} deg")
  else:
    k = len(plan_codes)
    rng = np.random.default_rng(0)
    x = np.repeat(np.arange(k)[:, None], ep.shape[1], 1) + rng.uniform(-0.15, 0.15, ep.shape)
    ax.scatter(x.ravel(), ep.ravel(), s=9, color="tab:blue", alpha=0.35, lw=0, label="episodes")
    ax.errorbar(np.arange(k), mean, yerr=std, color="tab:red", marker="o", ls="none", capsize=4,
                label="per-code mean ± std")
    ax.set_xticks(np.arange(k))
    ax.set_xlabel("code (category)")
    lines = [f"best-assignment accuracy (quantile classes) = {s['assignment_accuracy']:.2f}"]
  if o["kind"] == "speed" and res.get("env_info", {}).get("min_rewarded_speed"):
    v = res["env_info"]["min_rewarded_speed"]
    ax.axhline(v, color="0.4", ls="--", lw=1, label=f"d_threshold / dt = {v:.3g} m/s")
  lines.append(_mi_line(s))
  half = (len(lines) + 1) // 2
  for x, col in ((0.0, lines[:half]), (0.48, lines[half:])):
    text_ax.text(x, 1.0, "\n".join(col), transform=text_ax.transAxes, va="top", fontsize=8.5)
  ylabel = {"direction": "movement direction (deg from +x, unwrapped)",
            "speed": "forward speed (m/s)"}.get(o["kind"], f"{o['name']}{unit}")
  ax.set_ylabel(ylabel)
  ax.legend(loc="best", fontsize=8)
  ax.grid(alpha=0.3)
  name = {"direction": "direction", "speed": "speed"}.get(o["kind"], "outcome")
  ax.set_title(_title(res, f"{name} vs code"), fontsize=10)
  return _save(fig, out_dir, f"{name}_vs_code.png")


def _code_norm():
  from matplotlib.colors import Normalize
  return Normalize(SWEEP_CODES[0], SWEEP_CODES[-1])


def plot_trajectories(res: dict, out_dir: str, schedule: bool) -> str:
  """Paper fig. 4: x-y torso paths, one per fixed code (left) or per schedule start (right)."""
  from matplotlib import colormaps
  from matplotlib.collections import LineCollection
  tr = res["trajectories"]["schedule" if schedule else "fixed"]
  cmap, norm = colormaps["viridis"], _code_norm()
  fig = _figure(6.8, 6.0)
  ax = fig.add_subplot()
  for i, (x, y) in enumerate(zip(tr["x"], tr["y"], strict=True)):
    x, y = np.asarray(x), np.asarray(y)
    if schedule:
      pts = np.stack([x, y], 1)
      segs = np.stack([pts[:-1], pts[1:]], 1)
      lc = LineCollection(segs, cmap=cmap, norm=norm, lw=1.2)
      lc.set_array(np.asarray(tr["code"][i])[:len(segs)])
      ax.add_collection(lc)
    else:
      ax.plot(x, y, color=cmap(norm(tr["codes"][i])), lw=1.2)
    ax.plot(x[-1:], y[-1:], "o", ms=3, color=cmap(norm(tr["codes"][i] if not schedule
                                                       else tr["code"][i][-1])))
  ax.plot([0], [0], "k+", ms=10, mew=1.5, label="origin")
  ax.set_aspect("equal", adjustable="datalim")
  ax.autoscale_view()
  ax.set_xlabel("x (m)")
  ax.set_ylabel("y (m)")
  ax.grid(alpha=0.3)
  ax.legend(loc="upper right", fontsize=8)
  from matplotlib.cm import ScalarMappable
  cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.85)
  if schedule:
    cb.set_label("code c at that step")
    what = (f"trajectories, code from each start value, +{SCHEDULE_INCREMENT:g} every "
            f"{SCHEDULE_EVERY} steps up to {SCHEDULE_TOP:g}")
    mode = "deterministic" if res["settings"]["deterministic"] else "stochastic"
    title = _title(res, what, f"1 {mode} episode per start")
  else:
    cb.set_label("code c (fixed for the episode)")
    title = _title(res, "trajectories, one episode per fixed code")
  ax.set_title(title, fontsize=9)
  return _save(fig, out_dir, "trajectories_schedule.png" if schedule else "trajectories_fixed.png")


def plot_confusion(res: dict, out_dir: str) -> str:
  """Paper fig. 6: code x outcome class counts, with the best-assignment accuracy."""
  m = np.asarray(res["confusion"]["matrix"])
  s = res["summary"]
  fig = _figure(max(6.0, 2.2 + 1.1 * m.shape[1]), max(4.8, 2.4 + 0.95 * m.shape[0]))
  ax = fig.add_subplot()
  frac = m / np.maximum(m.sum(1, keepdims=True), 1)
  im = ax.imshow(frac, cmap="Blues", vmin=0, vmax=1)
  for i in range(m.shape[0]):
    for j in range(m.shape[1]):
      ax.text(j, i, str(m[i, j]), ha="center", va="center", fontsize=10,
              color="white" if frac[i, j] > 0.6 else "black")
  ax.set_xticks(range(m.shape[1]))
  ax.set_yticks(range(m.shape[0]))
  goal = res["outcome"]["kind"] == "goal"
  ax.set_xlabel("goal nearest the gripper at episode end" if goal
                else f"quantile class of {res['outcome']['name']}")
  ax.set_ylabel("code (category)")
  cb = fig.colorbar(im, ax=ax, shrink=0.8)
  cb.set_label("fraction of the code's episodes")
  extra = f", success {s['success_rate']:.2f}" if "success_rate" in s else ""
  ax.set_title(_title(res, "confusion matrix") +
               f"\nbest-assignment accuracy {s['assignment_accuracy']:.2f}{extra}", fontsize=9)
  return _save(fig, out_dir, "confusion_matrix.png")


def plot_return_and_length(res: dict, out_dir: str) -> str:
  """Per code: mean return +- std, mean episode length +- std (and success rate for Fetch)."""
  p = res["per_code"]
  codes = np.asarray(res["codes"])
  cont = res["latent"]["kind"] == "continuous"
  panels = [("return", "episode return"), ("length", "episode length (steps)")]
  if "success_rate" in p:
    panels.append(("success_rate", "success rate (ends < 5 cm from a goal)"))
  fig = _figure(4.2 * len(panels), 4.0)
  axes = fig.subplots(1, len(panels), squeeze=False)[0]
  x = codes if cont else np.arange(len(codes))
  for ax, (k, label) in zip(axes, panels, strict=True):
    if cont:
      _shade_prior(ax)
    if k == "success_rate":
      y, err = np.asarray(p[k]), None
    else:
      y, err = np.asarray(p[f"{k}_mean"]), np.asarray(p[f"{k}_std"])
    if cont:
      ax.errorbar(x, y, yerr=err, marker="o", ms=3.5, capsize=2.5, color="tab:green")
    else:
      ax.bar(x, y, yerr=err, capsize=4, color="tab:green", alpha=0.8)
      ax.set_xticks(x)
    if k == "length":
      ax.axhline(res["settings"]["episode_length"], color="0.4", ls="--", lw=1,
                 label="episode limit")
      ax.legend(loc="lower right", fontsize=8)
    if k == "success_rate":
      ax.set_ylim(0, 1.05)
    ax.set_xlabel("code c" if cont else "code (category)")
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
  fig.suptitle(_title(res, "return and episode length per code"), fontsize=10)
  return _save(fig, out_dir, "return_and_length_vs_code.png")


def make_figures(res: dict, out_dir: str) -> list[str]:
  """Every figure for an `evaluation.json` dict `res`; returns the PNG file names.

  continuous code: outcome vs code (figs. 3, 5), return and length vs code; ant also the two
  trajectory plots (fig. 4). categorical code: confusion matrix (fig. 6), return/length/success
  per code, and outcome per code when the outcome is not a goal.
  """
  figs = []
  categorical = res["latent"]["kind"] == "categorical"
  if categorical:
    figs.append(plot_confusion(res, out_dir))
  if not (categorical and res["outcome"]["kind"] == "goal"):
    figs.append(plot_outcome_vs_code(res, out_dir))
  if "trajectories" in res:
    figs.append(plot_trajectories(res, out_dir, schedule=False))
    figs.append(plot_trajectories(res, out_dir, schedule=True))
  figs.append(plot_return_and_length(res, out_dir))
  return figs


# --- video ------------------------------------------------------------------------------
def _render_worker(job_dir: str) -> None:
  """Renders the GIFs described in `job_dir/job.json` (runs in a subprocess: MUJOCO_GL is read
  when mujoco is imported, and a broken GL stack may crash the process). Self-contained: its
  source is executed on its own by `python -c`."""
  import json
  import os

  import mujoco
  import numpy as np
  from PIL import Image, ImageDraw

  with open(os.path.join(job_dir, "job.json")) as f:
    job = json.load(f)
  model = mujoco.MjModel.from_binary_path(os.path.join(job_dir, "model.mjb"))
  w, h = job["width"], job["height"]
  model.vis.global_.offwidth = max(model.vis.global_.offwidth, w)
  model.vis.global_.offheight = max(model.vis.global_.offheight, h)
  data = mujoco.MjData(model)
  renderer = mujoco.Renderer(model, h, w)
  cam = mujoco.MjvCamera()
  mujoco.mjv_defaultFreeCamera(model, cam)
  cam.distance, cam.elevation, cam.azimuth = job["distance"], job["elevation"], job["azimuth"]
  if job["track_body"] > 0:
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = job["track_body"]
  else:
    cam.lookat[:] = job["lookat"]
  for v in job["videos"]:
    qpos = np.load(os.path.join(job_dir, v["qpos"]))
    frames = []
    for q in qpos:
      data.qpos[:] = q
      mujoco.mj_forward(model, data)
      renderer.update_scene(data, cam)
      scn = renderer.scene
      for pos, rgba in zip(job["markers"], job["marker_rgba"], strict=True):
        if scn.ngeom < scn.maxgeom:
          mujoco.mjv_initGeom(scn.geoms[scn.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE,
                              np.array([0.02, 0, 0]), np.asarray(pos, np.float64),
                              np.eye(3).ravel(), np.asarray(rgba, np.float32))
          scn.ngeom += 1
      img = Image.fromarray(renderer.render())
      ImageDraw.Draw(img).text((6, 4), v["label"], fill=(255, 255, 255))
      frames.append(img)
    frames[0].save(v["out"], save_all=True, append_images=frames[1:], duration=job["frame_ms"],
                   loop=0)
    print("rendered", v["out"], len(frames), flush=True)


def render_videos(env, q0: np.ndarray, q: np.ndarray, lengths: np.ndarray, labels: list[str],
                  out_dir: str, dt: float, kind: str, width: int = 320, height: int = 240,
                  max_frames: int = 300, quiet: bool = False) -> dict:
  """Replays recorded qpos (`q0 [R, nq]`, `q [T, R, nq]`) through MuJoCo's renderer into one
  GIF per episode; tries MUJOCO_GL (if set), then egl, osmesa, glfw in a subprocess each.

  Returns {"status": "ok" | "skipped: why", "files": [...], "backend": ...}; never raises for a
  missing GL stack.
  """
  mj_model = getattr(getattr(env, "sys", None), "mj_model", None)
  if mj_model is None:
    msg = "skipped: this env has no MuJoCo model (env.sys.mj_model)"
    print(f"video {msg}", flush=True)
    return {"status": msg, "files": []}
  import mujoco
  stride = max(math.ceil(1.0 / (30.0 * dt)), math.ceil((q.shape[0] + 1) / max_frames), 1)
  job_dir = tempfile.mkdtemp(prefix="render-", dir=out_dir)
  mujoco.mj_saveModel(mj_model, os.path.join(job_dir, "model.mjb"), None)
  videos = []
  for r, label in enumerate(labels):
    traj = np.concatenate([q0[None, r], q[:int(lengths[r]), r]])[::stride]
    name = f"qpos_{r}.npy"
    np.save(os.path.join(job_dir, name), np.asarray(traj, np.float64))
    fname = "video_" + label.replace(" ", "").replace("=", "_").replace(".", "p") + ".gif"
    videos.append({"qpos": name, "label": label, "out": os.path.join(out_dir, fname),
                   "file": fname})
  markers, rgba = [], []
  if kind == "goal" and hasattr(env, "goals"):
    palette = [(0.9, 0.2, 0.2, 1), (0.2, 0.4, 0.9, 1), (0.2, 0.8, 0.3, 1), (0.9, 0.7, 0.1, 1)]
    markers = np.asarray(env.goals, np.float64).tolist()
    rgba = [palette[i % len(palette)] for i in range(len(markers))]
  if kind == "goal":
    lookat = np.mean(markers, 0).tolist() if markers else [1.3, 0.75, 0.5]
    cam = dict(track_body=0, lookat=lookat, distance=1.6, elevation=-35.0, azimuth=180.0)
  else:
    # A tracking camera on the root body; distances fit the Brax robots (the floor plane makes
    # stat.extent useless as a scale).
    cam = dict(track_body=1, lookat=[0, 0, 0], distance=5.0 if kind == "direction" else 4.0,
               elevation=-25.0, azimuth=90.0)
  job = dict(width=width, height=height, frame_ms=max(int(round(1000 * dt * stride)), 20),
             videos=videos, markers=markers, marker_rgba=rgba, **cam)
  with open(os.path.join(job_dir, "job.json"), "w") as f:
    json.dump(job, f)
  src = "import sys\n" + inspect.getsource(_render_worker) + "\n_render_worker(sys.argv[1])\n"
  tried = []
  user = os.environ.get("MUJOCO_GL")
  backends = [user] + [b for b in GL_BACKENDS if b != user] if user else list(GL_BACKENDS)
  result = None
  for backend in backends:
    envvars = {**os.environ, "MUJOCO_GL": backend}
    envvars.pop("PYOPENGL_PLATFORM", None)
    if backend in ("egl", "osmesa"):
      envvars["PYOPENGL_PLATFORM"] = backend
    try:
      p = subprocess.run([sys.executable, "-c", src, job_dir], env=envvars, capture_output=True,
                         text=True, timeout=1800)
      ok = p.returncode == 0
      err = (p.stderr.strip().splitlines() or [f"exit {p.returncode}"])[-1]
    except subprocess.TimeoutExpired:
      ok, err = False, "timed out"
    if ok:
      result = {"status": "ok", "backend": backend, "files": [v["file"] for v in videos]}
      break
    tried.append(f"{backend}: {err[:160]}")
  import shutil
  shutil.rmtree(job_dir, ignore_errors=True)
  if result is None:
    result = {"status": "skipped: no working OpenGL backend for MuJoCo (" + "; ".join(tried) + ")",
              "files": []}
    print("video skipped: no OpenGL backend could render (tried " + ", ".join(backends) +
          "). On a GPU machine install the NVIDIA EGL libraries, on CPU install OSMesa "
          "(apt-get install libosmesa6) and rerun with --video; details in evaluation.json.",
          flush=True)
  elif not quiet:
    print(f"videos ({result['backend']}): " + ", ".join(result["files"]), flush=True)
  return result


# --- the evaluation ---------------------------------------------------------------------
def _json_safe(x):
  """Recursively turns numpy scalars/arrays into Python and non-finite floats into None (JSON
  has no NaN)."""
  if isinstance(x, dict):
    return {k: _json_safe(v) for k, v in x.items()}
  if isinstance(x, list | tuple):
    return [_json_safe(v) for v in x]
  if isinstance(x, np.ndarray):
    return _json_safe(x.tolist())
  if isinstance(x, np.generic):
    x = x.item()
  if isinstance(x, float):
    return round(x, 6) if math.isfinite(x) else None
  return x


def _last_metrics_row(run_dir: str) -> dict | None:
  path = os.path.join(run_dir, "metrics.jsonl")
  if not os.path.isfile(path):
    return None
  with open(path) as f:
    rows = [line for line in f if line.strip()]
  return json.loads(rows[-1]) if rows else None


def load_for_eval(run_dir: str) -> tuple[Learner, TrainState]:
  """`training.load`, with a missing config.json reported as `FileNotFoundError`."""
  from inforl_jax.training import load
  if not os.path.isfile(os.path.join(run_dir, "config.json")):
    raise FileNotFoundError(f"{run_dir} is not a run directory (no config.json)")
  return load(run_dir)


def evaluate_run(run_dir: str, *, episodes: int | None = None, deterministic: bool = True,
                 episode_length: int | None = None, seed: int | None = None,
                 video: bool = False, video_codes: Sequence[float] | None = None,
                 out: str | None = None, mi_bins: int = MI_BINS,
                 outcome_metric: str | None = None, quiet: bool = False,
                 learner: Learner | None = None, ts: TrainState | None = None) -> dict:
  """Evaluates the last checkpoint of `run_dir` (or the given `learner`, `ts`) and writes
  figures and `evaluation.json` into `out` (default `run_dir/eval`).

  Args:
    episodes: episodes per code (default 10 continuous, 100 categorical).
    deterministic: policy mean (True) or sampled actions.
    episode_length: steps per episode (default: the run's, capped at the env's own limit, e.g.
      Fetch's 50).
    seed: PRNG seed of resets (and actions, if stochastic); default the run's seed.
    video: also render one GIF per code in `video_codes` (default 0, .25, .5, .75, 1 for
      continuous codes, every category for categorical ones).
    mi_bins: bins of the code and of the outcome for the mutual information.
    outcome_metric: score episodes by the final value of this env metric instead of the env's
      default outcome.
    learner, ts: evaluate these instead of loading `run_dir` (e.g. right after training).

  Returns:
    The content of `evaluation.json` (see the module docstring for every number).
  """
  t0 = time.time()
  if learner is None or ts is None:
    learner, ts = load_for_eval(run_dir)
  cfg, prior, env = learner.config, learner.prior, learner.env.env
  # The rollout makes its own envs; the training batch (abstract after `load_for_eval`, 4096
  # MJX states after training) must not become an input of the jitted program.
  ts = ts.replace(env_state=None)
  out_dir = out or os.path.join(run_dir, "eval")
  os.makedirs(out_dir, exist_ok=True)
  seed = cfg.seed if seed is None else seed
  episodes = episodes or DEFAULT_EPISODES[prior.kind]
  length = episode_length or min(cfg.episode_length, getattr(env, "episode_length", 10**9))
  dt = float(getattr(env, "dt", 1.0))
  metric_names = list(jax.eval_shape(env.reset, jax.random.PRNGKey(0)).metrics)
  outcome = outcome_for(cfg.env, metric_names, env, outcome_metric)
  plan = make_plan(prior.kind, prior.dim, episodes, length,
                   with_schedule=outcome.kind == "direction" and prior.kind == "continuous")

  # Episodes to film: the first of each selected code.
  record: tuple[int, ...] = ()
  video_labels: list[str] = []
  if video:
    if prior.kind == "categorical":
      sel = list(range(prior.dim)) if video_codes is None else [int(v) for v in video_codes]
      video_labels = [f"code {k}" for k in sel]
    else:
      wanted = VIDEO_CODES_CONTINUOUS if video_codes is None else video_codes
      sel = [int(np.argmin(np.abs(plan.code_values - v))) for v in wanted]
      video_labels = [f"c={plan.code_values[k]:.2f}" for k in sel]
    record = tuple(k * episodes for k in sel)

  codes = jnp.asarray(plan.code_schedule(length))
  if not quiet:
    print(f"evaluating {run_dir}: {codes.shape[1]} episodes x {length} steps "
          f"({'deterministic' if deterministic else 'stochastic'}), one jitted rollout...",
          flush=True)
  run = jax.jit(functools.partial(rollout, learner, deterministic=deterministic, record=record))
  traj = jax.device_get(run(ts, codes, jax.random.PRNGKey(seed)))
  t_roll = time.time() - t0

  feats = episode_features(traj, outcome, dt)
  res = {
      "schema": SCHEMA,
      "run": {"run_dir": os.path.abspath(run_dir), "run_name": os.path.basename(
          os.path.normpath(run_dir)), "env": cfg.env, "posterior_weight": cfg.posterior_weight,
          "iteration": int(ts.iteration), "env_steps": int(ts.iteration) * cfg.steps_per_iteration,
          "seed": cfg.seed, "code_reflected": code_reflected(run_dir)},
      "latent": {"kind": prior.kind, "dim": prior.dim, "swept_dim": plan.swept_dim,
                 "circular": prior.circular},
      "settings": {"episodes_per_code": episodes, "deterministic": deterministic,
                   "episode_length": length, "seed": seed, "dt": dt, "mi_bins": mi_bins,
                   "mi_permutations": MI_PERMUTATIONS},
      "outcome": dataclasses.asdict(outcome),
      "codes": plan.code_values.tolist(),
      "in_prior": plan.in_prior().tolist(),
      "env_info": {},
  }
  if outcome.kind == "speed" and hasattr(env, "d_threshold"):
    res["env_info"]["min_rewarded_speed"] = float(env.d_threshold) / dt
  if outcome.kind == "goal" and hasattr(env, "goals"):
    res["env_info"]["goals"] = np.asarray(env.goals).tolist()
  res.update(analyse(feats, plan, outcome, mi_bins, MI_PERMUTATIONS, seed))
  if outcome.kind == "direction" and prior.kind == "continuous":
    firsts = [k * episodes for k in range(len(plan.code_values))]
    fixed = positions(traj, firsts, dt)
    res["trajectories"] = {"fixed": {
        "codes": plan.code_values.tolist(), "episode": firsts,
        "x": [p[:, 0].tolist() for p in fixed], "y": [p[:, 1].tolist() for p in fixed]}}
    sched_eps = list(range(plan.num_fixed, plan.num_fixed + len(plan.schedule_starts)))
    sp = positions(traj, sched_eps, dt)
    res["trajectories"]["schedule"] = {
        "codes": plan.schedule_starts.tolist(),
        "code": [plan.schedule[:len(p) - 1, i, plan.swept_dim].tolist() for i, p in enumerate(sp)],
        "x": [p[:, 0].tolist() for p in sp], "y": [p[:, 1].tolist() for p in sp],
        "return": feats["return"][plan.num_fixed:].tolist(),
        "length": feats["length"][plan.num_fixed:].tolist()}
  res["training_final"] = _last_metrics_row(run_dir)

  res = _json_safe(res)
  res["figures"] = make_figures(res, out_dir)
  if video:
    lengths = feats["length"][list(record)]
    res["video"] = render_videos(env, traj["q0"], traj["q"], lengths, video_labels, out_dir, dt,
                                 outcome.kind, quiet=quiet)
  res["seconds"] = {"rollout_with_compile": round(t_roll, 2), "total": round(time.time() - t0, 2)}
  with open(os.path.join(out_dir, "evaluation.json"), "w") as f:
    json.dump(res, f, indent=1, allow_nan=False)
  if not quiet:
    _print_summary(res, out_dir)
  return res


def _print_summary(res: dict, out_dir: str) -> None:
  s = res["summary"]
  mi = s["mutual_information"]
  parts = [f"return {s['return_mean']:.1f}", f"length {s['length_mean']:.0f}"]
  if s.get("spearman") is not None:
    parts.append(f"Spearman {s['spearman']:.2f}")
  if s.get("span") is not None:
    parts.append(f"span {s['span']:.3g} {res['outcome']['unit']}".rstrip())
  if "coverage_deg" in s:
    parts.append(f"coverage {s['coverage_deg']:.0f} deg")
  if "assignment_accuracy" in s:
    parts.append(f"assignment accuracy {s['assignment_accuracy']:.2f}")
  if "success_rate" in s:
    parts.append(f"success {s['success_rate']:.2f}")
  parts.append(f"MI {mi['mi_bits']:.2f}/{mi['entropy_code_bits']:.2f} bits "
               f"(chance {mi['null_mi_bits_mean']:.2f})")
  print(f"{res['run']['env']}: " + ", ".join(parts), flush=True)
  if s.get("episodes_identical_per_code"):
    print("note: every episode of a code was identical (deterministic policy and reset); "
          "--stochastic gives episode-to-episode spread", flush=True)
  print(f"wrote {os.path.join(out_dir, 'evaluation.json')} and "
        f"{', '.join(res['figures'])} in {res['seconds']['total']:.0f}s", flush=True)


# --- command line -----------------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(
      prog="python -m inforl_jax.evaluate",
      description="Interpretability evaluation of a run: code sweeps, figures (paper figs. 3-6) "
                  "and evaluation.json in RUN_DIR/eval.")
  p.add_argument("run_dir", help="run directory (config.json + checkpoints/)")
  p.add_argument("--episodes", type=int, default=None,
                 help="episodes per code (default 10 for continuous, 100 for categorical codes)")
  p.add_argument("--stochastic", action="store_true",
                 help="sample actions (default: deterministic policy mean)")
  p.add_argument("--episode-length", type=int, default=None,
                 help="steps per episode (default: the run's, at most the env's own limit)")
  p.add_argument("--seed", type=int, default=None, help="PRNG seed (default: the run's)")
  p.add_argument("--video", action="store_true",
                 help="render one GIF per selected code with MuJoCo (skipped with a message "
                      "when no OpenGL backend works)")
  p.add_argument("--video-codes", type=str, default=None,
                 help="comma-separated codes to film (default 0,0.25,0.5,0.75,1 or every "
                      "category)")
  p.add_argument("--out", default=None, help="output directory (default RUN_DIR/eval)")
  p.add_argument("--mi-bins", type=int, default=MI_BINS,
                 help=f"bins of code and outcome for the mutual information (default {MI_BINS})")
  p.add_argument("--outcome-metric", default=None,
                 help="score episodes by the final value of this env metric instead")
  p.add_argument("--quiet", action="store_true", help="print nothing but errors")
  return p


def main(argv: Sequence[str] | None = None) -> int:
  a = _parser().parse_args(argv)
  for name in ("episodes", "episode_length", "mi_bins"):
    v = getattr(a, name)
    if v is not None and v < 1:
      print(f"error: --{name.replace('_', '-')} must be >= 1, got {v}", file=sys.stderr)
      return 2
  if not os.path.isfile(os.path.join(a.run_dir, "config.json")):
    print(f"error: {a.run_dir} is not a run directory (no config.json)", file=sys.stderr)
    return 2
  try:
    codes = None if a.video_codes is None else [float(v) for v in a.video_codes.split(",")]
  except ValueError:
    print(f"error: --video-codes must be comma-separated numbers, got {a.video_codes!r}",
          file=sys.stderr)
    return 2
  try:
    evaluate_run(a.run_dir, episodes=a.episodes, deterministic=not a.stochastic,
                 episode_length=a.episode_length, seed=a.seed, video=a.video, video_codes=codes,
                 out=a.out, mi_bins=a.mi_bins, outcome_metric=a.outcome_metric, quiet=a.quiet)
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  return 0


if __name__ == "__main__":
  sys.exit(main())
