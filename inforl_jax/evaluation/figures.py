"""The evaluation's figures (paper figs. 3-6), drawn from an `evaluation.json` dict."""

from __future__ import annotations

import os

import numpy as np

from inforl_jax.evaluation.plan import SCHEDULE_EVERY, SCHEDULE_INCREMENT, SCHEDULE_TOP, SWEEP_CODES


def _figure(*size):
  # The object API (no pyplot): no global backend or figure state, safe inside other programs.
  from matplotlib.figure import Figure

  return Figure(figsize=size, dpi=110, layout="constrained")


def _title(res: dict, what: str, episodes: str | None = None) -> str:
  r, s = res["run"], res["settings"]
  mode = "deterministic" if s["deterministic"] else "stochastic"
  episodes = episodes or f"{s['episodes_per_code']} {mode} episodes per code"
  # three short lines: long run names must not push the title past the figure's edge
  name = r["run_name"]
  return (
    f"{r['env']} — {what}\nrun {name}\n(λ = {r['posterior_weight']:g}, "
    f"iteration {r['iteration']}, {episodes})"
  )


def _mi_line(summary: dict) -> str:
  mi = summary["mutual_information"]
  return (
    f"I(code; outcome) = {mi['mi_bits']:.2f} / {mi['entropy_code_bits']:.2f} bits, "
    f"chance {mi['null_mi_bits_mean']:.2f}, p = {mi['p_value']:.3g}"
  )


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
  mean, std = (
    np.asarray(res["per_code"]["outcome_mean"]),
    np.asarray(res["per_code"]["outcome_std"]),
  )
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
    ax.errorbar(
      plan_codes,
      mean,
      yerr=std,
      color="tab:red",
      marker="o",
      ms=3.5,
      capsize=2.5,
      lw=1.2,
      label="per-code mean ± std",
    )
    ax.set_xlabel("code c")
    lines = [
      f"Spearman ρ (c ∈ [0, 1]) = {s['spearman']:.2f}",
      f"span over c ∈ [0, 1] = {s['span']:.3g} {o['unit']}".rstrip(),
    ]
    if "coverage_deg" in s:
      lines.append(f"circular coverage = {s['coverage_deg']:.0f} deg")
  else:
    k = len(plan_codes)
    rng = np.random.default_rng(0)
    x = np.repeat(np.arange(k)[:, None], ep.shape[1], 1) + rng.uniform(-0.15, 0.15, ep.shape)
    ax.scatter(x.ravel(), ep.ravel(), s=9, color="tab:blue", alpha=0.35, lw=0, label="episodes")
    ax.errorbar(
      np.arange(k),
      mean,
      yerr=std,
      color="tab:red",
      marker="o",
      ls="none",
      capsize=4,
      label="per-code mean ± std",
    )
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
  ylabel = {
    "direction": "movement direction (deg from +x, unwrapped)",
    "speed": "forward speed (m/s)",
  }.get(o["kind"], f"{o['name']}{unit}")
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
      lc.set_array(np.asarray(tr["code"][i])[: len(segs)])
      ax.add_collection(lc)
    else:
      ax.plot(x, y, color=cmap(norm(tr["codes"][i])), lw=1.2)
    ax.plot(
      x[-1:],
      y[-1:],
      "o",
      ms=3,
      color=cmap(norm(tr["codes"][i] if not schedule else tr["code"][i][-1])),
    )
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
    what = (
      f"trajectories, code from each start value, +{SCHEDULE_INCREMENT:g} every "
      f"{SCHEDULE_EVERY} steps up to {SCHEDULE_TOP:g}"
    )
    mode = "deterministic" if res["settings"]["deterministic"] else "stochastic"
    title = _title(res, what, f"1 {mode} episode per start")
  else:
    cb.set_label("code c (fixed for the episode)")
    st = res["settings"]
    mode = "deterministic" if st["deterministic"] else "stochastic"
    title = _title(
      res,
      "trajectories with a fixed code",
      f"1 episode drawn per code, the first of its {st['episodes_per_code']} {mode} episodes",
    )
  ax.set_title(title, fontsize=9)
  return _save(fig, out_dir, "trajectories_schedule.png" if schedule else "trajectories_fixed.png")


def plot_confusion(res: dict, out_dir: str) -> str:
  """Paper fig. 6: code x outcome class counts, with the best-assignment accuracy. The columns
  are in the best assignment's order (code k's matched class in column k), so a policy whose
  codes each reach their own goal draws a diagonal whatever its codes are called."""
  s = res["summary"]
  m = np.asarray(res["confusion"]["matrix"])
  assigned = list(s.get("assignment") or range(m.shape[1]))
  cols = assigned + [j for j in range(m.shape[1]) if j not in assigned]
  m = m[:, cols]
  fig = _figure(max(6.0, 2.2 + 1.1 * m.shape[1]), max(4.8, 2.4 + 0.95 * m.shape[0]))
  ax = fig.add_subplot()
  frac = m / np.maximum(m.sum(1, keepdims=True), 1)
  im = ax.imshow(frac, cmap="Blues", vmin=0, vmax=1)
  for i in range(m.shape[0]):
    for j in range(m.shape[1]):
      ax.text(
        j,
        i,
        str(m[i, j]),
        ha="center",
        va="center",
        fontsize=10,
        color="white" if frac[i, j] > 0.6 else "black",
      )
  ax.set_xticks(range(m.shape[1]), [str(j) for j in cols])
  ax.set_yticks(range(m.shape[0]))
  goal = res["outcome"]["kind"] == "goal"
  ax.set_xlabel(
    (
      "goal nearest the gripper at episode end"
      if goal
      else f"quantile class of {res['outcome']['name']}"
    )
    + ", in the best assignment's order"
  )
  ax.set_ylabel("code (category)")
  cb = fig.colorbar(im, ax=ax, shrink=0.8)
  cb.set_label("fraction of the code's episodes")
  extra = f", success {s['success_rate']:.2f}" if "success_rate" in s else ""
  ax.set_title(
    _title(res, "confusion matrix")
    + f"\nbest-assignment accuracy {s['assignment_accuracy']:.2f}{extra}",
    fontsize=9,
  )
  return _save(fig, out_dir, "confusion_matrix.png")


def plot_end_positions(res: dict, out_dir: str) -> str:
  """Fetch: where every episode's gripper ends, coloured by code, seen from above (x, y) and
  from the front (y, z), with the goals and their 5 cm success radius: what each code does."""
  from matplotlib.patches import Circle

  ep, goals = res["episodes"], np.asarray(res["env_info"]["goals"])
  ends = np.stack([np.asarray(ep[k]) for k in ("end_x", "end_y", "end_z")], -1)  # [K, n, 3]
  fig = _figure(10.0, 5.0)
  for i, (a, b) in enumerate([(0, 1), (1, 2)]):
    ax = fig.add_subplot(1, 2, i + 1)
    for g, goal in enumerate(goals):
      ax.add_patch(Circle((goal[a], goal[b]), 0.05, fill=False, ls="--", color="0.5"))
      # hollow and on top, so that episodes ending on the goal stay visible under it
      ax.plot(goal[a], goal[b], "k*", ms=12, mfc="none", zorder=4)
      ax.annotate(f"goal {g}", (goal[a], goal[b]), xytext=(6, 6), textcoords="offset points")
    for k, code in enumerate(res["codes"]):
      ax.scatter(
        ends[k, :, a], ends[k, :, b], s=12, alpha=0.6, color=f"C{k}", label=f"code {code}", zorder=3
      )
    ax.set_xlabel(f"grip {'xyz'[a]} (m)")
    ax.set_ylabel(f"grip {'xyz'[b]} (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("from above" if i == 0 else "from the front", fontsize=9)
  ax.legend(fontsize=8, loc="best")
  fig.suptitle(_title(res, "where each episode ends"), fontsize=10)
  return _save(fig, out_dir, "end_positions.png")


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
      ax.axhline(
        res["settings"]["episode_length"], color="0.4", ls="--", lw=1, label="episode limit"
      )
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
  per code, outcome per code when the outcome is not a goal, and where episodes end when the
  env reports the grip position (Fetch).
  """
  figs = []
  categorical = res["latent"]["kind"] == "categorical"
  if categorical:
    figs.append(plot_confusion(res, out_dir))
  if not (categorical and res["outcome"]["kind"] == "goal"):
    figs.append(plot_outcome_vs_code(res, out_dir))
  if "end_z" in res["episodes"] and "goals" in res.get("env_info", {}):
    figs.append(plot_end_positions(res, out_dir))
  if "trajectories" in res:
    figs.append(plot_trajectories(res, out_dir, schedule=False))
    figs.append(plot_trajectories(res, out_dir, schedule=True))
  figs.append(plot_return_and_length(res, out_dir))
  return figs
