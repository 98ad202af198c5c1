"""benchmarks/README.md is what benchmarks/report.py makes of benchmarks/results/ (no drift)."""

import glob
import json
import os
import re

import report as benchmark_report  # benchmarks/ is on pytest's path (pyproject.toml)

BENCHMARKS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks")
RESULTS = os.path.join(BENCHMARKS, "results")


def _report():
  return benchmark_report


def test_readme_is_what_the_json_files_give():
  text = _report().render(RESULTS)
  with open(os.path.join(BENCHMARKS, "README.md"), encoding="utf-8") as f:
    assert f.read() == text, "benchmarks/README.md is stale: run python benchmarks/report.py"


def test_every_throughput_file_is_in_the_readme():
  text = _report().render(RESULTS)
  paths = sorted(glob.glob(os.path.join(RESULTS, "**", "*.json"), recursive=True))
  # "throughput..." or, for a later measurement kept beside an earlier one, "<date>_throughput..."
  names = [p for p in paths if re.match(r"(\d{4}-\d{2}-\d{2}_)?throughput", os.path.basename(p))]
  assert names
  for path in names:
    rel = os.path.relpath(path, BENCHMARKS).replace(os.sep, "/")
    assert f"]({rel})" in text, rel


def test_project_readme_performance_table_is_what_the_json_files_give():
  with open(os.path.join(os.path.dirname(BENCHMARKS), "README.md"), encoding="utf-8") as f:
    page = f.read()
  section = page.split("<!-- performance:begin -->\n")[1].split("<!-- performance:end -->")[0]
  assert section.rstrip("\n") == _report().readme_summary(RESULTS)


def test_project_readme_timings_are_what_the_json_files_give():
  with open(os.path.join(os.path.dirname(BENCHMARKS), "README.md"), encoding="utf-8") as f:
    page = f.read()
  section = page.split("<!-- timings:begin -->\n")[1].split("<!-- timings:end -->")[0]
  assert section.rstrip("\n") == _report().readme_timings(RESULTS)


def test_a_warp_measurement_gets_its_own_rows_against_the_same_brax(tmp_path):
  """A throughput row with `--physics jax warp` phases shows as two rows, jax and warp, whose
  Brax column is the one Brax measurement."""
  row = {
    "env": "ant_direction",
    "num_envs": 4096,
    **{
      p: {"env_steps_per_s": v}
      for p, v in [("raw", 8.0), ("brax", 2.0), ("ours0", 1.5), ("ours", 1.0)]
    },
    **{
      p: {"env_steps_per_s": v}
      for p, v in [("raw_warp", 10.0), ("ours0_warp", 7.0), ("ours_warp", 6.0)]
    },
  }
  (tmp_path / "gpu").mkdir()
  (tmp_path / "gpu" / "throughput_ant_direction_gpu.json").write_text(
    json.dumps({"meta": {"device": "H100", "time": "2026-12-18 11:00:00"}, "rows": [row]})
  )
  summary = _report().readme_summary(str(tmp_path))
  lines = [line for line in summary.splitlines() if line.startswith("| ant_direction")]
  assert len(lines) == 2
  jax_row, warp_row = sorted(lines, key=lambda line: " warp " in line)
  assert "| jax | 8 | 2 | 2 | 1 | 0.50 | 0.12 |" in jax_row
  assert "| warp | 10 | 2 | 7 | 6 | 3.00 | 0.60 |" in warp_row
