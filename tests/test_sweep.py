"""`inforl_jax.sweep`: one vmapped program over seeds x lambda, rows equal separate runs."""

import csv
import json

import jax
import numpy as np
import pytest

import inforl_jax
from inforl_jax.config import ConfigError
from inforl_jax.sweep import grid_points

from conftest import toy_config

# sweep row key -> the same number in a run's metrics row
ROW_KEYS = {
  "episode_return": "episode_return",
  "posterior_loss": "posterior_loss",
  "posterior_accuracy": "posterior_accuracy_rollout",
}


def _close(a, b, tol=1e-4):
  return all(
    np.allclose(x, y, rtol=tol, atol=tol, equal_nan=True)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)
  )


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
  out = tmp_path_factory.mktemp("sweep")
  rows = inforl_jax.sweep(
    toy_config(), seeds=[0, 1], posterior_weight=[0.0, 1.0], out=str(out), name="g", quiet=True
  )
  return out / "g", rows


def test_sweep_returns_a_row_per_point_and_writes_the_table(grid):
  sweep_dir, rows = grid
  assert [(r["seed"], r["posterior_weight"]) for r in rows] == [
    (0, 0.0),
    (0, 1.0),
    (1, 0.0),
    (1, 1.0),
  ]
  assert all(r["group_size"] == 4 and r["steps_per_second"] > 0 for r in rows)
  with open(sweep_dir / "sweep.csv") as f:
    table = list(csv.DictReader(f))
  assert len(table) == 4 and float(table[1]["posterior_weight"]) == 1.0
  assert json.loads((sweep_dir / "sweep.json").read_text())["varying"] == [
    "seed",
    "posterior_weight",
  ]
  assert (sweep_dir / "sweep.png").stat().st_size > 1000
  for r in rows:  # every point is an ordinary run directory
    cfg = json.loads(open(f"{r['run_dir']}/config.json").read())
    assert (cfg["seed"], cfg["posterior_weight"]) == (r["seed"], r["posterior_weight"])
    assert len(open(f"{r['run_dir']}/metrics.jsonl").readlines()) == 3


def test_lambda_zero_rows_equal_separate_plain_runs(grid, tmp_path):
  _, rows = grid
  for r in rows[0::2]:
    assert r["posterior_weight"] == 0.0
    cfg = toy_config(
      seed=r["seed"], posterior_weight=0.0, out=str(tmp_path), run_name=f"plain{r['seed']}"
    )
    plain = inforl_jax.train(cfg, quiet=True, evaluate=False)
    for k, m in ROW_KEYS.items():
      assert np.isclose(r[k], plain["final"][m], rtol=1e-4, atol=1e-5), k
    _, ts_sweep = inforl_jax.load(r["run_dir"])
    _, ts_plain = inforl_jax.load(plain["run_dir"])
    assert _close(ts_sweep.params, ts_plain.params)
    assert _close(ts_sweep.posterior_params, ts_plain.posterior_params)
  # and lambda actually reaches each point: the lambda=1 rows differ from their lambda=0 twin
  assert not np.isclose(rows[0]["posterior_loss"], rows[1]["posterior_loss"], rtol=1e-6)


def test_groups_that_do_not_fit_at_once_give_the_same_rows(grid, tmp_path):
  _, rows = grid
  chunked = inforl_jax.sweep(
    toy_config(),
    seeds=[0, 1],
    posterior_weight=[0.0, 1.0],
    out=str(tmp_path),
    name="c",
    max_parallel=3,
    quiet=True,
  )
  assert [r["group_size"] for r in chunked] == [3, 3, 3, 1]  # the last group is padded
  for a, b in zip(rows, chunked, strict=True):
    for k in ROW_KEYS:
      assert np.isclose(a[k], b[k], rtol=1e-4, atol=1e-5), k


def test_bad_grids_are_refused_before_anything_is_written(tmp_path):
  with pytest.raises(ConfigError, match="cannot sweep"):
    grid_points(toy_config(), [0], num_envs=[4, 8])
  with pytest.raises(ConfigError, match="empty"):
    grid_points(toy_config(), [])
  with pytest.raises(ConfigError, match="repeated"):
    inforl_jax.sweep(toy_config(), seeds=[0, 0], out=str(tmp_path), name="r", quiet=True)
  with pytest.raises(ConfigError, match="posterior_weight"):
    inforl_jax.sweep(toy_config(), posterior_weight=[-1.0], out=str(tmp_path), name="n")
  assert list(tmp_path.iterdir()) == []


def test_sweep_command_line(tmp_path, capsys):
  from inforl_jax.sweep import main

  flags = (
    "--env toy_point --num-envs 16 --batch-size 16 --num-minibatches 2 --unroll-length 4 "
    "--total-steps 128 --policy-hidden 16 --value-hidden 16 --posterior-hidden 16"
  )
  args = flags.split() + ["--out", str(tmp_path)]
  assert main(args + ["--seeds", "0", "--posterior-weights", "0", "2", "--name", "cli"]) == 0
  out = capsys.readouterr().out
  assert "2 points (seed, posterior_weight)" in out and (tmp_path / "cli" / "sweep.csv").exists()
  assert "16 envs, 128 steps, lambda 0, 2, on" in out  # the sweep's lambdas, not the recipe's
  assert any(ln.startswith("group 1/1 | it") and "| ETA " in ln for ln in out.splitlines())
  # the closing table names every swept field, so that each row says which point it is
  (header,) = [ln.split() for ln in out.splitlines() if ln.split()[:1] == ["seed"]]
  assert header[:5] == [
    "seed",
    "posterior_weight",
    "learning_rate",
    "posterior_learning_rate",
    "entropy_cost",
  ]
  assert main(args + ["--seeds", "0", "0", "--name", "dup"]) == 2
  assert "repeated points" in capsys.readouterr().err
  assert main(["--env", "bogus", "--out", str(tmp_path)]) == 2


def test_distributed_start_is_asked_for_only_by_the_environment():
  from inforl_jax.parallel import distributed_requested

  assert not distributed_requested({})
  assert not distributed_requested({"SLURM_NTASKS": "1"})
  assert distributed_requested({"SLURM_NTASKS": "4"})
  assert distributed_requested({"JAX_COORDINATOR_ADDRESS": "host0:1234"})
  assert distributed_requested({"OMPI_COMM_WORLD_SIZE": "2"})


def test_resumed_sweep_equals_its_points_resumed_one_by_one(grid, tmp_path, capsys):
  import shutil

  from inforl_jax.checkpoint import CheckpointError
  from inforl_jax.sweep import main, resume_sweep

  sweep_dir, rows = grid
  more = toy_config().total_steps * 5 // 3  # 3 -> 5 iterations
  together = tmp_path / "together"
  shutil.copytree(sweep_dir, together)
  resumed = resume_sweep(str(together), total_steps=more, quiet=True)
  assert [(r["seed"], r["posterior_weight"], r["group_size"]) for r in resumed] == [
    (r["seed"], r["posterior_weight"], 4) for r in rows
  ]
  assert all(r["env_steps"] == more for r in resumed)
  # The first and last points differ in both seed and lambda; each resumed alone compiles anew.
  for r in (resumed[0], resumed[-1]):
    alone = tmp_path / ("alone_" + r["run_dir"].rsplit("/", 1)[-1])
    shutil.copytree(sweep_dir / r["run_dir"].rsplit("/", 1)[-1], alone)
    s = inforl_jax.train(resume=str(alone), quiet=True, evaluate=False, total_steps=more)
    for k, m in ROW_KEYS.items():
      assert np.isclose(r[k], s["final"][m], rtol=1e-4, atol=1e-5, equal_nan=True), k
    assert _close(inforl_jax.load(r["run_dir"])[1].params, inforl_jax.load(str(alone))[1].params)
  assert len(json.loads((together / "sweep.json").read_text())["rows"]) == 4

  # Points at different iterations, and only config flags that the saved sweep fixes, are refused
  # before anything is written.
  (together / "s0-pw0" / "checkpoints" / "5").rename(together / "s0-pw0" / "checkpoints" / "x")
  before = (together / "s0-pw0" / "metrics.jsonl").read_text()
  with pytest.raises(ConfigError, match="different iterations"):
    resume_sweep(str(together), total_steps=more * 2, quiet=True)
  assert (together / "s0-pw0" / "metrics.jsonl").read_text() == before
  shutil.rmtree(together / "s1-pw0" / "checkpoints")
  with pytest.raises(CheckpointError, match="s1-pw0: no checkpoint"):
    resume_sweep(str(together), quiet=True)
  assert main(["--resume", str(together), "--num-envs", "8"]) == 2
  assert "only --total-steps may change (got --num-envs)" in capsys.readouterr().err
  assert main(["--resume", str(tmp_path / "missing")]) == 2
  assert "no such directory" in capsys.readouterr().err


def test_warm_started_sweep_point_equals_the_warm_started_run(tmp_path):
  src = toy_config(out=str(tmp_path), run_name="src", total_steps=16 * 2 * 4, eval_episodes=-1)
  inforl_jax.train(src, quiet=True)
  warm = toy_config(out=str(tmp_path), init_from=str(tmp_path / "src"), eval_episodes=-1)
  rows = inforl_jax.sweep(
    warm, seeds=[0], posterior_weight=[0.0, 2.0], out=str(tmp_path), name="w", quiet=True
  )
  sep = inforl_jax.train(warm.replace(posterior_weight=2.0, run_name="sep"), quiet=True)
  _, ts_sweep = inforl_jax.load(rows[1]["run_dir"])
  _, ts_sep = inforl_jax.load(sep["run_dir"])
  assert _close(ts_sweep.params, ts_sep.params)
  assert _close(ts_sweep.obs_stats, ts_sep.obs_stats)
  _, ts_src = inforl_jax.load(str(tmp_path / "src"))
  # the source's statistics carried on (a fresh start would have counted this run's only)
  assert float(ts_sweep.obs_stats.count) > float(ts_src.obs_stats.count)
  assert np.isclose(float(ts_sweep.obs_stats.count), float(ts_src.obs_stats.count) * 4, rtol=0.01)


def test_a_sweep_resumed_at_its_end_evaluates_without_training(grid, tmp_path, monkeypatch):
  import importlib
  import shutil

  from inforl_jax import evaluation

  sweep_mod = importlib.import_module("inforl_jax.sweep")  # the package's `sweep` is the function

  sweep_dir, rows = grid
  done = tmp_path / "done"
  shutil.copytree(sweep_dir, done)
  logged = {d.name: (d / "metrics.jsonl").read_text() for d in done.iterdir() if d.is_dir()}
  # Nothing is left to train, so the training program is never built.
  monkeypatch.setattr(sweep_mod, "_train_points", lambda *a, **k: pytest.fail("trained"))
  resumed = sweep_mod.resume_sweep(str(done), evaluate=True, quiet=True)
  assert [(r["seed"], r["posterior_weight"]) for r in resumed] == [
    (r["seed"], r["posterior_weight"]) for r in rows
  ]
  for r, r0 in zip(resumed, rows, strict=True):
    assert r["env_steps"] == r0["env_steps"]
    assert np.isclose(r["episode_return"], r0["episode_return"], rtol=1e-6)
  for r in resumed[:2]:  # lambda 0 and 1: the same numbers as evaluating the run on its own
    cfg = inforl_jax.load(r["run_dir"])[0].config
    alone = evaluation.evaluate_run(
      r["run_dir"], quiet=True, out=str(tmp_path / "alone"), episodes=cfg.eval_episodes or None
    )
    assert r["evaluation"] == {
      k: v for k, v in alone["summary"].items() if isinstance(v, int | float)
    }
  assert {d.name: (d / "metrics.jsonl").read_text() for d in done.iterdir() if d.is_dir()} == logged
  assert len(json.loads((done / "sweep.json").read_text())["rows"]) == 4
