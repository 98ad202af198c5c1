"""The run directory: the one place that names its files, reads and writes them.

<out>/<run>/
  config.json        the full resolved config (what --resume reads)
  run_info.json      where and how long it trained, one entry per training session
  warm_start.json    only for --init-from: what the run started from
  metrics.jsonl      one row per logged chunk
  tb/                TensorBoard events, the same rows
  checkpoints/<it>/  orbax checkpoints
  eval/              evaluation.json and figures
"""

from __future__ import annotations

import json
import os
import shutil
import time

import jax

from inforl_jax import checkpoint, parallel
from inforl_jax.config import Config, ConfigError
from inforl_jax.learner import Learner, LearnerState, make_learner

CONFIG = "config.json"
RUN_INFO = "run_info.json"
WARM_START = "warm_start.json"
METRICS = "metrics.jsonl"
TENSORBOARD = "tb"
CHECKPOINTS = "checkpoints"
EVAL = "eval"
EVALUATION = "evaluation.json"
RECORDS = (CONFIG, METRICS, RUN_INFO, WARM_START)
"""The files that travel with an exported run (`export.py`)."""


class RunDirError(ConfigError):
  """A path that is not a run directory, or a run directory that cannot be used as asked."""


def is_run_dir(path: str) -> bool:
  return os.path.isfile(os.path.join(path, CONFIG))


def require(path: str, use: str = "") -> None:
  """Raises RunDirError unless `path` is a run directory; `use` names what it was given for
  (e.g. "--resume")."""
  if not is_run_dir(path):
    raise RunDirError(
      f"{use + ' ' if use else ''}{path} is not a run directory (no {CONFIG} there)"
    )


def checkpoints(path: str) -> str:
  return os.path.join(path, CHECKPOINTS)


def eval_dir(path: str) -> str:
  return os.path.join(path, EVAL)


def metrics_path(path: str) -> str:
  return os.path.join(path, METRICS)


def tensorboard_dir(path: str) -> str:
  return os.path.join(path, TENSORBOARD)


def new(config: Config) -> str:
  """The path of a new run directory for `config` (not created): `<out>/<run_name>`, or
  `<out>/<env>-<timestamp>`; raises RunDirError if it already holds a run."""
  name = config.run_name or f"{config.env}-{time.strftime('%Y%m%d-%H%M%S')}"
  path = os.path.join(config.out, name)
  if is_run_dir(path):
    raise RunDirError(
      f"run directory {path} already holds a run: pick another --run-name or "
      f"continue it with --resume {path}"
    )
  return path


# --- config, run info, warm start --------------------------------------------------------
def _read_json(path: str, name: str) -> dict:
  p = os.path.join(path, name)
  if not os.path.exists(p):
    return {}
  with open(p) as f:
    return json.load(f)


def _write_json(path: str, name: str, data: dict, indent: int = 1) -> None:
  if parallel.is_main_process():
    os.makedirs(path, exist_ok=True)
    with open(os.path.join(path, name), "w") as f:
      json.dump(data, f, indent=indent)


def read_config(path: str) -> Config:
  require(path)
  return Config.from_json(_read_json(path, CONFIG))


def write_config(path: str, config: Config) -> None:
  _write_json(path, CONFIG, config.to_json(), indent=2)


def read_run_info(path: str) -> dict:
  """`run_info.json` ({} if there is none)."""
  return _read_json(path, RUN_INFO)


def write_run_info(path: str, info: dict) -> None:
  _write_json(path, RUN_INFO, info)


def append_session(path: str, session: dict) -> None:
  """Adds one training session (device, wall-clock, where it stopped) to `run_info.json`."""
  info = read_run_info(path)
  info.setdefault("sessions", []).append(
    {
      "device": jax.devices()[0].device_kind,
      "backend": jax.default_backend(),
      "devices": jax.device_count(),
      "jax": jax.__version__,
      "finished": time.strftime("%Y-%m-%d %H:%M:%S"),
      **session,
    }
  )
  write_run_info(path, info)


def read_warm_start(path: str) -> dict:
  return _read_json(path, WARM_START)


def write_warm_start(path: str, record: dict) -> None:
  _write_json(path, WARM_START, record)


def read_evaluation(path: str) -> dict | None:
  """`eval/evaluation.json`, or None if the run has not been evaluated."""
  return _read_json(eval_dir(path), EVALUATION) or None


def write_evaluation(out_dir: str, evaluation: dict) -> None:
  os.makedirs(out_dir, exist_ok=True)
  with open(os.path.join(out_dir, EVALUATION), "w") as f:
    json.dump(evaluation, f, indent=1, allow_nan=False)


# --- metrics ----------------------------------------------------------------------------
def read_metrics(path: str) -> list[dict]:
  """Every row of `metrics.jsonl`, oldest first ([] if there is none)."""
  p = metrics_path(path)
  if not os.path.isfile(p):
    return []
  with open(p) as f:
    return [json.loads(line) for line in f if line.strip()]


def cut_metrics(path: str, iteration: int) -> list[dict]:
  """Drops the rows of `metrics.jsonl` past `iteration` (written after the checkpoint a run
  resumes from, or past an exported step) and returns the rows kept. TensorBoard's events are
  left to the caller (`logger.RunLogger` rebuilds them from these rows)."""
  rows = read_metrics(path)
  kept = [r for r in rows if r["iteration"] <= iteration]
  if len(kept) != len(rows) and parallel.is_main_process():
    with open(metrics_path(path), "w") as f:
      f.writelines(json.dumps(r) + "\n" for r in kept)
  return kept


# --- loading a run ------------------------------------------------------------------------
def load(path: str, step: int | None = None) -> tuple[Learner, LearnerState]:
  """The learner and the checkpointed state of a run directory: its last checkpoint, or that of
  iteration `step`.

  The restore template is abstract (`jax.eval_shape`), so nothing is compiled and no env batch
  is reset: `state.env_state` is shapes only (`learner.env.reset` makes a live batch)."""
  config = read_config(path)
  learner = make_learner(config, data_parallel=False)
  template = jax.eval_shape(learner.init, jax.random.PRNGKey(config.seed))
  return learner, checkpoint.restore(checkpoints(path), template, step=step)


# --- exporting ----------------------------------------------------------------------------
def copy_records(src: str, dst: str) -> None:
  """Copies `src`'s config, metrics, run info and warm start record (those it has) into `dst`."""
  os.makedirs(dst, exist_ok=True)
  for name in RECORDS:
    if os.path.exists(os.path.join(src, name)):
      shutil.copy2(os.path.join(src, name), os.path.join(dst, name))


def copy_eval(src: str, dst: str) -> None:
  if os.path.isdir(eval_dir(src)):
    shutil.copytree(eval_dir(src), eval_dir(dst), dirs_exist_ok=True)


def cut_records(path: str, iteration: int, steps_per_iteration: int) -> None:
  """Makes a copy of a run say what it was at `iteration` (an export of an earlier
  checkpoint): metrics rows up to it, the budget it had reached, and the training sessions that
  led there. A session that went on past it counts with the share of its wall-clock of the
  iterations up to it, marked `wall_s_estimated` (only its end was timed)."""
  cut_metrics(path, iteration)
  cfg = _read_json(path, CONFIG)
  cfg["total_steps"] = iteration * steps_per_iteration
  _write_json(path, CONFIG, cfg, indent=2)
  info = read_run_info(path)
  if not info:
    return
  kept, start = [], 0
  for sess in info.get("sessions", []):
    end = sess.get("iteration", 0)
    if end <= iteration:
      kept.append(sess)
    elif start < iteration:
      frac = (iteration - start) / (end - start)
      part = {
        **sess,
        "iteration": iteration,
        "env_steps": iteration * steps_per_iteration,
        "wall_s_estimated": True,
      }
      for k in ("wall_s", "wall_s_with_compile"):
        if k in sess:
          part[k] = sess[k] * frac
      kept.append(part)
    start = end
  info["sessions"] = kept
  info["exported_iteration"] = iteration
  write_run_info(path, info)
