"""benchmarks/README.md is what benchmarks/report.py makes of benchmarks/results/ (no drift)."""

import glob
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
