"""Which episodes an evaluation runs (paper section 4): the code grid and, for directions, the
paper's growing-code schedule.

* continuous codes: c is swept over [-0.25, 1.25] in steps of 0.05 (31 values, the paper's
  grid; the prior is U(0, 1), so the ends show extrapolation), 10 episodes per value;
* categorical codes: every category, 100 episodes each.
"""

from __future__ import annotations

import dataclasses

import numpy as np

SWEEP_CODES = np.round(-0.25 + 0.05 * np.arange(31), 2)
"""Continuous code values of the sweep (paper figs. 3-5): [-0.25, 1.25] in steps of 0.05."""
SCHEDULE_INCREMENT, SCHEDULE_EVERY, SCHEDULE_TOP = 0.05, 50, 1.25
"""Paper fig. 4 right: the code starts at each sweep value and grows by 0.05 every 50 steps up
to 1.25."""
DEFAULT_EPISODES = {"continuous": 10, "categorical": 100}


@dataclasses.dataclass(frozen=True)
class Plan:
  """The episodes of one evaluation: `num_codes * episodes` fixed-code episodes (code-major),
  then, for directions, one episode per schedule start."""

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


def schedule_codes(
  starts: np.ndarray,
  length: int,
  increment: float = SCHEDULE_INCREMENT,
  every: int = SCHEDULE_EVERY,
  top: float = SCHEDULE_TOP,
) -> np.ndarray:
  """`[T, S]` code at step t of an episode starting at `starts[s]`: start + increment *
  floor(t / every), capped at `top` (starts above `top` stay where they are)."""
  t = np.arange(length)[:, None]
  c = np.asarray(starts, np.float64)[None] + increment * (t // every)
  return np.minimum(c, np.maximum(top, starts[None]))


def make_plan(
  latent: str, dim: int, episodes: int, length: int, with_schedule: bool, swept_dim: int = 0
) -> Plan:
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
