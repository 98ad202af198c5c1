"""The shipped results re-create on a CPU: `python -m inforl_jax.evaluate results/<env>` on a
copy of a committed run gives the committed numbers (here with fewer episodes per code)."""

import json
import os
import shutil

from inforl_jax import evaluate_run

RESULTS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "results")


def test_shipped_fetch_2goal_policy_re_evaluates_to_its_committed_numbers(tmp_path):
  src = os.path.join(RESULTS, "fetch_reach_2goal")
  with open(os.path.join(src, "eval", "evaluation.json")) as f:
    committed = json.load(f)["summary"]
  run = tmp_path / "fetch_reach_2goal"
  shutil.copytree(src, run, ignore=shutil.ignore_patterns("eval"))  # the committed figures stay

  evaluate_run(str(run), episodes=6, quiet=True)

  with open(run / "eval" / "evaluation.json") as f:
    ev = json.load(f)
  assert ev["settings"]["episodes_per_code"] == 6
  assert ev["run"]["env_steps"] > 0
  s = ev["summary"]
  # each code reaches its own goal: the committed run gives 1.00 on 100 episodes per code
  assert committed["assignment_accuracy"] >= 0.95 and committed["success_rate"] >= 0.95
  assert s["assignment_accuracy"] >= 0.95
  assert s["success_rate"] >= 0.95
  assert sorted(s["assignment"]) == [0, 1]
  assert (run / "eval" / "confusion_matrix.png").stat().st_size > 0
