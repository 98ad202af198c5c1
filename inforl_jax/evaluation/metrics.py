"""Pure numpy metrics of how well a latent code controls behaviour (see `inforl_jax.evaluate`).

Conventions: `codes [N]` and `outcomes [N]` are one sample per episode; "per code" arrays are
`[C, n]` (C codes, n episodes each, codes in increasing order). Angles are in degrees.
Mutual information is in bits.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, stats


# --- correlation ------------------------------------------------------------------------
def spearman(x: np.ndarray, y: np.ndarray) -> float:
  """Spearman rank correlation of `x [N]` and `y [N]` (ties get average ranks).

  Defined as 0 when either variable is constant: no monotone relation can be read from it
  (scipy returns NaN there, which would poison averages and JSON).
  """
  x, y = np.asarray(x, np.float64).ravel(), np.asarray(y, np.float64).ravel()
  if x.size < 2 or np.ptp(x) == 0 or np.ptp(y) == 0:
    return 0.0
  rx, ry = stats.rankdata(x), stats.rankdata(y)
  return float(np.corrcoef(rx, ry)[0, 1])


# --- circular statistics ----------------------------------------------------------------
def wrap_deg(a: np.ndarray) -> np.ndarray:
  """Angles mapped to [-180, 180)."""
  return (np.asarray(a, np.float64) + 180.0) % 360.0 - 180.0


def circular_mean_deg(a: np.ndarray, axis: int = -1) -> np.ndarray:
  """Mean direction of angles `a` along `axis`, in [-180, 180]."""
  r = np.deg2rad(np.asarray(a, np.float64))
  return np.rad2deg(np.arctan2(np.sin(r).mean(axis), np.cos(r).mean(axis)))


def unwrap_directions(per_code: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  """Makes directions `[C, n]` (codes in increasing order) continuous along the code axis.

  The per-code circular means are unwrapped in code order (consecutive means differ by less
  than 180 deg), the whole curve is shifted by a multiple of 360 so that its average lies in
  [-180, 180), and every episode is shifted by a multiple of 360 to be nearest its code's mean.

  Returns:
    (episodes `[C, n]`, means `[C]`), both unwrapped, degrees.
  """
  per_code = np.asarray(per_code, np.float64)
  means = np.unwrap(circular_mean_deg(per_code, axis=1), period=360.0)
  means = means - 360.0 * np.floor((means.mean() + 180.0) / 360.0)
  eps = per_code + 360.0 * np.round((means[:, None] - per_code) / 360.0)
  return eps, means


def circular_coverage_deg(angles: np.ndarray) -> float:
  """360 minus the largest gap between neighbouring `angles` on the circle, degrees.

  The arc of the smallest sector holding every angle: ~360 (1 - 1/m) for m angles evenly
  spread around the circle, 0 when they all coincide.
  """
  a = np.sort(wrap_deg(np.asarray(angles).ravel()))
  if a.size < 2:
    return 0.0
  gaps = np.diff(np.concatenate([a, a[:1] + 360.0]))
  return float(360.0 - gaps.max())


def _cut_at_largest_gap(angles: np.ndarray) -> np.ndarray:
  """Angles as a linear variable in [0, 360), measured from the middle of their largest gap, so
  that binning them does not split the arc they occupy."""
  a = wrap_deg(np.asarray(angles).ravel())
  s = np.sort(a)
  if s.size < 2:
    return a - s.min() if s.size else a
  gaps = np.diff(np.concatenate([s, s[:1] + 360.0]))
  i = int(np.argmax(gaps))
  cut = s[i] + gaps[i] / 2.0
  return (a - cut) % 360.0


# --- mutual information -----------------------------------------------------------------
def rank_bins(x: np.ndarray, bins: int) -> np.ndarray:
  """Equal-frequency bin index `[N]` in [0, bins) from the ranks of `x` (ties share a bin, so a
  constant `x` lands in a single bin)."""
  x = np.asarray(x, np.float64).ravel()
  r = stats.rankdata(x)  # average ranks for ties
  return np.clip(np.floor((r - 0.5) * bins / x.size), 0, bins - 1).astype(np.int64)


def _entropy_bits(labels: np.ndarray) -> tuple[float, int]:
  _, counts = np.unique(labels, return_counts=True, axis=0)
  p = counts / counts.sum()
  return float(-(p * np.log2(p)).sum()), int(counts.size)


def discrete_mutual_information(a: np.ndarray, b: np.ndarray) -> dict:
  """Plug-in I(a; b) of two label arrays `[N]` (ints), in bits, with the Miller–Madow bias
  correction.

  Returns dict: `mi_bits` (plug-in; biased upwards by about (Ka-1)(Kb-1) / (2 N ln 2) when a and
  b are independent), `mi_bits_corrected` (Miller–Madow: each entropy gets (K-1) / (2 N ln 2)
  added, K = occupied cells; can be slightly negative), `entropy_code_bits` H(a),
  `entropy_outcome_bits` H(b).
  """
  a, b = np.asarray(a).ravel(), np.asarray(b).ravel()
  n = a.size
  ha, ka = _entropy_bits(a)
  hb, kb = _entropy_bits(b)
  hab, kab = _entropy_bits(np.stack([a, b], axis=1))
  mi = ha + hb - hab
  corr = (ka - 1 + kb - 1 - (kab - 1)) / (2.0 * n * math.log(2.0))
  return {
    "mi_bits": float(max(mi, 0.0)),
    "mi_bits_corrected": float(mi + corr),
    "entropy_code_bits": ha,
    "entropy_outcome_bits": hb,
  }


def mutual_information(
  code_labels: np.ndarray,
  outcome: np.ndarray,
  bins: int = 7,
  discrete_outcome: bool = False,
  circular: bool = False,
  permutations: int = 200,
  seed: int = 0,
) -> dict:
  """Binned estimate of I(code; outcome) in bits, with its chance level.

  Args:
    code_labels: `[N]` ints, the code of each episode already discretised (a category, or the
      code's bin: see `rank_bins`).
    outcome: `[N]` per-episode outcome. Continuous outcomes are cut into `bins` equal-frequency
      bins (rank based, so any monotone reparametrisation gives the same number); circular ones
      (degrees) are cut open at their largest gap first; `discrete_outcome` uses the values as
      labels.
    bins: outcome bins for continuous outcomes.
    permutations: shuffles of the code labels for the chance level: with few episodes per cell
      the plug-in estimate is biased upwards even for independent variables.
    seed: seed of the shuffles.

  Returns dict: `mi_bits`, `mi_bits_corrected`, `entropy_code_bits` (the maximum MI: reached
  when the outcome determines the code bin), `entropy_outcome_bits`, `mi_normalized`
  (mi_bits / entropy_code_bits, 1 = outcome determines the code), `null_mi_bits_mean` and
  `null_mi_bits_p95` (plug-in MI of shuffled codes), `mi_above_chance_bits`
  (mi_bits - null mean), `p_value` ((1 + #shuffles with MI >= mi_bits) / (1 + permutations)),
  `outcome_bins` (bins used, or number of distinct outcomes), `num_samples`.
  """
  code_labels = np.asarray(code_labels).ravel()
  outcome = np.asarray(outcome).ravel()
  if discrete_outcome:
    out_labels = np.unique(outcome, return_inverse=True)[1]
    nbins = int(out_labels.max() + 1) if out_labels.size else 0
  else:
    lin = _cut_at_largest_gap(outcome) if circular else outcome
    out_labels = rank_bins(lin, bins)
    nbins = bins
  res = discrete_mutual_information(code_labels, out_labels)
  rng = np.random.default_rng(seed)
  null = (
    np.array(
      [
        discrete_mutual_information(rng.permutation(code_labels), out_labels)["mi_bits"]
        for _ in range(permutations)
      ]
    )
    if permutations
    else np.zeros(1)
  )
  h = res["entropy_code_bits"]
  res.update(
    mi_normalized=float(res["mi_bits"] / h) if h > 0 else 0.0,
    null_mi_bits_mean=float(null.mean()),
    null_mi_bits_p95=float(np.quantile(null, 0.95)),
    mi_above_chance_bits=float(res["mi_bits"] - null.mean()),
    p_value=float((1 + np.sum(null >= res["mi_bits"] - 1e-12)) / (1 + permutations)),
    outcome_bins=nbins,
    num_samples=int(code_labels.size),
  )
  return res


# --- categorical codes ------------------------------------------------------------------
def confusion_matrix(
  code: np.ndarray, outcome: np.ndarray, num_codes: int, num_outcomes: int
) -> np.ndarray:
  """Counts `[num_codes, num_outcomes]`: row = code of the episode, column = its outcome class."""
  m = np.zeros((num_codes, num_outcomes), np.int64)
  np.add.at(m, (np.asarray(code, np.int64), np.asarray(outcome, np.int64)), 1)
  return m


def best_assignment_accuracy(confusion: np.ndarray) -> tuple[float, list[int]]:
  """Fraction of episodes on the diagonal after the best one-to-one relabelling of codes to
  outcome classes (Hungarian algorithm): 1 when every code reliably picks its own class,
  whatever the labels; 1/K on average for a code that is ignored with K balanced classes
  (max class frequency for a policy that always does the same thing).

  Returns:
    (accuracy, assignment): `assignment[code]` = the outcome class matched to that code (-1 when
    there are more codes than classes and the code got none).
  """
  confusion = np.asarray(confusion)
  total = confusion.sum()
  if total == 0:
    return 0.0, [-1] * confusion.shape[0]
  rows, cols = optimize.linear_sum_assignment(-confusion)
  assignment = [-1] * confusion.shape[0]
  for r, c in zip(rows, cols, strict=True):
    assignment[int(r)] = int(c)
  return float(confusion[rows, cols].sum() / total), assignment


# --- per-code summaries -----------------------------------------------------------------
def per_code_mean_std(per_code: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  """Mean and (population) standard deviation over episodes of `[C, n]` → two `[C]`."""
  per_code = np.asarray(per_code, np.float64)
  return per_code.mean(1), per_code.std(1)
