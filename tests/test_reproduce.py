"""The reproduce command and the results report: seeds and the twin trained as one program,
every point evaluated and scored, seed 0 shipped, and results/README.md written from files."""

import json
import os
import shlex

import numpy as np
import pytest

from inforl_jax import presets, report, reproduce

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _flags(seeds, total_steps, out, results) -> list[str]:
  """The reproduce command's flags for a toy run: 16 envs, no project README written."""
  seeds = [str(s) for s in seeds]
  return ["--seeds", *seeds, "--total-steps", str(total_steps), "--num-envs", "16"] + [
    "--out",
    str(out),
    "--name",
    "rep",
    "--results",
    str(results),
    "--readme",
    "",
  ]


def test_reproduce_trains_the_seeds_and_the_twin_evaluates_and_ships_seed_0(tmp_path, capsys):
  results = tmp_path / "results"
  flags = [*_flags([0, 1], 2560, tmp_path / "runs", results), "--lambda0"]
  assert reproduce.main(["toy_point", *flags]) == 0
  sweep = tmp_path / "runs" / "rep"
  assert sorted(os.listdir(sweep)) == [
    "reproduce.json",
    "s0-pw0",
    "s0-pw1",
    "s1-pw1",
    "sweep.csv",
    "sweep.json",
    "sweep.png",
  ]
  for point in ("s0-pw0", "s0-pw1", "s1-pw1"):
    assert (sweep / point / "eval" / "evaluation.json").exists(), point
  shipped = results / "toy_point"
  assert json.loads((shipped / "config.json").read_text())["seed"] == 0
  assert (
    json.loads((results / "toy_point_lambda0" / "config.json").read_text())["posterior_weight"]
    == 0.0
  )
  table = json.loads((shipped / "seeds.json").read_text())
  assert [(r["seed"], r["posterior_weight"]) for r in table["rows"]] == [(0, 1), (1, 1), (0, 0)]
  assert table["command"].startswith("python -m inforl_jax.reproduce toy_point --seeds 0 1")
  assert all(r["env_steps"] == 2560 and r["runs_trained_together"] == 3 for r in table["rows"])
  readme = (results / "README.md").read_text()
  assert "#### toy_point" in readme and readme == report.render(str(results))
  out = capsys.readouterr().out
  assert "exported" in out and "(lambda = 0 twin)" in out


def test_reproduce_refuses_bad_input_with_one_line(capsys, tmp_path):
  assert reproduce.main(["no_such_env", "--out", str(tmp_path)]) == 2
  assert reproduce.main([]) == 2
  assert reproduce.main(["toy_point", "--seeds", "1", "1", "--out", str(tmp_path)]) == 2
  errors = capsys.readouterr().err.strip().splitlines()
  assert len(errors) == 3 and all(e.startswith("error: ") for e in errors)
  assert "unknown env" in errors[0] and "--resume" in errors[1] and "distinct" in errors[2]
  assert os.listdir(tmp_path) == []


def _evaluation(kind, **summary):
  codes = np.round(-0.25 + 0.05 * np.arange(31), 2)
  inp = ((codes >= 0) & (codes <= 1)).tolist()
  ev = {
    "outcome": {"kind": kind},
    "in_prior": inp,
    "settings": {"dt": 0.05},
    "summary": {"length_mean": 950.0, **summary},
    "per_code": {},
    "episodes": {},
  }
  if kind == "speed":
    ev["per_code"]["outcome_mean"] = (0.5 + 2.0 * np.clip(codes, 0, 1)).tolist()
  if kind == "direction":
    ev["episodes"] = {
      "distance": np.full((31, 2), 100.0).tolist(),
      "length": np.full((31, 2), 1000.0).tolist(),
    }
  return ev


def test_score_reports_how_far_over_or_under_each_target_a_run_is():
  d = report.score(_evaluation("direction", coverage_deg=250.0, spearman=-0.96))
  assert d["numbers"]["mean_speed"] == pytest.approx(2.0)
  assert d["margins"]["arc_deg>=240"] == pytest.approx(10.0)
  assert d["margins"]["abs_spearman>=0.95"] == pytest.approx(0.01)
  s = report.score(_evaluation("speed", spearman=0.85))
  assert s["numbers"]["speed_ratio"] == pytest.approx(2.5 / 0.5)
  assert s["margins"]["spearman>=0.9"] == pytest.approx(-0.05)
  g = report.score(_evaluation("goal", assignment_accuracy=0.75, success_rate=1.0))
  assert g["margins"] == pytest.approx({"diagonal>=0.95": -0.2, "success>=0.95": 0.05})
  arcs = [
    report.score(_evaluation("direction", coverage_deg=a, spearman=1.0)) for a in (250, 280, 300)
  ]
  assert report.median_margins("direction", arcs) == {"median arc_deg>=270": 10.0}


def _speeds(means):
  ev = _evaluation("speed", spearman=0.99)
  ev["per_code"]["outcome_mean"] = list(means)
  ev["in_prior"] = [True] * len(means)
  return report.score(ev)


def test_speed_ratio_counts_forward_speeds_only():
  # One code stands or walks backward, another walks forward: the ratio is unbounded (met).
  assert _speeds([-0.5, 0.0, 1.5])["numbers"]["speed_ratio"] == float("inf")
  assert not report.missed(_speeds([-0.5, 0.0, 1.5])["margins"])
  # Every code walks backward, however well ordered: no forward ratio, so the target is missed.
  back = _speeds([-1.1, -0.6, -0.05])
  assert back["numbers"]["speed_ratio"] == 0.0
  assert list(report.missed(back["margins"])) == ["speed_ratio>=2"]
  assert report._met(back["margins"]) == "missed: speed_ratio>=2 by 2"


def test_a_margin_that_is_not_a_number_counts_as_missed():
  assert report.missed({"a>=1": float("nan"), "b>=1": 0.0, "c>=1": -0.1}) == {
    "a>=1": pytest.approx(float("nan"), nan_ok=True),
    "c>=1": -0.1,
  }


def test_shipped_results_readme_is_written_from_the_files():
  with open(os.path.join(ROOT, "results", "README.md")) as f:
    assert f.read() == report.render(os.path.join(ROOT, "results"))


def test_readme_shows_the_recipes_and_the_shipped_results_as_the_files_say():
  with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
    page = f.read()
  assert presets.recipe_table() in page
  section = page.split("<!-- results:begin -->\n")[1].split("<!-- results:end -->")[0]
  assert section.rstrip("\n") == report.readme_summary(os.path.join(ROOT, "results"))


def test_reproduce_stopped_by_sigterm_resumes_evaluates_and_ships(tmp_path, sigterm_at_row, capsys):
  """A time limit (SIGTERM) stops the sweep after a chunk, with nothing shipped; `--resume`
  trains it to the end, evaluates every point and ships, as an uninterrupted run would, under
  the command that started it and where it shipped to (its --results, its --readme)."""
  disarm = sigterm_at_row(5)
  results = tmp_path / "results"
  flags = _flags([0], 12800, tmp_path, results)
  assert reproduce.main(["toy_point", *flags]) == 0
  assert "continue with python -m inforl_jax.reproduce --resume" in capsys.readouterr().out
  assert not results.exists()
  disarm()
  sweep = str(tmp_path / "rep")
  assert reproduce.main(["--resume", sweep]) == 0
  table = json.loads((results / "toy_point" / "seeds.json").read_text())
  assert [(r["seed"], r["env_steps"]) for r in table["rows"]] == [(0, 12800)]
  # shipped under the command that started it, which a user can run again
  assert table["command"] == "python -m inforl_jax.reproduce toy_point " + shlex.join(flags)
  assert shlex.split(table["command"])[4:] == flags
  # resumed again at its end (an evaluation cut off, say): no training session is added
  info = (tmp_path / "rep" / table["rows"][0]["run"] / "run_info.json").read_text()
  assert reproduce.main(["--resume", sweep]) == 0
  assert (tmp_path / "rep" / table["rows"][0]["run"] / "run_info.json").read_text() == info
  again = json.loads((results / "toy_point" / "seeds.json").read_text())
  assert again["rows"][0]["device"] == table["rows"][0]["device"]


def test_reproduce_resumed_to_a_longer_budget_trains_on_and_ships_under_both_commands(
  tmp_path, capsys
):
  results = tmp_path / "results"
  flags = _flags([0], 12800, tmp_path, results)
  assert reproduce.main(["toy_point", *flags]) == 0
  sweep = str(tmp_path / "rep")
  more = ["--resume", sweep, "--total-steps", "25600", "--results", str(results), "--readme", ""]
  assert reproduce.main(["--resume", sweep, "--num-envs", "8"]) == 2
  assert "--num-envs" in capsys.readouterr().err
  assert reproduce.main(more) == 0
  table = json.loads((results / "toy_point" / "seeds.json").read_text())
  assert [(r["seed"], r["env_steps"]) for r in table["rows"]] == [(0, 25600)]
  assert table["command"] == (
    "python -m inforl_jax.reproduce toy_point "
    + shlex.join(flags)
    + " && python -m inforl_jax.reproduce "
    + shlex.join(more)
  )
  ev = json.loads((results / "toy_point" / "eval" / "evaluation.json").read_text())
  assert ev["run"]["env_steps"] == 25600


def test_report_writes_the_readme_sections_and_check_finds_them_stale(tmp_path, capsys):
  results, readme = tmp_path / "results", tmp_path / "README.md"
  results.mkdir()
  old = "".join(f"<!-- {n}:begin -->\nold\n<!-- {n}:end -->\n" for n in ("results", "recipes"))
  readme.write_text("# a project\n" + old)
  assert report.main([str(results), "--readme", str(readme), "--check"]) == 1
  out = capsys.readouterr().out
  assert "README.md (results)" in out and "README.md (recipes)" in out
  assert readme.read_text() == "# a project\n" + old  # --check writes nothing
  assert report.main([str(results), "--readme", str(readme)]) == 0
  assert presets.recipe_table() in readme.read_text()
  assert report.main([str(results), "--readme", str(readme), "--check"]) == 0
