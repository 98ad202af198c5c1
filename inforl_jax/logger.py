"""Writing metrics at the edge: stdout progress line, metrics.jsonl, TensorBoard."""

from __future__ import annotations

import json
import math
import os
import sys
import time

import numpy as np


def _fmt_count(n: float) -> str:
  for unit, div in (("G", 1e9), ("M", 1e6), ("k", 1e3)):
    if abs(n) >= div:
      return f"{n / div:.2f}{unit}"
  return f"{n:.0f}"


def _fmt_time(s: float) -> str:
  if not math.isfinite(s):
    return "?"
  s = int(s)
  return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class RunLogger:
  """Appends one row per logged chunk to `metrics.jsonl` (flushed) and TensorBoard."""

  def __init__(self, run_dir: str, quiet: bool = False):
    self.quiet = quiet
    self._jsonl = open(os.path.join(run_dir, "metrics.jsonl"), "a")
    try:
      from tensorboardX import SummaryWriter
      self._tb = SummaryWriter(os.path.join(run_dir, "tb"))
    except ImportError:  # tensorboardX is a dependency, but don't die on logging alone
      self._tb = None
    self._t0 = time.time()

  def log(self, row: dict, total_steps: int) -> None:
    row = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}
    self._jsonl.write(json.dumps(row) + "\n")
    self._jsonl.flush()
    step = row["env_steps"]
    if self._tb is not None:
      for k, v in row.items():
        if isinstance(v, int | float) and k != "env_steps":
          self._tb.add_scalar(k, v, step)
      self._tb.flush()
    if not self.quiet:
      sps = row.get("steps_per_second") or float("nan")
      # The first chunk's rate includes compilation; an ETA from it would be far off.
      first = row.get("includes_compile", False)
      eta = (total_steps - step) / sps if sps > 0 and not first else float("nan")
      ret = row.get("episode_return")
      parts = [f"it {row['iteration']}", f"steps {_fmt_count(step)}/{_fmt_count(total_steps)}",
               f"{_fmt_count(sps)} steps/s" + (" (incl. compile)" if first else ""),
               f"return {ret:.1f}" if ret is not None else "return -",
               f"post loss {row.get('posterior_loss', float('nan')):.4f}",
               f"acc {row.get('posterior_accuracy_rollout', float('nan')):.3f}",
               f"ETA {_fmt_time(eta)}"]
      if row.get("nan_resets"):
        parts.append(f"NaN resets {row['nan_resets']:.0f}")
      print(" | ".join(parts), flush=True)

  def close(self) -> None:
    self._jsonl.close()
    if self._tb is not None:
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
