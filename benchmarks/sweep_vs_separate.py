"""A grid of seeds as one vmapped sweep against the same runs one after another, in one process.

    python benchmarks/sweep_vs_separate.py                  # GPU: 8 seeds x 512 envs, ant
    python benchmarks/sweep_vs_separate.py --seeds 2 --num-envs 32 --iterations 4   # CPU-sized

Both sides train the same configs (same seeds, same steps) and write ordinary run directories;
wall-clock includes compilation, as it would for a user (each separate run compiles its own
program). Also reported: the steady env-steps/s after compilation, summed over the grid.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402

import inforl_jax  # noqa: E402


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--env", default="ant_direction")
  p.add_argument("--seeds", type=int, default=8)
  p.add_argument("--num-envs", type=int, default=512)
  p.add_argument("--iterations", type=int, default=20, help="iterations per run")
  p.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results"))
  args = p.parse_args(argv)

  n = args.num_envs
  device = "gpu" if jax.default_backend() == "gpu" else "cpu"
  cfg = inforl_jax.config_for(args.env, device, num_envs=n, batch_size=max(n // 2, 1),
                              num_minibatches=8, eval_episodes=-1)
  cfg = cfg.replace(total_steps=args.iterations * cfg.steps_per_iteration,
                    log_every=max(args.iterations // 4, 1), checkpoint_every=10**6).resolved()
  work = tempfile.mkdtemp(prefix="sweep_vs_separate_")
  seeds = list(range(args.seeds))
  print(f"device {jax.devices()[0].device_kind}: {args.env}, {len(seeds)} seeds x {n} envs, "
        f"{cfg.num_iterations} iterations of {cfg.steps_per_iteration:,} steps each", flush=True)

  t0 = time.perf_counter()
  rows = inforl_jax.sweep(cfg, seeds=seeds, out=work, name="sweep", quiet=True)
  sweep_wall = time.perf_counter() - t0
  sweep_sps = sum(r["steps_per_second"] for r in rows)
  print(f"sweep:    {sweep_wall:7.1f}s wall, {sweep_sps:,.0f} steady env steps/s over the grid",
        flush=True)

  t0 = time.perf_counter()
  separate = []
  for s in seeds:
    summary = inforl_jax.train(cfg.replace(seed=s, out=work, run_name=f"sep{s}"), quiet=True,
                               evaluate=False)
    separate.append(summary["final"])
  sep_wall = time.perf_counter() - t0
  sep_sps = sum(r["steps_per_second"] for r in separate) / len(separate)
  print(f"separate: {sep_wall:7.1f}s wall, {sep_sps:,.0f} steady env steps/s (one run at a time)",
        flush=True)

  result = {"device": jax.devices()[0].device_kind, "backend": jax.default_backend(),
            "jax": jax.__version__, "env": args.env, "seeds": len(seeds), "num_envs": n,
            "iterations": cfg.num_iterations, "steps_per_run": cfg.num_iterations * cfg.steps_per_iteration,
            "sweep_wall_s": sweep_wall, "separate_wall_s": sep_wall,
            "wall_ratio_separate_over_sweep": sep_wall / sweep_wall,
            "sweep_steady_steps_per_s": sweep_sps, "separate_steady_steps_per_s": sep_sps,
            "steady_ratio": sweep_sps / sep_sps,
            "final_return_sweep": [r["episode_return"] for r in rows],
            "final_return_separate": [r["episode_return"] for r in separate],
            "config": inforl_jax.training.config_to_json(cfg)}
  os.makedirs(args.out, exist_ok=True)
  path = os.path.join(args.out, f"sweep_vs_separate_{args.env}_{result['backend']}.json")
  with open(path, "w") as f:
    json.dump(result, f, indent=1)
  print(f"separate/sweep wall-clock: {result['wall_ratio_separate_over_sweep']:.2f}x; steady "
        f"throughput sweep/separate: {result['steady_ratio']:.2f}x  -> {path}", flush=True)
  return 0


if __name__ == "__main__":
  sys.exit(main())
