"""Interpretability evaluation: metric functions on hand-made data, the analysis on synthetic
episodes (a code-following and a code-ignoring policy), and the command end to end on tiny
randomly initialised policies (toy env and ant_direction)."""

import dataclasses
import json
import os
import subprocess
import sys

import jax
import numpy as np
import pytest

import envs_mjx
import inforl_jax
from envs_mjx import fetch
from inforl_jax import checkpoint, rundir
from inforl_jax import evaluate as cli
from inforl_jax.evaluation import analysis, figures, plan, run, video
from inforl_jax.evaluation import metrics as em
from inforl_jax.normalization import init_stats

from conftest import tiny_config

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY_NETS = dict(policy_hidden=(16,), value_hidden=(16,), posterior_hidden=(16,))
TOP_KEYS = (
  "schema",
  "run",
  "latent",
  "settings",
  "outcome",
  "codes",
  "in_prior",
  "per_code",
  "episodes",
  "summary",
  "confusion",
  "figures",
  "seconds",
  "env_info",
)
RUN_KEYS = ("run_dir", "run_name", "env", "posterior_weight", "iteration", "env_steps", "seed")
SETTINGS_KEYS = (
  "episodes_per_code",
  "deterministic",
  "episode_length",
  "seed",
  "dt",
  "mi_bins",
  "mi_permutations",
)
PER_CODE_KEYS = (
  "outcome_mean",
  "outcome_std",
  "return_mean",
  "return_std",
  "length_mean",
  "length_std",
  "posterior_accuracy_mean",
  "nonfinite_episodes",
)
SUMMARY_KEYS = (
  "return_mean",
  "length_mean",
  "posterior_accuracy",
  "nonfinite_episodes",
  "spearman",
  "spearman_code_means",
  "spread_mean",
  "mutual_information",
  "episodes_identical_per_code",
)
MI_KEYS = (
  "mi_bits",
  "mi_bits_corrected",
  "entropy_code_bits",
  "entropy_outcome_bits",
  "mi_normalized",
  "null_mi_bits_mean",
  "null_mi_bits_p95",
  "mi_above_chance_bits",
  "p_value",
  "outcome_bins",
  "num_samples",
  "code_bins",
)


# --- metric functions on hand-made data -------------------------------------------------
def test_spearman_monotone_constant_and_reversed():
  c = np.linspace(0, 1, 50)
  assert em.spearman(c, np.exp(3 * c)) == pytest.approx(1.0)
  assert em.spearman(c, -(c**3)) == pytest.approx(-1.0)
  assert em.spearman(c, np.full_like(c, 2.0)) == 0.0
  assert em.spearman(np.zeros(5), np.arange(5)) == 0.0


def test_mi_perfect_monotone_map_is_the_code_entropy_and_constant_map_is_zero():
  codes = np.repeat(np.linspace(0, 1, 21), 10)  # the sweep's grid on [0, 1], 10 episodes each
  labels = em.rank_bins(codes, 7)
  assert np.bincount(labels).tolist() == [30] * 7  # 3 grid values per bin
  perfect = em.mutual_information(labels, codes**3 + 5, bins=7, permutations=50)
  assert perfect["mi_bits"] == pytest.approx(np.log2(7))
  assert perfect["mi_bits"] == pytest.approx(perfect["entropy_code_bits"])
  assert perfect["mi_normalized"] == pytest.approx(1.0)
  assert perfect["p_value"] < 0.05
  const = em.mutual_information(labels, np.full(codes.size, 3.0), bins=7, permutations=50)
  assert const["mi_bits"] == pytest.approx(0.0, abs=1e-12)
  assert const["mi_normalized"] == pytest.approx(0.0, abs=1e-12)


def test_mi_of_independent_outcome_is_at_chance():
  rng = np.random.default_rng(1)
  codes = np.repeat(np.linspace(0, 1, 21), 10)
  res = em.mutual_information(em.rank_bins(codes, 7), rng.normal(size=codes.size), bins=7)
  assert res["mi_bits"] > 0.05  # the plug-in bias the chance level is there for
  assert abs(res["mi_above_chance_bits"]) < 0.1
  assert abs(res["mi_bits_corrected"]) < 0.1
  assert res["p_value"] > 0.05


def test_circular_mi_is_not_split_by_the_wrap():
  codes = np.linspace(0, 1, 70)
  angles = em.wrap_deg(150 + 60 * codes)  # a fan across the +-180 cut
  res = em.mutual_information(em.rank_bins(codes, 7), angles, bins=7, circular=True, permutations=0)
  assert res["mi_normalized"] == pytest.approx(1.0)


def test_unwrap_coverage_and_arc():
  c = np.linspace(0, 1, 21)
  true = 100 + 300 * c  # 300 deg fan, crossing +-180
  noise = np.random.default_rng(0).normal(0, 3, (21, 10))
  eps, means = em.unwrap_directions(em.wrap_deg(true[:, None] + noise))
  assert np.all(np.diff(means) > 0)
  assert np.ptp(means) == pytest.approx(300, abs=6)
  assert np.all(np.abs(eps - means[:, None]) < 20)  # episodes next to their code's mean
  assert em.circular_coverage_deg(em.wrap_deg(true)) == pytest.approx(300)
  assert em.circular_coverage_deg(np.full(5, 30.0)) == 0.0
  assert em.circular_coverage_deg(np.arange(0, 360, 90)) == pytest.approx(270)


def test_confusion_with_permuted_labels_has_best_assignment_accuracy_one():
  codes = np.repeat(np.arange(4), 25)
  perm = np.array([2, 0, 3, 1])
  m = em.confusion_matrix(codes, perm[codes], 4, 4)
  assert np.trace(m) == 0 and m.sum() == 100
  acc, assignment = em.best_assignment_accuracy(m)
  assert acc == 1.0 and assignment == perm.tolist()
  same_goal = em.confusion_matrix(codes, np.zeros_like(codes), 4, 4)
  assert em.best_assignment_accuracy(same_goal)[0] == pytest.approx(0.25)
  mi = em.mutual_information(codes, perm[codes], discrete_outcome=True, permutations=20)
  assert mi["mi_bits"] == pytest.approx(2.0)


def test_schedule_grows_every_50_steps_and_stops_at_1_25():
  s = plan.schedule_codes(np.array([-0.25, 1.0, 1.25]), 400)
  assert s[0].tolist() == [-0.25, 1.0, 1.25]
  assert s[49, 0] == pytest.approx(-0.25) and s[50, 0] == pytest.approx(-0.2)
  assert s[-1].tolist() == pytest.approx([0.1, 1.25, 1.25])
  assert (
    len(plan.SWEEP_CODES) == 31 and plan.SWEEP_CODES[0] == -0.25 and plan.SWEEP_CODES[-1] == 1.25
  )


# --- the analysis on synthetic episodes -------------------------------------------------
def _features(outcome, e, rng, **extra):
  return {
    "outcome": outcome,
    "return": rng.normal(100, 5, e),
    "length": np.full(e, 1000.0),
    "posterior_accuracy": np.full(e, 0.9),
    "nonfinite": np.zeros(e),
    **extra,
  }


def _res(numbers, p, outcome, env, lam=1.0):
  """An evaluation.json-like dict around `analyse`'s numbers, for the plotting functions."""
  return {
    "run": {"run_name": "synthetic", "env": env, "posterior_weight": lam, "iteration": 7},
    "settings": {"deterministic": True, "episodes_per_code": p.episodes, "episode_length": 1000},
    "latent": {"kind": p.latent},
    "outcome": dataclasses.asdict(outcome),
    "codes": p.code_values.tolist(),
    "env_info": {},
    **numbers,
  }


def test_direction_analysis_tells_a_code_following_policy_from_a_code_ignoring_one(tmp_path):
  """InfoRL-like: direction = 360 c (+ noise); lambda = 0-like: one direction whatever c."""
  outcome = envs_mjx.spec("ant_direction").outcome
  p = plan.make_plan("continuous", 1, 10, 100, with_schedule=False)
  rng = np.random.default_rng(0)
  c = np.repeat(p.code_values, 10)
  follow = analysis.analyse(
    _features(em.wrap_deg(-90 + 330 * c + rng.normal(0, 5, c.size)), c.size, rng), p, outcome
  )
  s = follow["summary"]
  assert s["spearman"] > 0.95 and s["spearman_code_means"] > 0.99
  assert s["span"] == pytest.approx(330, abs=10) and s["coverage_deg"] == pytest.approx(330, abs=10)
  assert s["spread_mean"] == pytest.approx(5, abs=1.5)
  assert (
    s["mutual_information"]["mi_normalized"] > 0.8 and s["mutual_information"]["p_value"] < 0.01
  )
  ignore = analysis.analyse(
    _features(em.wrap_deg(40 + rng.normal(0, 20, c.size)), c.size, rng), p, outcome
  )
  s0 = ignore["summary"]
  assert abs(s0["spearman"]) < 0.2 and s0["span"] < 40
  assert abs(s0["mutual_information"]["mi_above_chance_bits"]) < 0.1
  assert s0["mutual_information"]["p_value"] > 0.05
  assert set(PER_CODE_KEYS) <= set(follow["per_code"]) and set(SUMMARY_KEYS) <= set(s)
  figs = figures.make_figures(_res(follow, p, outcome, "ant_direction"), str(tmp_path))
  assert figs == ["direction_vs_code.png", "return_and_length_vs_code.png"]


def test_goal_analysis_and_confusion_figure(tmp_path):
  """Fetch-like: code k ends at goal perm[k] (80%) or a random goal; success 1 at the goal."""
  outcome = envs_mjx.spec("fetch_reach_4goal").outcome
  p = plan.make_plan("categorical", 4, 50, 50, with_schedule=False)
  rng = np.random.default_rng(0)
  k = np.repeat(np.arange(4), 50)
  goal = np.where(
    rng.uniform(size=k.size) < 0.8, np.array([3, 1, 0, 2])[k], rng.integers(0, 4, k.size)
  ).astype(float)
  goals = fetch.goal_layout(4)
  ends = goals[goal.astype(int)] + rng.normal(0, 0.01, (k.size, 3))
  ends_xyz = dict(zip(("end_x", "end_y", "end_z"), ends.T, strict=True))
  a = analysis.analyse(
    _features(goal, k.size, rng, success=np.ones(k.size), final_distance=np.zeros(k.size)),
    p,
    outcome,
    num_classes=4,
  )
  s = a["summary"]
  assert s["assignment"] == [3, 1, 0, 2] and s["assignment_accuracy"] > 0.7
  assert s["spearman"] is None and s["success_rate"] == 1.0
  assert np.asarray(a["confusion"]["matrix"]).sum() == 200
  assert s["mutual_information"]["entropy_code_bits"] == pytest.approx(2.0)
  figs = figures.make_figures(_res(a, p, outcome, "fetch_reach_4goal"), str(tmp_path))
  assert figs == ["confusion_matrix.png", "return_and_length_vs_code.png"]
  assert all(os.path.getsize(tmp_path / f) > 10_000 for f in figs)
  # with the grip position at the end of every episode: each code's mean end, and a figure
  b = analysis.analyse(
    _features(
      goal, k.size, rng, success=np.ones(k.size), final_distance=np.zeros(k.size), **ends_xyz
    ),
    p,
    outcome,
    num_classes=4,
  )
  np.testing.assert_allclose(b["per_code"]["end_position_mean"], ends.reshape(4, 50, 3).mean(1))
  res = _res(b, p, outcome, "fetch_reach_4goal")
  res["env_info"]["goals"] = goals.tolist()
  figs = figures.make_figures(res, str(tmp_path))
  assert figs == ["confusion_matrix.png", "end_positions.png", "return_and_length_vs_code.png"]
  assert os.path.getsize(tmp_path / "end_positions.png") > 10_000


def test_video_without_gl_prints_one_message_and_skips(tmp_path, monkeypatch, capsys):
  import mujoco

  model = mujoco.MjModel.from_xml_string(
    "<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>"
  )
  env = type("E", (), {"sys": type("S", (), {"mj_model": model})()})()
  monkeypatch.setattr(video, "GL_BACKENDS", ("no_such_gl",))
  monkeypatch.delenv("MUJOCO_GL", raising=False)
  q = np.zeros((3, 1, model.nq))
  res = video.render_videos(env, q[0], q, np.array([3]), ["c=0.00"], str(tmp_path), 0.05, "metric")
  assert res["status"].startswith("skipped") and res["files"] == []
  assert "video skipped" in capsys.readouterr().out
  assert not [f for f in os.listdir(tmp_path) if f.endswith(".gif")]


# --- end to end -------------------------------------------------------------------------
def _check_json(res, out_dir, figures):
  on_disk = json.loads((out_dir / "evaluation.json").read_text())
  assert on_disk["summary"] == res["summary"]
  for keys, d in (
    (TOP_KEYS, on_disk),
    (RUN_KEYS, on_disk["run"]),
    (SETTINGS_KEYS, on_disk["settings"]),
    (PER_CODE_KEYS, on_disk["per_code"]),
    (SUMMARY_KEYS, on_disk["summary"]),
    (MI_KEYS, on_disk["summary"]["mutual_information"]),
  ):
    missing = set(keys) - set(d)
    assert not missing, missing
  for k in PER_CODE_KEYS:
    assert len(on_disk["per_code"][k]) == len(on_disk["codes"])
  assert on_disk["figures"] == figures
  for f in figures:
    assert (out_dir / f).stat().st_size > 10_000, f
  return on_disk


def test_toy_env_after_train_continuous_and_categorical(tmp_path):
  """The generic path, on runs written by `inforl_jax.train`: library call and CLI `main`."""
  cfg = tiny_config(
    "toy_point",
    4,
    1,
    2,
    epochs=1,
    iterations=1,
    episode_length=20,
    log_every=1,
    checkpoint_every=1,
    out=str(tmp_path),
    run_name="cont",
    **TINY_NETS,
  )
  inforl_jax.train(cfg, quiet=True, evaluate=False)
  res = run.evaluate_run(str(tmp_path / "cont"), episodes=3, quiet=True)
  d = _check_json(
    res, tmp_path / "cont" / "eval", ["outcome_vs_code.png", "return_and_length_vs_code.png"]
  )
  assert d["codes"] == plan.SWEEP_CODES.tolist() and sum(d["in_prior"]) == 21
  assert d["outcome"]["metric"] == "position" and d["settings"]["episodes_per_code"] == 3
  assert d["run"]["iteration"] == 1 and d["training_final"]["iteration"] == 1
  assert np.asarray(d["episodes"]["outcome"]).shape == (31, 3)

  inforl_jax.train(
    cfg.replace(run_name="cat", latent="categorical", latent_dim=2), quiet=True, evaluate=False
  )
  out = tmp_path / "cat_eval"
  assert (
    cli.main(
      [
        str(tmp_path / "cat"),
        "--episodes",
        "4",
        "--stochastic",
        "--seed",
        "3",
        "--out",
        str(out),
        "--quiet",
      ]
    )
    == 0
  )
  d = _check_json(
    json.loads((out / "evaluation.json").read_text()),
    out,
    ["confusion_matrix.png", "outcome_vs_code.png", "return_and_length_vs_code.png"],
  )
  assert d["settings"]["deterministic"] is False and d["settings"]["seed"] == 3
  assert np.asarray(d["confusion"]["matrix"]).sum() == 8
  assert 0.5 <= d["summary"]["assignment_accuracy"] <= 1.0
  assert cli.main([str(tmp_path / "nothing")]) == 2


def _write_run_dir(path, config):
  """A run directory as `train` writes it (config.json + checkpoint), from freshly initialised
  networks: compiling the training program for an MJX env costs ~100 s on this CPU and the
  evaluation does not need it; the env batch is not part of a checkpoint, so it is left out."""
  learner = inforl_jax.make_learner(config)
  params, post_params = learner.networks.init(jax.random.PRNGKey(0))
  ts = inforl_jax.LearnerState(
    params=params,
    posterior_params=post_params,
    opt_state=learner.optimizer.init(params),
    posterior_opt_state=learner.optimizer.init(post_params),
    obs_stats=init_stats(learner.env.obs_size),
    env_state=None,
    iteration=jax.numpy.zeros((), jax.numpy.int32),
  )
  rundir.write_config(path, learner.config)
  mngr = checkpoint.manager(rundir.checkpoints(path))
  checkpoint.save(mngr, ts)
  mngr.close()


def test_ant_direction_command_end_to_end(tmp_path):
  run = tmp_path / "ant"
  _write_run_dir(
    str(run),
    inforl_jax.Config(
      env="ant_direction", num_envs=2, batch_size=2, num_minibatches=1, total_steps=10, **TINY_NETS
    ),
  )
  p = subprocess.run(
    [
      sys.executable,
      "-m",
      "inforl_jax.evaluate",
      str(run),
      "--episodes",
      "2",
      "--episode-length",
      "20",
      "--video",
      "--video-codes",
      "0,1",
    ],
    cwd=ROOT,
    capture_output=True,
    text=True,
    timeout=900,
  )
  assert p.returncode == 0, p.stderr[-3000:]
  assert "ant_direction: return" in p.stdout
  out = run / "eval"
  d = _check_json(
    json.loads((out / "evaluation.json").read_text()),
    out,
    [
      "direction_vs_code.png",
      "trajectories_fixed.png",
      "trajectories_schedule.png",
      "return_and_length_vs_code.png",
    ],
  )
  assert d["outcome"]["kind"] == "direction" and d["outcome"]["unit"] == "deg"
  assert {"span", "coverage_deg"} <= set(d["summary"])
  assert d["settings"]["episode_length"] == 20 and d["settings"]["episodes_per_code"] == 2
  tr = d["trajectories"]
  assert len(tr["fixed"]["x"]) == 31 and len(tr["schedule"]["x"]) == 31
  for i, n in enumerate(np.asarray(d["episodes"]["length"])[:, 0]):
    assert len(tr["fixed"]["x"][i]) == n + 1  # start point + one per alive step
  assert np.all(np.abs(np.asarray(d["episodes"]["outcome_wrapped"])) <= 180)
  if d["video"]["status"] == "ok":
    assert d["video"]["files"] == ["video_c_0p00.gif", "video_c_1p00.gif"]
    assert all((out / f).stat().st_size > 1000 for f in d["video"]["files"])
  else:
    assert d["video"]["status"].startswith("skipped") and "video skipped" in p.stdout
