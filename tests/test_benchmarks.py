"""The profile benchmark: its trace accounting on a hand-made trace, and a whole run of it on
the physics-free toy env (the MJX-sized run: benchmarks/profile_iteration.py --cpu-small)."""

import json

import profile_iteration  # benchmarks/ is on pytest's path (pyproject.toml)
from profile_iteration import device_events, kernel_kind, summarize


def _trace():
  meta = [
    {"ph": "M", "name": "process_name", "pid": 1, "args": {"name": "/host:CPU"}},
    {"ph": "M", "name": "process_name", "pid": 2, "args": {"name": "/device:GPU:0"}},
    {"ph": "M", "name": "thread_name", "pid": 2, "tid": 7, "args": {"name": "Stream #7(Compute)"}},
    {"ph": "M", "name": "thread_name", "pid": 2, "tid": 9, "args": {"name": "XLA Ops"}},
  ]
  kernels = [  # on the stream: two overlapping, then a gap
    {"ph": "X", "pid": 2, "tid": 7, "name": "sm90_xmma_gemm_f32", "ts": 0.0, "dur": 10.0},
    {"ph": "X", "pid": 2, "tid": 7, "name": "loop_add_fusion", "ts": 5.0, "dur": 10.0},
    {"ph": "X", "pid": 2, "tid": 7, "name": "loop_add_fusion", "ts": 40.0, "dur": 10.0},
  ]
  derived = [{"ph": "X", "pid": 2, "tid": 9, "name": "fusion.1", "ts": 0.0, "dur": 50.0}]
  host = [{"ph": "X", "pid": 1, "tid": 3, "name": "PjitFunction", "ts": 0.0, "dur": 60.0}]
  return {"traceEvents": meta + kernels + derived + host}


def test_device_events_keep_the_stream_kernels_only():
  events, lines = device_events(_trace())
  assert [e["name"] for e in events] == ["sm90_xmma_gemm_f32", "loop_add_fusion", "loop_add_fusion"]
  assert lines == ["Stream #7(Compute)"]


def test_summary_counts_busy_time_once_and_by_kind():
  events, _ = device_events(_trace())
  s = summarize(events, wall_s=1e-4, updates=3)
  assert s["kernels"] == 3 and s["kernels_per_update"] == 1.0
  assert abs(s["busy_ms"] - 0.025) < 1e-12 and abs(s["span_ms"] - 0.050) < 1e-12
  assert (
    s["by_kind"]["fusion"]["kernels"] == 2 and abs(s["by_kind"]["matmul"]["ms"] - 0.010) < 1e-12
  )
  assert s["top_kernels"][0]["name"] == "loop_add_fusion" and s["top_kernels"][0]["count"] == 2
  assert (
    kernel_kind("cutlass_80_tensorop_s1688gemm") == "matmul"
    and kernel_kind("sort_1") == "sort/gather"
  )


def test_cpu_trace_keeps_leaf_thunks():
  trace = {
    "traceEvents": [
      {
        "ph": "X",
        "pid": 1,
        "tid": 1,
        "name": "while.3",
        "ts": 0,
        "dur": 30,
        "args": {"hlo_op": "while.3"},
      },
      {
        "ph": "X",
        "pid": 1,
        "tid": 1,
        "name": "dot.1",
        "ts": 1,
        "dur": 5,
        "args": {"hlo_op": "dot.1"},
      },
      {"ph": "X", "pid": 1, "tid": 1, "name": "PjitFunction", "ts": 0, "dur": 40},
    ]
  }
  events, _ = device_events(trace)
  assert [e["name"] for e in events] == ["dot.1"]


def test_profile_iteration_profiles_every_stage_on_the_toy_env(tmp_path):
  """Rollout, bare physics and learn are traced for the first variant, learn alone for the next,
  rollout and learn for one that changes the rollout; each stage reports the kernels that ran
  (conftest registers toy_point)."""
  assert (
    profile_iteration.main(
      [
        "--env",
        "toy_point",
        "--cpu-small",
        "--variants",
        "baseline",
        "bf16",
        "full_restart",
        "--raw",
        "--repeats",
        "1",
        "--warm-rollouts",
        "1",
        "--out",
        str(tmp_path),
      ]
    )
    == 0
  )
  with open(tmp_path / "profile_toy_point_cpu.json") as f:
    runs = json.load(f)["runs"]
  first = runs["baseline"]["stages"]
  assert set(first) == {"rollout", "raw", "learn"} and set(runs["bf16"]["stages"]) == {"learn"}
  assert set(runs["full_restart"]["stages"]) == {"rollout", "learn"}
  assert runs["full_restart"]["full_restart"] is True
  # the rollout steps the same physics and adds the policy, the resets and the stored data
  assert first["rollout"]["kernels_per_step"] > first["raw"]["kernels_per_step"] > 0
  assert first["learn"]["minibatch_updates"] == 4 * 4 and first["learn"]["kernels_per_update"] > 0
  assert runs["baseline"]["warm_rollouts"] == 1
