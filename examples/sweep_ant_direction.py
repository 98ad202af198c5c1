"""A seed x lambda sweep on ant_direction with `inforl_jax.sweep`: one compiled program for the
whole grid, one run directory per point, and a table + plot of the final metrics.

    python examples/sweep_ant_direction.py           # GPU: 2 seeds x lambda {0, 1, 5}, preset
    python examples/sweep_ant_direction.py --small   # CPU-sized: 2 seeds x lambda {0, 1}, 32 envs

Each point's directory can then be evaluated on its own:
    python -m inforl_jax.evaluate runs/ant-sweep/s0-pw1
"""

import argparse
import os

import inforl_jax


def main() -> None:
  p = argparse.ArgumentParser(
    description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
  )
  p.add_argument("--small", action="store_true", help="a few minutes on a CPU")
  p.add_argument("--out", default="runs")
  p.add_argument("--name", default="ant-sweep")
  args = p.parse_args()
  if args.small:
    cfg = inforl_jax.config_for(
      "ant_direction",
      "cpu",
      num_envs=32,
      batch_size=32,
      num_minibatches=4,
      total_steps=32 * 4 * 10 * 6,
      log_every=2,
    )
    weights = [0.0, 1.0]
  else:
    cfg = inforl_jax.config_for("ant_direction")
    weights = [0.0, 1.0, 5.0]
  rows = inforl_jax.sweep(cfg, seeds=[0, 1], posterior_weight=weights, out=args.out, name=args.name)
  print(f"\n{'seed':>4} {'lambda':>6} {'return':>9} {'post. acc':>9} {'steps/s':>9}")
  for r in rows:
    print(
      f"{r['seed']:>4} {r['posterior_weight']:>6g} {r['episode_return']:>9.1f} "
      f"{r['posterior_accuracy']:>9.3f} {r['steps_per_second']:>9.0f}"
    )
  print(f"\ntable and plot: {os.path.join(args.out, args.name)}/sweep.csv, sweep.png")


if __name__ == "__main__":
  main()
