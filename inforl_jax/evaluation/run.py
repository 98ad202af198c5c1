"""`evaluate_run`: one evaluation of a run, from its checkpoint to `eval/evaluation.json` and
the figures."""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

import envs_mjx
from inforl_jax import rundir
from inforl_jax.config import PhysicsOverflowError, overflow_message
from inforl_jax.evaluation.analysis import MI_BINS, MI_PERMUTATIONS, analyse
from inforl_jax.evaluation.episodes import episode_features, positions, rollout
from inforl_jax.evaluation.figures import make_figures
from inforl_jax.evaluation.plan import DEFAULT_EPISODES, make_plan
from inforl_jax.evaluation.video import VIDEO_CODES_CONTINUOUS, render_videos
from inforl_jax.learner import Learner, LearnerState, make_env

SCHEMA = "inforl-evaluation/1"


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


def evaluate_run(
  run_dir: str,
  *,
  episodes: int | None = None,
  deterministic: bool = True,
  episode_length: int | None = None,
  seed: int | None = None,
  video: bool = False,
  video_codes: Sequence[float] | None = None,
  out: str | None = None,
  mi_bins: int = MI_BINS,
  outcome_metric: str | None = None,
  quiet: bool = False,
  learner: Learner | None = None,
  ts: LearnerState | None = None,
) -> dict:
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
    learner, ts = rundir.load(run_dir)
  cfg, prior, env = learner.config, learner.prior, learner.env.env
  # The rollout makes its own envs; the training batch (abstract after `rundir.load`, 4096
  # MJX states after training) must not become an input of the jitted program.
  ts = ts.replace(env_state=None)
  out_dir = out or rundir.eval_dir(run_dir)
  os.makedirs(out_dir, exist_ok=True)
  seed = cfg.seed if seed is None else seed
  episodes = episodes or DEFAULT_EPISODES[prior.kind]
  length = episode_length or min(cfg.episode_length, getattr(env, "episode_length", 10**9))
  dt = float(getattr(env, "dt", 1.0))
  metric_names = list(jax.eval_shape(env.reset, jax.random.PRNGKey(0)).metrics)
  outcome = (
    envs_mjx.spec(cfg.env).outcome
    if outcome_metric is None
    else (envs_mjx.final_metric(outcome_metric))
  )
  needed = {
    "direction": ("x_velocity", "y_velocity", "x_position", "y_position"),
    "speed": ("x_velocity",),
    "goal": ("nearest_goal", "success", "distance"),
    "metric": (outcome.metric,),
  }[outcome.kind]
  missing = [m for m in needed if m not in metric_names]
  if missing:
    raise ValueError(
      f"{cfg.env}'s outcome ({outcome.kind}) needs the metrics {missing}, which "
      f"it does not have; its metrics: {', '.join(sorted(metric_names))}"
    )
  num_classes = int(getattr(env, "n_goals", 0)) if outcome.discrete else 0
  plan = make_plan(
    prior.kind,
    prior.dim,
    episodes,
    length,
    with_schedule=outcome.kind == "direction" and prior.kind == "continuous",
  )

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
  # Warp's buffers are sized for the worlds that step together: here the plan's episodes.
  rollout_env = env if cfg.physics == "jax" else make_env(cfg, codes.shape[1])
  if not quiet:
    print(
      f"evaluating {run_dir}: {codes.shape[1]} episodes x {length} steps "
      f"({'deterministic' if deterministic else 'stochastic'}), one jitted rollout...",
      flush=True,
    )
  run = jax.jit(
    functools.partial(rollout, learner, deterministic=deterministic, record=record, env=rollout_env)
  )
  traj = jax.device_get(run(ts, codes, jax.random.PRNGKey(seed)))
  t_roll = time.time() - t0
  overflowed = int(np.sum(traj["overflow"] > 0))
  if overflowed:  # its physics is wrong, so are its numbers: none are reported
    raise PhysicsOverflowError(
      overflow_message(cfg, f"evaluation of {run_dir}: {overflowed} of {codes.shape[1]} episodes")
    )

  feats = episode_features(traj, outcome, dt)
  res = {
    "schema": SCHEMA,
    "run": {
      "run_dir": os.path.abspath(run_dir),
      "run_name": os.path.basename(os.path.normpath(run_dir)),
      "env": cfg.env,
      "posterior_weight": cfg.posterior_weight,
      "iteration": int(ts.iteration),
      "env_steps": int(ts.iteration) * cfg.steps_per_iteration,
      "seed": cfg.seed,
    },
    "latent": {"kind": prior.kind, "dim": prior.dim, "swept_dim": plan.swept_dim},
    "settings": {
      "episodes_per_code": episodes,
      "deterministic": deterministic,
      "episode_length": length,
      "seed": seed,
      "dt": dt,
      "mi_bins": mi_bins,
      "mi_permutations": MI_PERMUTATIONS,
    },
    "outcome": {
      **dataclasses.asdict(outcome),
      "circular": outcome.circular,
      "discrete": outcome.discrete,
      "num_classes": num_classes,
    },
    "codes": plan.code_values.tolist(),
    "in_prior": plan.in_prior().tolist(),
    "env_info": {},
  }
  if outcome.kind == "speed" and hasattr(env, "d_threshold"):
    res["env_info"]["min_rewarded_speed"] = float(env.d_threshold) / dt
  if outcome.kind == "goal" and hasattr(env, "goals"):
    res["env_info"]["goals"] = np.asarray(env.goals).tolist()
  res.update(analyse(feats, plan, outcome, num_classes, mi_bins, MI_PERMUTATIONS, seed))
  if outcome.kind == "direction" and prior.kind == "continuous":
    firsts = [k * episodes for k in range(len(plan.code_values))]
    fixed = positions(traj, firsts, dt)
    res["trajectories"] = {
      "fixed": {
        "codes": plan.code_values.tolist(),
        "episode": firsts,
        "x": [p[:, 0].tolist() for p in fixed],
        "y": [p[:, 1].tolist() for p in fixed],
      }
    }
    sched_eps = list(range(plan.num_fixed, plan.num_fixed + len(plan.schedule_starts)))
    sp = positions(traj, sched_eps, dt)
    res["trajectories"]["schedule"] = {
      "codes": plan.schedule_starts.tolist(),
      "code": [plan.schedule[: len(p) - 1, i, plan.swept_dim].tolist() for i, p in enumerate(sp)],
      "x": [p[:, 0].tolist() for p in sp],
      "y": [p[:, 1].tolist() for p in sp],
      "return": feats["return"][plan.num_fixed :].tolist(),
      "length": feats["length"][plan.num_fixed :].tolist(),
    }
  res["training_final"] = (rundir.read_metrics(run_dir) or [None])[-1]

  res = _json_safe(res)
  res["figures"] = make_figures(res, out_dir)
  if video:
    lengths = feats["length"][list(record)]
    res["video"] = render_videos(
      env, traj["q0"], traj["q"], lengths, video_labels, out_dir, dt, outcome.kind, quiet=quiet
    )
  res["seconds"] = {"rollout_with_compile": round(t_roll, 2), "total": round(time.time() - t0, 2)}
  rundir.write_evaluation(out_dir, res)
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
  parts.append(
    f"MI {mi['mi_bits']:.2f}/{mi['entropy_code_bits']:.2f} bits "
    f"(chance {mi['null_mi_bits_mean']:.2f})"
  )
  print(f"{res['run']['env']}: " + ", ".join(parts), flush=True)
  if s.get("episodes_identical_per_code"):
    print(
      "note: every episode of a code was identical (deterministic policy and reset); "
      "--stochastic gives episode-to-episode spread",
      flush=True,
    )
  print(
    f"wrote {os.path.join(out_dir, 'evaluation.json')} and "
    f"{', '.join(res['figures'])} in {res['seconds']['total']:.0f}s",
    flush=True,
  )
