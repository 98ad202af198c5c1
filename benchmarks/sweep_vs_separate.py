"""A grid of seeds as one vmapped sweep against the same runs one after another, in one process.

    python benchmarks/sweep_vs_separate.py                  # GPU: 8 seeds x 512 envs, ant
    python benchmarks/sweep_vs_separate.py --seeds 2 --num-envs 32 --iterations 4   # CPU-sized

Both sides train the same config for the same seeds and steps with the pure trainer
(`make_train`): one program vmapped over the seeds, against one program called once per seed.
Reported: wall-clock with and without compilation, and the ratio a user of separate processes
would see (each of them compiles).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import jax
import numpy as np

import inforl_jax

from throughput import bench_config


def _timed(compile_fn, run_fn):
  """Seconds to compile, seconds to run (blocked on the result), and the result."""
  t0 = time.perf_counter()
  program = compile_fn()
  t1 = time.perf_counter()
  out = jax.block_until_ready(run_fn(program))
  return t1 - t0, time.perf_counter() - t1, out


def main(argv=None) -> int:
  p = argparse.ArgumentParser(
    description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
  )
  p.add_argument("--env", default="ant_direction")
  p.add_argument("--seeds", type=int, default=8)
  p.add_argument("--num-envs", type=int, default=512)
  p.add_argument("--iterations", type=int, default=20, help="iterations per run")
  p.add_argument(
    "--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
  )
  args = p.parse_args(argv)

  n = args.num_envs
  cfg = bench_config(args.env).replace(
    num_envs=n, batch_size=max(n // 2, 1), num_minibatches=8, eval_episodes=-1
  )
  cfg = cfg.replace(
    total_steps=args.iterations * cfg.steps_per_iteration,
    log_every=max(args.iterations // 4, 1),
    checkpoint_every=10**6,
  ).resolved()
  seeds = list(range(args.seeds))
  keys = jax.random.split(jax.random.PRNGKey(0), len(seeds))
  steps = cfg.num_iterations * cfg.steps_per_iteration
  print(
    f"device {jax.devices()[0].device_kind}: {args.env}, {len(seeds)} seeds x {n} envs, "
    f"{cfg.num_iterations} iterations of {cfg.steps_per_iteration:,} steps each",
    flush=True,
  )
  # The pure trainer on both sides (what `sweep` and `train` run, without their file output):
  # one program vmapped over the seeds against one program called once per seed. The separate
  # runs share their compilation here; as separate processes each would also compile.
  train = inforl_jax.make_train(cfg)

  sweep_compile, sweep_run, (_, m_sweep) = _timed(
    lambda: jax.jit(jax.vmap(train)).lower(keys).compile(), lambda grid: grid(keys)
  )
  sweep_wall = sweep_compile + sweep_run
  print(
    f"sweep:    {sweep_wall:7.1f}s wall ({sweep_compile:.1f}s compile), "
    f"{len(seeds) * steps / sweep_run:,.0f} env steps/s over the grid",
    flush=True,
  )
  sep_compile, sep_run, m_sep = _timed(
    lambda: jax.jit(train).lower(keys[0]).compile(), lambda one: [one(k)[1] for k in keys]
  )
  sep_wall = sep_compile + sep_run
  print(
    f"separate: {sep_wall:7.1f}s wall ({sep_compile:.1f}s compile), "
    f"{len(seeds) * steps / sep_run:,.0f} env steps/s one run at a time",
    flush=True,
  )
  ret = lambda m: float(np.nanmean(np.asarray(m["episode_return"])[-2:]))  # noqa: E731
  result = {
    "device": jax.devices()[0].device_kind,
    "backend": jax.default_backend(),
    "jax": jax.__version__,
    "env": args.env,
    "seeds": len(seeds),
    "num_envs": n,
    "iterations": cfg.num_iterations,
    "steps_per_run": steps,
    "sweep_wall_s": sweep_wall,
    "sweep_compile_s": sweep_compile,
    "sweep_run_s": sweep_run,
    "separate_wall_s": sep_wall,
    "separate_compile_s": sep_compile,
    "separate_run_s": sep_run,
    "wall_ratio_separate_over_sweep": sep_wall / sweep_wall,
    "run_ratio_separate_over_sweep": sep_run / sweep_run,
    "wall_ratio_if_each_separate_run_compiles": (sep_compile * len(seeds) + sep_run) / sweep_wall,
    "final_return_sweep": [
      ret(jax.tree.map(lambda x, i=i: x[i], m_sweep)) for i in range(len(seeds))
    ],
    "final_return_separate": [ret(m) for m in m_sep],
    "config": inforl_jax.training.config_to_json(cfg),
  }
  os.makedirs(args.out, exist_ok=True)
  path = os.path.join(args.out, f"sweep_vs_separate_{args.env}_{result['backend']}.json")
  with open(path, "w") as f:
    json.dump(result, f, indent=1)
  print(
    f"separate/sweep wall-clock: {result['wall_ratio_separate_over_sweep']:.2f}x "
    f"(training only {result['run_ratio_separate_over_sweep']:.2f}x; "
    f"{result['wall_ratio_if_each_separate_run_compiles']:.2f}x if every separate run "
    f"compiled, as separate processes do) -> {path}",
    flush=True,
  )
  return 0


if __name__ == "__main__":
  sys.exit(main())
