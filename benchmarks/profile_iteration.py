"""A profile of one InfoRL iteration, stage by stage: where the device time goes.

The iteration runs as its two stages, each jitted on its own (the same functions that the
trainer's `Learner.iteration` chains):

  rollout   `num_unrolls x unroll_length` steps of physics and policy inference
  learn     observation statistics, posterior rewards, `epochs x minibatches` PPO+posterior
            updates
  raw       (`--raw`) the physics alone: the rollout's steps of vmapped `env.step` with
            random actions, to compare kernels per env step with the rollout's
  (steps/s in the table: one iteration's steps over the two stages' wall times; for raw, over
  its own)

The profiled rollout starts mid-episode (`--warm-rollouts`, 2 rollouts run and fed back first),
as in training: the physics' cost may depend on the state.

Each stage is timed (wall clock, after compilation) and then traced once with `jax.profiler`.
From the trace's device events (GPU kernels; XLA:CPU's thunks on a CPU) it reports how many
kernels ran, the time they kept the device busy, the idle gaps between them, the busy time by
kind (matrix products, fusions, copies, ...) and the kernels that took the most time. Busy time
far under the wall time means the stage is bound by launches and loop overhead rather than by
arithmetic or memory traffic.

    python benchmarks/profile_iteration.py --env ant_direction           # GPU preset config
    python benchmarks/profile_iteration.py --env ant_direction --variants baseline bf16
    python benchmarks/profile_iteration.py --env ant_direction --variants baseline full_restart
    python benchmarks/profile_iteration.py --cpu-small                   # a minute on 2 cores
"""

from __future__ import annotations

import argparse
import collections
import glob
import gzip
import json
import os
import shutil
import sys
import tempfile
import time

import jax

import envs_mjx  # noqa: F401  (CPU XLA flags before jax starts its backend)
import inforl_jax
from inforl_jax.learner import Hyper

from throughput import bench_config, random_action_steps
from update_path import VARIANTS

HERE = os.path.dirname(os.path.abspath(__file__))
PROFILED = [name for name, (_, _, xla_flags) in VARIANTS.items() if not xla_flags]
ROLLOUT_OPTIONS = ("full_restart",)
"""make_learner options that change the rollout: a variant with one gets its own rollout
profiled."""

KINDS = (  # (kind, substrings of a kernel name), first match wins
  ("matmul", ("gemm", "cutlass", "xmma", "cublas", "matmul", "dot", "ynn", "wgmma")),
  ("copy", ("memcpy", "memset", "copy", "transpose")),
  ("reduce", ("reduce", "reduction")),
  (
    "sort/gather",
    (
      "sort",
      "gather",
      "scatter",
      "dynamic-slice",
      "dynamic_slice",
      "dynamic-update-slice",
      "dynamic_update_slice",
    ),
  ),
  ("fusion", ("fusion",)),
)


def kernel_kind(name: str) -> str:
  low = name.lower()
  for kind, keys in KINDS:
    if any(k in low for k in keys):
      return kind
  return "other"


def device_events(trace: dict) -> tuple[list[dict], list[str]]:
  """The trace's device-side events and the names of the lines they came from. On a GPU these
  are the kernels and copies on the device's stream lines (not the derived "XLA Ops"/"XLA
  Modules" lines, which would count the same time twice); on a CPU, XLA's thunks (events that
  name an HLO op)."""
  events = trace["traceEvents"] if isinstance(trace, dict) else trace
  procs = {
    e["pid"]: e["args"]["name"]
    for e in events
    if e.get("ph") == "M" and e.get("name") == "process_name"
  }
  threads = {
    (e["pid"], e["tid"]): e["args"]["name"]
    for e in events
    if e.get("ph") == "M" and e.get("name") == "thread_name"
  }
  gpu = {pid for pid, name in procs.items() if "GPU" in name or "/device:" in name}
  spans = [e for e in events if e.get("ph") == "X" and "dur" in e]
  if gpu:
    on_dev = [e for e in spans if e["pid"] in gpu]
    streams = {k for k, v in threads.items() if k[0] in gpu and v.lower().startswith("stream")}
    chosen = [e for e in on_dev if (e["pid"], e["tid"]) in streams] if streams else on_dev
  else:  # XLA:CPU's loop and call thunks contain the thunks of their bodies: keep the leaves
    chosen = [
      e
      for e in spans
      if "hlo_op" in e.get("args", {})
      and not e["name"].startswith(("while", "conditional", "call"))
    ]
  lines = sorted({threads.get((e["pid"], e["tid"]), str(e["tid"])) for e in chosen})
  return chosen, lines


def summarize(events: list[dict], wall_s: float, updates: int = 0, top: int = 12) -> dict:
  """Counts, busy time (the union of the events' intervals), gaps, time by kind, top kernels."""
  if not events:
    return {"kernels": 0, "wall_ms": 1e3 * wall_s}
  iv = sorted((float(e["ts"]), float(e["ts"]) + float(e["dur"])) for e in events)
  busy, cur_s, cur_e = 0.0, *iv[0]
  for s, e in iv[1:]:
    if s > cur_e:
      busy += cur_e - cur_s
      cur_s, cur_e = s, e
    else:
      cur_e = max(cur_e, e)
  busy += cur_e - cur_s
  span = iv[-1][1] - iv[0][0]
  by_name: dict = collections.defaultdict(lambda: [0, 0.0])
  by_kind: dict = collections.defaultdict(lambda: [0, 0.0])
  for e in events:
    by_name[e["name"]][0] += 1
    by_name[e["name"]][1] += float(e["dur"])
    k = kernel_kind(e["name"])
    by_kind[k][0] += 1
    by_kind[k][1] += float(e["dur"])
  out = {
    "wall_ms": 1e3 * wall_s,
    "kernels": len(events),
    "span_ms": span / 1e3,
    "busy_ms": busy / 1e3,
    "busy_fraction_of_span": busy / span if span else float("nan"),
    "mean_kernel_us": sum(float(e["dur"]) for e in events) / len(events),
    "by_kind": {
      k: {"kernels": n, "ms": t / 1e3}
      for k, (n, t) in sorted(by_kind.items(), key=lambda kv: -kv[1][1])
    },
    "top_kernels": [
      {"name": n[:160], "kind": kernel_kind(n), "count": c, "ms": t / 1e3}
      for n, (c, t) in sorted(by_name.items(), key=lambda kv: -kv[1][1])[:top]
    ],
  }
  if updates:
    out["minibatch_updates"] = updates
    out["kernels_per_update"] = len(events) / updates
    out["busy_us_per_update"] = busy / updates
  return out


def traced(fn, args: tuple, trace_dir: str) -> tuple[dict, str]:
  """Runs `fn(*args)` once under the profiler; returns the perfetto trace as a dict."""
  import jax

  with jax.profiler.trace(trace_dir, create_perfetto_trace=True):
    jax.block_until_ready(fn(*args))
  path = sorted(glob.glob(os.path.join(trace_dir, "**", "perfetto_trace.json.gz"), recursive=True))[
    -1
  ]
  with gzip.open(path, "rt") as f:
    return json.load(f), path


def timed(fn, args: tuple, repeats: int) -> float:
  """Seconds per call of `fn(*args)`, already compiled and run once (`main`'s first calls)."""
  import jax

  t0 = time.perf_counter()
  for _ in range(repeats):
    r = fn(*args)
  jax.block_until_ready(r)
  return (time.perf_counter() - t0) / repeats


def main(argv=None) -> int:
  p = argparse.ArgumentParser(
    description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
  )
  p.add_argument("--env", default="ant_direction")
  p.add_argument("--num-envs", type=int, default=0, help="0 = the env's preset")
  p.add_argument(
    "--variants",
    nargs="+",
    default=["baseline"],
    choices=PROFILED,
    help="config variants of benchmarks/update_path.py (those without XLA flags): "
    "the first profiles both stages; each further one its learn stage alone, "
    "on the first one's rollout data (same shapes), in this process",
  )
  p.add_argument("--repeats", type=int, default=3, help="timed calls per stage after compilation")
  p.add_argument("--cpu-small", action="store_true", help="CI-sized: 64 envs, 4 minibatches")
  p.add_argument(
    "--keep-trace",
    nargs="*",
    default=[],
    choices=["rollout", "learn"],
    help="stages whose perfetto trace (first variant) is copied to --out (a GPU "
    "rollout's is large)",
  )
  p.add_argument("--out", default=os.path.join(HERE, "results"))
  p.add_argument(
    "--warm-rollouts",
    type=int,
    default=2,
    help="rollouts run (and fed back) before profiling, so the profiled one starts "
    "mid-episode as in training rather than from resets",
  )
  p.add_argument(
    "--raw",
    action="store_true",
    help="also profile raw MJX: the rollout's number of steps of vmapped env.step "
    "with uniform random actions (the physics alone), to compare kernels/step",
  )
  p.add_argument("--tag", default="")
  args = p.parse_args(argv)

  backend = jax.default_backend()
  base = bench_config(args.env)
  if args.cpu_small:
    base = base.replace(num_envs=64, batch_size=64, num_minibatches=4)
  if args.num_envs:
    base = base.replace(num_envs=args.num_envs)

  def stages_for(variant: str):
    overrides, options, _ = VARIANTS[variant]
    learner = inforl_jax.make_learner(base.replace(**overrides), **options)
    hyper = Hyper.from_config(learner.config)

    def learn_fn(ts, env_state, data, key):
      return learner.learn(ts, env_state, data, learner.iteration_keys(key)[1], hyper)

    ts = jax.jit(learner.init)(jax.random.PRNGKey(0))
    return learner, ts, jax.jit(lambda ts, k: learner.rollout(ts, k)), jax.jit(learn_fn)

  def raw_stage(learner, steps: int):
    """The physics alone: `steps` vmapped env steps with random actions (throughput.py's raw
    phase), from fresh states stepped once through the same scan (so mid-episode, like the
    warmed rollout)."""
    n = learner.config.num_envs
    raw = jax.jit(random_action_steps(learner.env.env, n, steps))
    state = learner.env.fresh_states(jax.random.PRNGKey(3), n)
    for k in range(2):  # the second call compiles for a stepped state's types, if they differ
      state = jax.block_until_ready(raw(state, jax.random.PRNGKey(4 + k)))
    return raw, state

  key_r, key_l = jax.random.PRNGKey(1), jax.random.PRNGKey(2)
  report: dict = {
    "meta": {
      "env": args.env,
      "device": jax.devices()[0].device_kind,
      "backend": backend,
      "jax": jax.__version__,
      "time": time.strftime("%Y-%m-%d %H:%M:%S"),
      "xla_flags": os.environ.get("XLA_FLAGS", ""),
      "repeats": args.repeats,
    },
    "runs": {},
  }
  tmp = tempfile.mkdtemp(prefix="inforl_profile_")
  os.makedirs(args.out, exist_ok=True)
  tag = f"{args.env}_{backend}{('_' + args.tag) if args.tag else ''}"
  data = None
  for i, variant in enumerate(args.variants):
    learner, ts, rollout, learn = stages_for(variant)
    cfg = learner.config
    steps = cfg.num_unrolls * cfg.unroll_length
    first_call: dict = {}
    stages: dict = {}
    # The first variant's rollout is profiled and feeds every later learn stage; a later variant
    # that changes the rollout (ROLLOUT_OPTIONS) profiles its own rollout and learns on its data.
    if data is None or set(VARIANTS[variant][1]) & set(ROLLOUT_OPTIONS):
      t0 = time.perf_counter()
      env_state, vdata = jax.block_until_ready(rollout(ts, key_r))
      first_call["rollout"] = time.perf_counter() - t0
      for w in range(args.warm_rollouts):
        ts = ts.replace(env_state=env_state)
        env_state, vdata = jax.block_until_ready(rollout(ts, jax.random.fold_in(key_r, w)))
      ts = ts.replace(env_state=env_state) if args.warm_rollouts else ts
      stages["rollout"] = (rollout, (ts, key_r), 0)
      if data is None:
        data, shared_env_state = vdata, env_state
      if args.raw and i == 0:
        t0 = time.perf_counter()
        raw, raw_state = raw_stage(learner, steps)
        first_call["raw"] = time.perf_counter() - t0
        stages["raw"] = (raw, (raw_state, key_r), 0)
    else:
      env_state, vdata = shared_env_state, data
    t0 = time.perf_counter()
    jax.block_until_ready(learn(ts, env_state, vdata, key_l))
    first_call["learn"] = time.perf_counter() - t0
    stages["learn"] = (
      learn,
      (ts, env_state, vdata, key_l),
      cfg.num_minibatches * cfg.num_updates_per_batch,
    )
    run: dict = {
      "first_call_s": first_call,
      "stages": {},
      "config": {
        k: getattr(cfg, k)
        for k in (
          "num_envs",
          "unroll_length",
          "batch_size",
          "num_minibatches",
          "num_updates_per_batch",
          "num_unrolls",
          "steps_per_iteration",
          "network_dtype",
          "policy_hidden",
          "posterior_hidden",
        )
      },
      "full_restart": learner.env.full_restart,
    }
    for name, (fn, fargs, n_upd) in stages.items():
      wall = timed(fn, fargs, args.repeats)
      trace, path = traced(fn, fargs, os.path.join(tmp, f"{variant}_{name}"))
      events, lines = device_events(trace)
      s = summarize(events, wall, n_upd)
      if name in ("rollout", "raw"):
        s["env_steps_per_env"] = steps
        s["kernels_per_step"] = s["kernels"] / steps
      s["lines"] = lines[:12]
      run["stages"][name] = s
      if i == 0 and name in args.keep_trace:
        shutil.copy(path, os.path.join(args.out, f"trace_{tag}_{name}.json.gz"))
    run["warm_rollouts"] = args.warm_rollouts
    report["runs"][variant] = run
    with open(os.path.join(args.out, f"profile_{tag}.json"), "w") as f:  # after every variant
      json.dump(report, f, indent=1)
  shutil.rmtree(tmp, ignore_errors=True)

  first = report["runs"][args.variants[0]]
  rollout_ms = first["stages"]["rollout"]["wall_ms"]
  print(
    f"device: {report['meta']['device']}, {args.env}, {base.num_envs} envs, "
    f"{first['config']['steps_per_iteration']:,} steps/iteration"
  )
  print(
    f"{'variant':16s} {'stage':8s} {'wall ms':>8s} {'busy ms':>8s} {'busy/span':>9s} {'kernels':>8s} "
    f"{'kern/upd':>8s} {'kern/step':>9s} {'us/kernel':>9s} {'steps/s':>10s}"
  )
  for variant, run in report["runs"].items():
    own_rollout_ms = run["stages"].get("rollout", {}).get("wall_ms", rollout_ms)
    sps = first["config"]["steps_per_iteration"] / (
      1e-3 * (own_rollout_ms + run["stages"]["learn"]["wall_ms"])
    )
    for name, s in run["stages"].items():
      print(
        f"{variant:16s} {name:8s} {s['wall_ms']:8.1f} {s.get('busy_ms', 0):8.1f} "
        f"{s.get('busy_fraction_of_span', float('nan')):9.2f} {s['kernels']:8d} "
        f"{s.get('kernels_per_update', float('nan')):8.1f} "
        f"{s.get('kernels_per_step', float('nan')):9.1f} {s.get('mean_kernel_us', float('nan')):9.1f} "
        + (
          f"{sps:10,.0f}"
          if name == "learn"
          else f"{first['config']['steps_per_iteration'] / (1e-3 * s['wall_ms']):10,.0f}"
          if name == "raw"
          else ""
        )
      )
  for variant, run in report["runs"].items():
    for name, s in run["stages"].items():
      print(
        f"-- {variant} {name}: busy ms by kind: "
        + ", ".join(f"{k} {v['ms']:.1f} ({v['kernels']})" for k, v in s.get("by_kind", {}).items())
      )
      for k in s.get("top_kernels", [])[:5]:
        print(f"   {k['ms']:8.2f} ms {k['count']:6d}x  {k['name'][:90]}")
  return 0


if __name__ == "__main__":
  sys.exit(main())
