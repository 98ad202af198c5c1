"""Where an InfoRL iteration's time goes, and what the speed options buy, measured in one run.

An iteration is a rollout (physics + policy) followed by GAE, the posterior reward and
`epochs x minibatches` small updates. On a GPU each update is a loop step of a few dozen small
kernels, so the update part is bound by launches, not FLOPs. This benchmark times our trainer
(InfoRL, default lambda) under each variant, on one env and config, in fresh processes one
after another on the same device:

  baseline        the defaults
  cmdbuf          the defaults with XLA's command buffers (CUDA graphs) also for while loops
                  and conditionals (XLA_FLAGS, GPU only)
  bf16            network_dtype=bfloat16: the MLPs' matmuls and activations in bfloat16 (half
                  the bytes of every activation the updates read and write)
  full_restart    finished slots restart by selecting every field of the physics state, as
                  Brax's AutoResetWrapper does (the default selects only the ~16 fields the
                  next step reads)

Each variant reports env steps/s, compile time, and one iteration split into rollout and the
rest; the table gives every variant's speed relative to `baseline` measured in this run.

    python benchmarks/update_path.py --env ant_direction            # GPU preset config
    python benchmarks/update_path.py --cpu-small --variants baseline bf16
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))

VARIANTS = {  # name -> (Config overrides, make_learner options, use command buffers for loops)
  "baseline": ({}, {}, False),
  "cmdbuf": ({}, {}, True),
  "bf16": ({"network_dtype": "bfloat16"}, {}, False),
  # the rollout's restart: every physics field selected (Brax's way) against the default, only
  # those the next step reads (wrapper.MJX_RESTART_FIELDS)
  "full_restart": ({}, {"full_restart": True}, False),
}
# XLA:GPU's command buffer kinds; WHILE and CONDITIONAL put whole loops into one CUDA graph.
CMDBUF_FLAG = (
  "--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL"
)


def child(args) -> int:
  """One variant in this process: writes its measurement as JSON to `args.child`."""
  import jax

  from throughput import bench_config, bench_ours

  overrides, learner_options, _ = VARIANTS[args.variant]
  cfg = bench_config(args.env).replace(log_every=1, **overrides)
  if args.cpu_small:
    cfg = cfg.replace(num_envs=64, batch_size=64, num_minibatches=4)
  if args.num_envs:
    cfg = cfg.replace(num_envs=args.num_envs)
  cfg = cfg.resolved()
  r = bench_ours(cfg, args.iterations, args.repeats, stages=True, **learner_options)
  r["updates_s_per_iteration"] = r["iteration_s"] - r["rollout_s_per_iteration"]
  r["minibatch_updates_per_iteration"] = cfg.num_minibatches * cfg.num_updates_per_batch
  r["device"] = jax.devices()[0].device_kind
  r["backend"] = jax.default_backend()
  r["config"] = {
    k: getattr(cfg, k)
    for k in (
      "env",
      "num_envs",
      "batch_size",
      "num_minibatches",
      "num_updates_per_batch",
      "unroll_length",
      "network_dtype",
    )
  }
  r["config"].update(learner_options)
  with open(args.child, "w") as f:
    json.dump(r, f)
  return 0


def run_variant(name: str, args) -> dict:
  """Runs one variant in a fresh process (its own XLA flags and a whole device)."""
  env = dict(os.environ)
  if VARIANTS[name][2]:
    env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + " " + CMDBUF_FLAG).strip()
  with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as tmp:
    path = tmp.name
  cmd = [
    sys.executable,
    os.path.abspath(__file__),
    "--child",
    path,
    "--variant",
    name,
    "--env",
    args.env,
    "--iterations",
    str(args.iterations),
    "--repeats",
    str(args.repeats),
  ]
  cmd += ["--cpu-small"] if args.cpu_small else []
  cmd += ["--num-envs", str(args.num_envs)] if args.num_envs else []
  t0 = time.perf_counter()
  proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=args.variant_timeout)
  if proc.returncode != 0:
    err = (proc.stderr.strip().splitlines() or ["(no stderr)"])[-1]
    return {"error": f"exit {proc.returncode}: {err}"[:400], "wall_s": time.perf_counter() - t0}
  with open(path) as f:
    r = json.load(f)
  os.unlink(path)
  r["wall_s"] = time.perf_counter() - t0
  return r


def print_table(rows: dict) -> None:
  base = rows.get("baseline", {}).get("env_steps_per_s")
  print(
    f"{'variant':22s} {'env steps/s':>12s} {'vs base':>8s} {'iter ms':>8s} {'rollout ms':>10s} "
    f"{'updates ms':>10s} {'ms/update':>9s} {'compile s':>9s}"
  )
  for name, r in rows.items():
    if "error" in r:
      print(f"{name:22s} {r['error']}")
      continue
    n = r["minibatch_updates_per_iteration"]
    ratio = r["env_steps_per_s"] / base if base else float("nan")
    print(
      f"{name:22s} {r['env_steps_per_s']:12,.0f} {ratio:8.3f} {1e3 * r['iteration_s']:8.1f} "
      f"{1e3 * r['rollout_s_per_iteration']:10.1f} {1e3 * r['updates_s_per_iteration']:10.1f} "
      f"{1e3 * r['updates_s_per_iteration'] / n:9.3f} {r['compile_s']:9.1f}"
    )


def main(argv=None) -> int:
  p = argparse.ArgumentParser(
    description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
  )
  p.add_argument("--env", default="ant_direction")
  p.add_argument("--num-envs", type=int, default=0, help="0 = the env's preset")
  p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
  p.add_argument("--iterations", type=int, default=4, help="iterations per timed call")
  p.add_argument("--repeats", type=int, default=2, help="timed calls after compilation")
  p.add_argument("--variant-timeout", type=float, default=600.0, help="seconds per variant process")
  p.add_argument("--cpu-small", action="store_true", help="CI-sized: 64 envs, 4 minibatches")
  p.add_argument("--out", default=os.path.join(HERE, "results"))
  p.add_argument("--tag", default="")
  p.add_argument("--child", default=None, help=argparse.SUPPRESS)
  p.add_argument("--variant", default="baseline", help=argparse.SUPPRESS)
  args = p.parse_args(argv)
  if args.child:
    return child(args)
  if args.cpu_small:
    args.iterations, args.repeats = 1, 2

  rows: dict = {}
  meta = {
    "env": args.env,
    "time": time.strftime("%Y-%m-%d %H:%M:%S"),
    "iterations_per_call": args.iterations,
    "repeats": args.repeats,
    "base_xla_flags": os.environ.get("XLA_FLAGS", ""),
    "cmdbuf_flag": CMDBUF_FLAG,
  }
  os.makedirs(args.out, exist_ok=True)
  backend = None  # from the first variant that ran: it names the result file
  for name in args.variants:
    print(f"[{args.env}] {name} ...", flush=True)
    try:
      rows[name] = run_variant(name, args)
    except subprocess.TimeoutExpired:
      rows[name] = {"error": f"timed out after {args.variant_timeout:.0f} s"}
    r = rows[name]
    backend = backend or r.get("backend")
    path = os.path.join(
      args.out,
      f"update_path_{args.env}_{backend or 'failed'}{('_' + args.tag) if args.tag else ''}.json",
    )
    print(
      f"[{args.env}] {name}: "
      + (
        r["error"]
        if "error" in r
        else f"{r['env_steps_per_s']:,.0f} env steps/s on {r['device']}, compile {r['compile_s']:.1f}s"
      ),
      flush=True,
    )
    with open(path, "w") as f:  # after every variant, so a run cut off keeps what it measured
      json.dump({"meta": meta, "variants": rows}, f, indent=1)
  print_table(rows)
  return 0


if __name__ == "__main__":
  sys.exit(main())
