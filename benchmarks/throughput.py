"""Training throughput: raw MJX env stepping vs Brax's PPO vs our InfoRL trainer.

All measurements run in this one process, on the same device, with the same env instance,
num_envs, unroll length, batch, minibatches, epochs and network sizes:

  raw     vmapped env.step with random actions inside lax.scan (the ceiling)
  brax    brax.training.agents.ppo.train on the same env (jax >= 0.10 shim, see below)
  ours0   inforl_jax with posterior_weight = 0 (plain PPO)
  ours    inforl_jax with the default posterior weight (InfoRL)

With `--physics jax warp`, raw, ours0 and ours run again on MuJoCo Warp physics (`raw_warp`,
`ours0_warp`, `ours_warp`); Brax's PPO runs on Brax's own env (MJX's JAX implementation).

Env-steps/s are measured after compilation; compile time is the first call's extra time.
Peak device memory is the process-wide high-water mark after each phase (phases run in the
order above, so it is cumulative), plus the compiled program's own temp+argument bytes for the
phases whose program we hold (raw, ours).

    python benchmarks/throughput.py --env ant_direction --num-envs 4096
    python benchmarks/throughput.py --env ant_direction --scaling 512 1024 2048 4096 8192 16384
    python benchmarks/throughput.py --env ant_direction humanoid_speed --num-envs 4096 16384 \
        --physics jax warp
    python benchmarks/throughput.py --cpu-small     # CI-sized: a few minutes on 2 cores
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import envs_mjx  # noqa: F401  (sets CPU XLA flags before jax starts)
import inforl_jax
from envs_mjx.physics import IMPLEMENTATIONS
from inforl_jax.learner import Hyper
from inforl_jax.presets import brax_preset
from inforl_jax.sweep import program_bytes
from inforl_jax.wrapper import strong_types

_T0 = time.perf_counter()  # the process's start, for the elapsed time in progress lines


def _install_brax_shim() -> None:
  """brax.training 0.14.2 calls `jax.device_put_replicated`, removed in jax 0.10. Benchmark-only
  replacement with the same meaning: stack one copy per device along a new leading axis and
  shard that axis over the devices."""
  if hasattr(jax, "device_put_replicated"):
    return
  from jax.sharding import Mesh, NamedSharding, PartitionSpec

  def device_put_replicated(x, devices):
    sharding = NamedSharding(Mesh(np.array(devices), ("d",)), PartitionSpec("d"))
    return jax.tree.map(lambda a: jax.device_put(jnp.stack([a] * len(devices)), sharding), x)

  jax.device_put_replicated = device_put_replicated


def _peak_bytes() -> int | None:
  stats = jax.devices()[0].memory_stats() or {}
  return stats.get("peak_bytes_in_use")


def _block(x):
  return jax.block_until_ready(x)


def random_action_steps(env, num_envs: int, steps: int):
  """`run(state, key) -> state`: `steps` vmapped `env.step`s of `num_envs` envs with uniform
  random actions, as one `lax.scan` (the bare physics, unjitted)."""

  def run(state, key):
    def body(s, k):
      a = jax.random.uniform(k, (num_envs, env.action_size), minval=-1, maxval=1)
      return jax.vmap(env.step)(s, a), ()

    return jax.lax.scan(body, state, jax.random.split(key, steps))[0]

  return run


def bench_raw(env, num_envs: int, unroll: int, repeats: int) -> dict:
  """Env steps/s of vmapped `env.step` with uniform random actions, `unroll` steps per call."""
  reset = jax.jit(jax.vmap(env.reset))
  run = random_action_steps(env, num_envs, unroll)
  state = strong_types(_block(reset(jax.random.split(jax.random.PRNGKey(0), num_envs))))
  t0 = time.perf_counter()
  compiled = jax.jit(run, donate_argnums=0).lower(state, jax.random.PRNGKey(1)).compile()
  state = _block(compiled(state, jax.random.PRNGKey(1)))
  compile_s = time.perf_counter() - t0
  t0 = time.perf_counter()
  for i in range(repeats):
    state = compiled(state, jax.random.PRNGKey(2 + i))
  _block(state)
  dt = time.perf_counter() - t0
  return {
    "env_steps_per_s": repeats * unroll * num_envs / dt,
    "compile_s": compile_s,
    "program_bytes": program_bytes(compiled),
    "peak_bytes": _peak_bytes(),
  }


def bench_ours(
  cfg: inforl_jax.Config, iterations: int, repeats: int, stages: bool = False, **learner_options
) -> dict:
  """Env steps/s of our jitted chunk of `iterations` PPO+posterior iterations; with `stages`,
  also the time of one iteration's rollout alone (the rest of the iteration is GAE, posterior
  rewards and the minibatch epochs). `learner_options` go to `make_learner`."""
  learner = inforl_jax.make_learner(cfg, **learner_options)
  hyper = Hyper.from_config(learner.config)
  ts = jax.jit(learner.init)(jax.random.PRNGKey(0))
  run = jax.jit(lambda ts, k: learner.run(ts, k, hyper, iterations), donate_argnums=0)
  t0 = time.perf_counter()
  compiled = run.lower(ts, jax.random.PRNGKey(1)).compile()
  ts, _ = _block(compiled(ts, jax.random.PRNGKey(1)))
  first = time.perf_counter() - t0
  t0 = time.perf_counter()
  for i in range(repeats):
    ts, metrics = compiled(ts, jax.random.PRNGKey(2 + i))
  _block(ts)
  dt = time.perf_counter() - t0
  steps = repeats * iterations * cfg.steps_per_iteration
  per_call = dt / repeats
  out = {
    "env_steps_per_s": steps / dt,
    "compile_s": max(first - per_call, 0.0),
    "program_bytes": program_bytes(compiled),
    "peak_bytes": _peak_bytes(),
    "final_policy_loss": float(np.asarray(metrics["policy_loss"])[-1]),
  }
  if stages:
    rollout = jax.jit(lambda ts, k: learner.rollout(ts, k)[1])  # all of it, so none is pruned
    _block(rollout(ts, jax.random.PRNGKey(0)))
    t0 = time.perf_counter()
    for i in range(repeats):
      r = rollout(ts, jax.random.PRNGKey(1 + i))
    _block(r)
    per_iteration = per_call / iterations
    out["rollout_s_per_iteration"] = (time.perf_counter() - t0) / repeats
    out["iteration_s"] = per_iteration
    out["rollout_fraction"] = out["rollout_s_per_iteration"] / per_iteration
  return out


def bench_brax(env, cfg: inforl_jax.Config, iterations: int, epochs: int = 3) -> dict:
  """Brax PPO on the same env and batch shape: `epochs` epochs of `iterations` iterations each;
  the last epoch's steps/s (Brax's own `training/sps`). Brax's second epoch recompiles its
  training step (its wrappers' reset and step states differ in weak types), so the first two
  epochs include compilation and only epochs after them are timed."""
  _install_brax_shim()
  from brax.training.agents.ppo import networks as ppo_networks
  from brax.training.agents.ppo import train as ppo

  seen: list[tuple[int, dict]] = []
  steps_per_epoch = iterations * cfg.steps_per_iteration
  make_net = lambda *a, **k: ppo_networks.make_ppo_networks(  # noqa: E731
    *a, policy_hidden_layer_sizes=cfg.policy_hidden, value_hidden_layer_sizes=cfg.value_hidden, **k
  )
  t0 = time.perf_counter()
  ppo.train(
    environment=env,
    num_timesteps=epochs * steps_per_epoch,
    num_evals=epochs + 1,
    run_evals=False,
    num_envs=cfg.num_envs,
    episode_length=cfg.episode_length,
    unroll_length=cfg.unroll_length,
    batch_size=cfg.batch_size,
    num_minibatches=cfg.num_minibatches,
    num_updates_per_batch=cfg.num_updates_per_batch,
    learning_rate=cfg.learning_rate,
    entropy_cost=cfg.entropy_cost,
    discounting=cfg.discounting,
    reward_scaling=cfg.reward_scaling,
    normalize_observations=True,
    max_grad_norm=cfg.max_grad_norm,
    network_factory=make_net,
    seed=0,
    progress_fn=lambda step, m: seen.append((step, dict(m))),
  )
  wall = time.perf_counter() - t0
  sps = [float(m["training/sps"]) for _, m in seen if "training/sps" in m]
  epoch_s = steps_per_epoch / sps[-1] if sps else float("nan")
  return {
    "env_steps_per_s": sps[-1] if sps else float("nan"),
    "compile_s": max(wall - epochs * epoch_s, 0.0),
    "peak_bytes": _peak_bytes(),
    "sps_per_epoch": sps,
  }


def bench_config(env_name: str) -> inforl_jax.Config:
  """The config every benchmark starts from: on a GPU Brax's PPO settings (4096 envs for Ant),
  on a CPU the recipe's batch (128 envs); the paper's posterior on both."""
  if jax.default_backend() == "gpu":
    return inforl_jax.Config(env=env_name, **brax_preset(env_name))
  return inforl_jax.config_for(env_name, "paper")


def run_one(env_name: str, num_envs: int, args, save=lambda row: None) -> dict:
  base = bench_config(env_name)
  cfg = base.replace(num_envs=num_envs, log_every=1)
  if args.batch_size:
    cfg = cfg.replace(batch_size=args.batch_size)
  if args.num_minibatches:
    cfg = cfg.replace(num_minibatches=args.num_minibatches)
  if cfg.batch_size * cfg.num_minibatches % num_envs:
    # keep Brax's rule (segments divisible by envs) while scaling envs: one unroll per iteration
    cfg = cfg.replace(batch_size=num_envs // cfg.num_minibatches)
  cfg = cfg.resolved()
  row: dict = {"env": env_name, "num_envs": num_envs, "config": dataclasses.asdict(cfg)}
  # Brax's PPO runs once, on JAX physics, whichever implementations are measured.
  phases = [
    (p, impl)
    for impl in args.physics
    for p in ("raw", "brax", "ours0", "ours")
    if p not in args.skip and not (p == "brax" and impl != "jax")
  ]
  if "brax" not in args.skip and "jax" not in args.physics:
    phases.insert(0, ("brax", "jax"))
  envs: dict = {}

  def env_of(impl: str):
    """One env instance per physics, shared by its phases (Brax's PPO steps JAX's)."""
    if impl not in envs:
      envs[impl] = envs_mjx.make(env_name, physics=impl, worlds=num_envs)
    return envs[impl]

  for phase, impl in phases:
    key = phase if impl == "jax" else f"{phase}_{impl}"
    print(f"[{env_name} x{num_envs}] {key} ...", flush=True)
    icfg = cfg.replace(physics=impl)
    if phase == "raw":
      row[key] = bench_raw(
        env_of(impl), num_envs, cfg.unroll_length * cfg.num_unrolls, args.repeats
      )
    elif phase == "brax":
      try:
        row[key] = bench_brax(env_of("jax"), cfg, args.iterations)
      except Exception as e:  # report, don't lose the other phases
        row[key] = {"error": f"{type(e).__name__}: {e}"[:500]}
    elif phase == "ours0":
      row[key] = bench_ours(icfg.replace(posterior_weight=0.0), args.iterations, args.repeats)
    else:
      row[key] = bench_ours(icfg, args.iterations, args.repeats, stages=True)
    r = row[key]
    print(
      f"[{env_name} x{num_envs}] {key} (at {time.perf_counter() - _T0:.0f} s): "
      f"{r.get('env_steps_per_s', float('nan')):,.0f} "
      f"env steps/s, compile {r.get('compile_s', float('nan')):.1f}s"
      + (f", {r['error']}" if "error" in r else "")
      + (
        f"; rollout {r['rollout_fraction']:.0%} of an iteration" if "rollout_fraction" in r else ""
      ),
      flush=True,
    )
    save(row)  # after every phase, so that a run killed at its time limit keeps what it measured
  add_ratios(row)
  return row


def add_ratios(row: dict) -> None:
  """ours/brax, ours0/brax and ours/raw for the phases of `row` that were measured."""
  sps = {p: row[p].get("env_steps_per_s") for p in ("raw", "brax", "ours0", "ours") if p in row}
  if sps.get("ours") and sps.get("brax"):
    row["ours_over_brax"] = sps["ours"] / sps["brax"]
    row["ours0_over_brax"] = sps.get("ours0", float("nan")) / sps["brax"]
  if sps.get("ours") and sps.get("raw"):
    row["ours_over_raw"] = sps["ours"] / sps["raw"]
  warp = {p: (row.get(p) or {}).get("env_steps_per_s") for p in ("raw_warp", "ours_warp")}
  if warp["ours_warp"] and sps.get("brax"):
    row["ours_warp_over_brax"] = warp["ours_warp"] / sps["brax"]
  if warp["ours_warp"] and warp["raw_warp"]:
    row["ours_warp_over_raw_warp"] = warp["ours_warp"] / warp["raw_warp"]


def print_table(rows: list[dict]) -> None:
  hdr = (
    f"{'env':16s} {'envs':>6s} {'physics':>7s} {'raw sps':>10s} {'brax sps':>10s} "
    f"{'ours0 sps':>10s} {'ours sps':>10s} {'ours/brax':>9s} {'ours/raw':>8s} "
    f"{'compile ours':>12s} {'compile brax':>12s} {'peak MiB':>9s}"
  )
  print(hdr)
  for r in rows:
    for impl in ("jax", "warp"):
      sfx = "" if impl == "jax" else "_warp"
      if impl == "warp" and f"ours{sfx}" not in r and f"raw{sfx}" not in r:
        continue

      def g(p, k="env_steps_per_s", r=r):
        return (r.get(p) or {}).get(k, float("nan"))

      peaks = [g(p, "peak_bytes") for p in (f"raw{sfx}", "brax", f"ours0{sfx}", f"ours{sfx}")]
      peak = max([v for v in peaks if isinstance(v, int | float) and v == v] or [float("nan")])
      raw, ours = g(f"raw{sfx}"), g(f"ours{sfx}")
      print(
        f"{r['env']:16s} {r['num_envs']:6d} {impl:>7s} {raw:10.0f} {g('brax'):10.0f} "
        f"{g(f'ours0{sfx}'):10.0f} {ours:10.0f} {ours / g('brax'):9.2f} {ours / raw:8.2f} "
        f"{g(f'ours{sfx}', 'compile_s'):12.1f} {g('brax', 'compile_s'):12.1f} "
        f"{peak / 2**20:9.0f}"
      )


def plot_scaling(rows: list[dict], path: str, device: str) -> None:
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  fig, ax = plt.subplots(figsize=(6, 4))
  for phase, label in (
    ("raw", "raw MJX step"),
    ("brax", "Brax PPO"),
    ("ours0", "ours, lambda=0"),
    ("ours", "ours, InfoRL"),
  ):
    xs = [r["num_envs"] for r in rows if phase in r and "env_steps_per_s" in r[phase]]
    ys = [r[phase]["env_steps_per_s"] for r in rows if phase in r and "env_steps_per_s" in r[phase]]
    if xs:
      ax.plot(xs, ys, "o-", label=label)
  ax.set_xscale("log", base=2)
  ax.set_yscale("log")
  ax.set_xlabel("parallel envs")
  ax.set_ylabel("env steps / s (after compile)")
  ax.set_title(f"{rows[0]['env']} on {device}")
  ax.grid(True, which="both", alpha=0.3)
  ax.legend()
  fig.tight_layout()
  fig.savefig(path, dpi=120)


def main(argv=None) -> int:
  p = argparse.ArgumentParser(
    description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
  )
  p.add_argument("--env", nargs="+", default=["ant_direction"])
  p.add_argument("--num-envs", type=int, nargs="+", default=None)
  p.add_argument(
    "--scaling", type=int, nargs="+", default=None, help="num_envs sweep; writes a plot per env"
  )
  p.add_argument("--iterations", type=int, default=4, help="iterations per timed call")
  p.add_argument("--repeats", type=int, default=2, help="timed calls after compilation")
  p.add_argument("--batch-size", type=int, default=0)
  p.add_argument("--num-minibatches", type=int, default=0)
  p.add_argument("--skip", nargs="*", default=[], choices=["raw", "brax", "ours0", "ours"])
  p.add_argument(
    "--physics",
    nargs="+",
    default=["jax"],
    choices=IMPLEMENTATIONS,
    help="implementations of raw, ours0 and ours (Brax's PPO runs on JAX physics)",
  )
  p.add_argument(
    "--cpu-small",
    action="store_true",
    help="CI-sized run: 64 envs, small batch, 1 iteration per call",
  )
  p.add_argument(
    "--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
  )
  p.add_argument("--tag", default="", help="suffix for the result file names")
  p.add_argument(
    "--plot-from",
    metavar="JSON",
    default=None,
    help="only redraw the scaling plot (next to JSON) from a saved result, e.g. one "
    "whose run was cut off before its own plot",
  )
  args = p.parse_args(argv)
  if args.plot_from:
    with open(args.plot_from) as f:
      saved = json.load(f)
    rows = [
      r for r in saved["rows"] if any("env_steps_per_s" in r.get(k, {}) for k in ("raw", "ours"))
    ]
    for r in rows:  # a row's ratios are written only when its last phase ends
      add_ratios(r)
    name = (
      os.path.basename(args.plot_from).replace("throughput_", "scaling_").replace(".json", ".png")
    )
    plot_scaling(rows, os.path.join(os.path.dirname(args.plot_from), name), saved["meta"]["device"])
    print_table(rows)
    return 0
  if args.cpu_small:
    args.num_envs = args.num_envs or [64]
    args.batch_size = args.batch_size or 64
    args.num_minibatches = args.num_minibatches or 4
    args.iterations, args.repeats = 1, 2
  sizes = args.scaling or args.num_envs or [4096 if jax.default_backend() == "gpu" else 128]

  import brax
  import mujoco

  meta = {
    "device": jax.devices()[0].device_kind,
    "backend": jax.default_backend(),
    "jax": jax.__version__,
    "brax": brax.__version__,
    "mujoco": mujoco.__version__,
    "python": platform.python_version(),
    "xla_flags": os.environ.get("XLA_FLAGS", ""),
    "iterations_per_call": args.iterations,
    "repeats": args.repeats,
    "time": time.strftime("%Y-%m-%d %H:%M:%S"),
  }
  print(
    f"device: {meta['device']} ({meta['backend']}), jax {meta['jax']}, brax {meta['brax']}, "
    f"mujoco {meta['mujoco']}",
    flush=True,
  )
  os.makedirs(args.out, exist_ok=True)
  all_rows = []
  for env_name in args.env:
    tag = f"{env_name}_{meta['backend']}{('_' + args.tag) if args.tag else ''}"
    rows: list[dict] = []

    def save(row, rows=rows, tag=tag):
      with open(os.path.join(args.out, f"throughput_{tag}.json"), "w") as f:
        json.dump({"meta": meta, "rows": rows + [row]}, f, indent=1)

    for n in sizes:
      rows.append(run_one(env_name, n, args, save))
    all_rows += rows
    if len(rows) > 1:
      plot_scaling(rows, os.path.join(args.out, f"scaling_{tag}.png"), meta["device"])
  print_table(all_rows)
  return 0


if __name__ == "__main__":
  sys.exit(main())
