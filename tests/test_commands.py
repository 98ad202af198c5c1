"""benchmarks/commands.py --in-place (the default command timed in a checkout that cannot
install): where it trains, what it records, and the checkouts it refuses. The training itself is
replaced by a stand-in that writes a run directory, so this takes no time."""

import json
import os
import re
import shutil
import subprocess

import commands  # benchmarks/ is on pytest's path (pyproject.toml)
import pytest


def _git(repo, *args):
  subprocess.run(
    ["git", "-c", "user.email=t@t", "-c", "user.name=t", *args],
    cwd=repo,
    check=True,
    capture_output=True,
  )


@pytest.fixture
def checkout(tmp_path, monkeypatch):
  """A one-commit git checkout standing in for the project, and a training stand-in."""
  repo = tmp_path / "repo"
  (repo / "benchmarks").mkdir(parents=True)
  (repo / "train.py").write_text("# stand-in\n")
  _git(repo, "init", "-q")
  _git(repo, "add", "train.py")
  _git(repo, "commit", "-q", "-m", "one")
  monkeypatch.setattr(commands, "ROOT", str(repo))
  monkeypatch.setattr(commands, "HERE", str(repo / "benchmarks"))
  calls = []

  def fake_run(cmd, cwd):
    calls.append((cmd, cwd))
    out = re.search(r"--out (\S+)", cmd).group(1).strip("'")
    run = os.path.join(out, "default")
    os.makedirs(os.path.join(run, "eval"))
    with open(os.path.join(run, "run_info.json"), "w") as f:
      json.dump({"sessions": []}, f)
    with open(os.path.join(run, "eval", "evaluation.json"), "w") as f:
      json.dump({"summary": {}}, f)
    return 12.0, 0, "tail"

  monkeypatch.setattr(commands, "_run", fake_run)
  return repo, calls


def test_in_place_trains_in_the_checkout_and_records_its_commit(checkout):
  repo, calls = checkout
  assert commands.main(["train", "--in-place", "--env", "walker2d_speed", "--device-dir", "g"]) == 0
  ((cmd, cwd),) = calls
  assert cwd == str(repo) and "train.py --env walker2d_speed" in cmd
  assert not (repo / "runs").exists()  # the run went outside the checkout
  kept = repo / "benchmarks" / "results" / "g"
  entry = json.loads((kept / "commands.json").read_text())["steps"]["train_walker2d_speed"]
  assert (
    entry["commit"] == commands._head(str(repo))
    and entry["wall_s"] == 12.0
    and entry["exit_code"] == 0
  )
  assert (kept / "default_walker2d_speed" / "run_info.json").exists()
  assert (kept / "default_walker2d_speed" / "eval" / "evaluation.json").exists()


def test_in_place_refuses_uncommitted_changes_and_a_checkout_without_its_commit(checkout):
  repo, calls = checkout
  (repo / "train.py").write_text("# changed\n")
  with pytest.raises(SystemExit):
    commands.main(["train", "--in-place", "--device-dir", "g"])
  shutil.rmtree(repo / ".git")
  with pytest.raises(SystemExit):
    commands.main(["train", "--in-place", "--device-dir", "g"])
  assert calls == []
  assert commands.main(["train", "--in-place", "--commit", "abc1234", "--device-dir", "g"]) == 0
  steps = json.loads((repo / "benchmarks" / "results" / "g" / "commands.json").read_text())
  assert steps["steps"]["train_ant_direction"]["commit"] == "abc1234"


def test_in_place_times_training_only(checkout):
  with pytest.raises(SystemExit):
    commands.main(["install", "test", "--in-place"])
