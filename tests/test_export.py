"""Exported run directories: small params-only checkpoints that load and evaluate but refuse
to resume."""

import json

import jax
import numpy as np
import pytest

import inforl_jax
from inforl_jax import checkpoint
from inforl_jax.config import ConfigError
from inforl_jax.export import export_run

from conftest import toy_config


@pytest.fixture(scope="module")
def toy_run(tmp_path_factory):
  """A trained toy run (continuous code), shared by the tests that only read it."""
  out = tmp_path_factory.mktemp("toy")
  return inforl_jax.train(toy_config(out=str(out), run_name="src"), quiet=True, evaluate=False)[
    "run_dir"
  ]


def test_export_keeps_the_networks_and_refuses_resume(toy_run, tmp_path):
  src = toy_run
  dst = export_run(src, str(tmp_path / "dst"))
  _, full = inforl_jax.load(src)
  _, lean = inforl_jax.load(dst)
  for a, b in (
    (full.params, lean.params),
    (full.posterior_params, lean.posterior_params),
    (full.obs_stats, lean.obs_stats),
  ):
    assert all(
      np.array_equal(x, y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)
    )
  assert int(lean.iteration) == int(full.iteration)
  assert checkpoint.is_params_only(f"{dst}/checkpoints")
  with pytest.raises(checkpoint.CheckpointError, match="resume the original run"):
    inforl_jax.train(resume=dst, quiet=True)
  with pytest.raises(ConfigError, match="already holds a run"):
    export_run(src, dst)
  with pytest.raises(ConfigError, match="not a run directory"):
    export_run(str(tmp_path / "nothing"), str(tmp_path / "x"))


def test_keep_checkpoints_zero_keeps_every_step_and_export_picks_one(tmp_path):
  five = 16 * 2 * 4 * 5  # toy_config's steps per iteration, five iterations
  some = inforl_jax.train(
    toy_config(out=str(tmp_path), run_name="some", total_steps=five), quiet=True, evaluate=False
  )["run_dir"]
  assert checkpoint.all_steps(f"{some}/checkpoints") == [3, 4, 5]  # the default keeps 3
  every = inforl_jax.train(
    toy_config(out=str(tmp_path), run_name="all", total_steps=five, keep_checkpoints=0),
    quiet=True,
    evaluate=False,
  )["run_dir"]
  assert checkpoint.all_steps(f"{every}/checkpoints") == [1, 2, 3, 4, 5]
  early = export_run(every, str(tmp_path / "at2"), step=2)
  _, at2 = inforl_jax.load(early)
  _, last = inforl_jax.load(every)
  assert int(at2.iteration) == 2 and int(last.iteration) == 5
  assert not all(
    np.array_equal(x, y)
    for x, y in zip(jax.tree.leaves(at2.params), jax.tree.leaves(last.params), strict=True)
  )
  # the export says what iteration 2's run was: its metrics, budget and share of the wall-clock
  rows = [json.loads(line) for line in open(f"{early}/metrics.jsonl")]
  assert [r["iteration"] for r in rows] == [1, 2]
  assert json.load(open(f"{early}/config.json"))["total_steps"] == 2 * 16 * 2 * 4
  full, cut = (json.load(open(f"{d}/run_info.json"))["sessions"] for d in (every, early))
  assert len(cut) == 1 and cut[0]["iteration"] == 2 and cut[0]["wall_s_estimated"]
  assert cut[0]["wall_s"] == pytest.approx(full[0]["wall_s"] * 2 / 5)
  # trained on in a second session: an iteration the first ended at keeps that session whole
  inforl_jax.train(resume=every, quiet=True, evaluate=False, total_steps=16 * 2 * 4 * 7)
  at5 = export_run(every, str(tmp_path / "at5"), step=5)
  assert json.load(open(f"{at5}/run_info.json"))["sessions"] == full
  assert [json.loads(line)["iteration"] for line in open(f"{at5}/metrics.jsonl")] == [1, 2, 3, 4, 5]
  with pytest.raises(
    checkpoint.CheckpointError, match=r"iteration 8 .* holds \[1, 2, 3, 4, 5, 6, 7\]"
  ):
    export_run(every, str(tmp_path / "at8"), step=8)
  assert not (tmp_path / "at8").exists()  # nothing written for a step that is not there
  with pytest.raises(inforl_jax.ConfigError, match="keep_checkpoints"):
    toy_config(keep_checkpoints=-1).resolved()
