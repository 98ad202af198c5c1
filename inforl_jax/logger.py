"""Writing metrics at the edge: stdout progress line, metrics.jsonl, TensorBoard."""

from __future__ import annotations

import json
import math
import shutil
import sys
import time

import numpy as np
from tensorboardX import SummaryWriter

from inforl_jax import rundir


def _fmt_count(n: float) -> str:
  for unit, div in (("G", 1e9), ("M", 1e6), ("k", 1e3)):
    if abs(n) >= div:
      return f"{n / div:.2f}{unit}"
  return f"{n:.0f}"


def eta_seconds(steps_left: float, steps_per_second: float, includes_compile: bool) -> float:
  """Seconds to go at this rate; NaN where unknown (no rate yet, or a rate that includes the
  compilation, which would put the ETA far off)."""
  if includes_compile or not steps_per_second > 0:
    return float("nan")
  return max(steps_left, 0) / steps_per_second


def format_duration(s: float) -> str:
  """`12m05s`, `1h07m`, or `?` where not finite."""
  if not math.isfinite(s):
    return "?"
  s = int(s)
  return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class RunLogger:
  """Appends one row per logged chunk to a run's `metrics.jsonl` (flushed) and TensorBoard.

  A run that starts at `iteration` (resumed from that checkpoint) first drops the rows written
  after it, which a run killed between a log row and its next checkpoint leaves behind, and
  rebuilds TensorBoard's events from the rows kept, so both hold each iteration once."""

  def __init__(self, run_dir: str, quiet: bool = False, iteration: int = 0):
    self.quiet = quiet
    kept = rundir.cut_metrics(run_dir, iteration)
    shutil.rmtree(rundir.tensorboard_dir(run_dir), ignore_errors=True)
    self._jsonl = open(rundir.metrics_path(run_dir), "a")
    self._tb = SummaryWriter(rundir.tensorboard_dir(run_dir))
    for row in kept:
      self._scalars(row)
    self._t0 = time.time()

  def _scalars(self, row: dict) -> None:
    for k, v in row.items():
      if isinstance(v, int | float) and k != "env_steps":
        self._tb.add_scalar(k, v, row["env_steps"])
    self._tb.flush()

  def log(self, row: dict, total_steps: int) -> None:
    row = {
      k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()
    }
    self._jsonl.write(json.dumps(row) + "\n")
    self._jsonl.flush()
    self._scalars(row)
    step = row["env_steps"]
    if not self.quiet:
      sps = row.get("steps_per_second") or float("nan")
      first = row.get("includes_compile", False)
      eta = eta_seconds(total_steps - step, sps, first)
      ret = row.get("episode_return")
      parts = [
        f"it {row['iteration']}",
        f"steps {_fmt_count(step)}/{_fmt_count(total_steps)}",
        f"{_fmt_count(sps)} steps/s" + (" (incl. compile)" if first else ""),
        f"return {ret:.1f}" if ret is not None else "return -",
        f"post loss {row.get('posterior_loss', float('nan')):.4f}",
        f"acc {row.get('posterior_accuracy_rollout', float('nan')):.3f}",
        f"ETA {format_duration(eta)}",
      ]
      if row.get("nan_resets"):
        parts.append(f"NaN resets {row['nan_resets']:.0f}")
      print(" | ".join(parts), flush=True)

  def close(self) -> None:
    self._jsonl.close()
    self._tb.close()


def chunk_row(metrics: dict, iteration: int, env_steps: int, sps: float) -> dict:
  """Reduces stacked per-iteration metrics `[K]` to one row: means over the chunk (episode
  statistics weighted by the number of episodes that ended), sums for counts."""
  m = {k: np.asarray(v, dtype=np.float64) for k, v in metrics.items()}
  row: dict = {"iteration": iteration, "env_steps": env_steps, "steps_per_second": sps}
  n_ep = m.pop("episodes")
  for k in ("episode_return", "episode_length"):
    v = m.pop(k)
    ok = n_ep > 0
    row[k] = float(np.sum(v[ok] * n_ep[ok]) / np.sum(n_ep[ok])) if ok.any() else float("nan")
  row["episodes"] = float(np.sum(n_ep))
  row["nan_resets"] = float(np.sum(m.pop("nan_resets")))
  for k, v in m.items():
    row[k] = float(np.mean(v))
  return row


def err(msg: str) -> None:
  print(f"error: {msg}", file=sys.stderr, flush=True)
