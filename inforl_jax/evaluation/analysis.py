"""The numbers of `evaluation.json` from per-episode features (pure numpy): per-code means,
Spearman, span and coverage, mutual information against chance, the confusion matrix and its
best assignment. What each number means: `inforl_jax/evaluation/__init__.py`."""

from __future__ import annotations

import numpy as np

from envs_mjx import Outcome
from inforl_jax.evaluation import metrics as em
from inforl_jax.evaluation.plan import Plan

MI_BINS = 7
MI_PERMUTATIONS = 200


def _stats(per_code: np.ndarray) -> tuple[list, list]:
  mean, std = em.per_code_mean_std(per_code)
  return mean.tolist(), std.tolist()


def analyse(
  features: dict,
  plan: Plan,
  outcome: Outcome,
  num_classes: int = 0,
  mi_bins: int = MI_BINS,
  permutations: int = MI_PERMUTATIONS,
  seed: int = 0,
) -> dict:
  """The numbers of `evaluation.json` (`per_code`, `episodes`, `summary`, `confusion`) from
  per-episode features `[E]` (fixed-code episodes first, code-major, as `Plan` orders them).
  `num_classes`: discrete outcomes' classes (goals; 0 = those seen)."""
  c, n = len(plan.code_values), plan.episodes
  per = {k: np.asarray(v[: plan.num_fixed], np.float64).reshape(c, n) for k, v in features.items()}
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
  for k in ("distance", "end_x", "end_y", "end_z", "final_distance", "success"):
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
      em.mutual_information(
        labels, per["outcome"][inp], mi_bins, outcome.discrete, outcome.circular, permutations, seed
      ),
      code_bins=mi_bins,
    )
    if outcome.discrete:
      k = max(num_classes, int(out.max()) + 1)
      dist = np.stack([(out == g).mean(1) for g in range(k)], 1)
      res_per["outcome_distribution"] = dist.tolist()
  else:
    summary["spearman"] = summary["spearman_code_means"] = None  # categories are unordered
    summary["spread_mean"] = float(std.mean())
    if outcome.discrete:
      k = max(num_classes, int(out.max()) + 1)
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
    summary["mutual_information"] = dict(
      em.mutual_information(
        code_idx.ravel(),
        per["outcome"].ravel(),
        mi_bins,
        outcome.discrete,
        outcome.circular,
        permutations,
        seed,
      ),
      code_bins=c,
    )
    confusion = {"matrix": m.tolist(), "rows": "code (category index)", "columns": cols}
    res_per["outcome_distribution"] = (m / np.maximum(m.sum(1, keepdims=True), 1)).tolist()
  if "end_z" in per:
    ends = np.stack([per["end_x"], per["end_y"], per["end_z"]], -1)
    res_per["end_position_mean"] = ends.mean(1).tolist()
  if "success" in per:
    res_per["success_rate"] = per["success"].mean(1).tolist()
    summary["success_rate"] = float(per["success"][inp].mean())
  identical = bool(
    np.all(np.ptp(per["outcome"], axis=1) == 0) and np.all(np.ptp(per["return"], 1) == 0)
  )
  summary["episodes_identical_per_code"] = identical and n > 1
  return {"per_code": res_per, "episodes": episodes, "summary": summary, "confusion": confusion}
