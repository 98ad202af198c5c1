"""Grid sweeps over seeds and traced hyperparameters as one vmapped program.

    rows = inforl_jax.sweep(cfg, seeds=range(4), posterior_weight=[0.0, 0.5, 1.0])

Every grid point (seed x lambda x learning rate x ...) is a full training run of `cfg`'s shape;
the points are stacked on a leading axis and trained together by `jax.vmap` of the same
iteration that `train` jits, with lambda, the learning rates and the entropy cost as traced
values (`Hyper`), so the grid compiles once. A point's keys come from its seed exactly as in
`train`, so each row equals the separate run with that seed and those values.

If the whole grid does not fit in device memory, it is cut into groups that do (judged from the
compiled program's own memory analysis); a short last group is padded with copies of its last
point so that every group reuses one compiled program.

Written under `<out>/<name>/`: one ordinary run directory per point (config.json,
metrics.jsonl, tb/, checkpoints/: `inforl_jax.evaluate` works on each), and `sweep.csv`,
`sweep.json` and `sweep.png` with one row per point.

A sweep stopped by SIGTERM (a time limit) continues as one program again:
`resume_sweep(sweep_dir)`, or `python -m inforl_jax.sweep --resume SWEEP_DIR`.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Iterable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from matplotlib.figure import Figure

from inforl_jax import checkpoint, cli, evaluation, parallel, rundir
from inforl_jax.config import Config, ConfigError
from inforl_jax.learner import Hyper, Learner, make_learner
from inforl_jax.logger import err, eta_seconds, format_duration
from inforl_jax.training import (
  chunk_iterations,
  host_loop,
  resumable,
  run_keys,
  total_iterations,
  warm_start,
  warm_start_record,
)

TABLE_FILE = "sweep.json"
"""The sweep directory's table, written when the sweep ends or stops: it marks a used name."""

SWEPT = ("posterior_weight", "learning_rate", "posterior_learning_rate", "entropy_cost")
"""Config fields a sweep may vary besides the seed (the traced fields of `Hyper`)."""

_SHORT = {
  "seed": "s",
  "posterior_weight": "pw",
  "learning_rate": "lr",
  "posterior_learning_rate": "plr",
  "entropy_cost": "ent",
}


def grid_points(
  config: Config, seeds: Iterable[int], **values: Sequence[float] | None
) -> list[Config]:
  """The grid as one config per point: seeds outermost, then the fields in `SWEPT` order."""
  unknown = set(values) - set(SWEPT)
  if unknown:
    raise ConfigError(
      f"cannot sweep {sorted(unknown)}: sweepable fields are seeds and "
      f"{', '.join(SWEPT)} (others change the compiled program: run them "
      f"separately)"
    )
  axes = {"seed": [int(s) for s in seeds]}
  for name in SWEPT:
    v = values.get(name)
    if v is not None:
      axes[name] = [float(x) for x in (v if isinstance(v, Iterable) else [v])]
  for name, v in axes.items():
    if not v:
      raise ConfigError(f"sweep over {name}: empty list of values")
  points = [
    config.replace(**dict(zip(axes, combo, strict=True)))
    for combo in itertools.product(*axes.values())
  ]
  for p in points:
    p.validate()
  return points


def point_name(point: Config, varying: Sequence[str]) -> str:
  return "-".join(f"{_SHORT[k]}{getattr(point, k):g}" for k in varying) or "s0"


def _available_bytes() -> float:
  dev = jax.local_devices()[0]
  stats = dev.memory_stats() or {}
  if "bytes_limit" in stats:
    return float(stats["bytes_limit"] - stats.get("bytes_in_use", 0))
  return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")) / 2


def program_bytes(compiled) -> float | None:
  """Temp + argument + output bytes of a compiled program (None where the backend can't say)."""
  try:
    m = compiled.memory_analysis()
    return float(m.temp_size_in_bytes + m.argument_size_in_bytes + m.output_size_in_bytes)
  except Exception:  # not every backend reports it
    return None


def sweep(
  config: Config,
  *,
  seeds: Iterable[int] = (0,),
  posterior_weight: Sequence[float] | None = None,
  learning_rate: Sequence[float] | None = None,
  posterior_learning_rate: Sequence[float] | None = None,
  entropy_cost: Sequence[float] | None = None,
  out: str | None = None,
  name: str = "",
  max_parallel: int = 0,
  memory_fraction: float = 0.8,
  evaluate: bool = False,
  quiet: bool = False,
) -> list[dict]:
  """Trains every point of the grid; returns one row per point (the sweep table).

  `max_parallel` caps the points trained at once (0 = as many as fit in `memory_fraction` of
  the free device memory). `evaluate=True` also runs `inforl_jax.evaluate` on every point.
  Rows: the swept values, final `episode_return` / `episode_length`, `posterior_accuracy`
  (rollout) and `posterior_loss` (MSE for continuous codes, cross-entropy for categorical),
  `steps_per_second` of that point and of its whole group, wall time, and its run directory.
  A sweep stopped early (SIGTERM) continues with `resume_sweep`.
  """
  base = config.resolved()
  points = grid_points(
    base,
    seeds,
    posterior_weight=posterior_weight,
    learning_rate=learning_rate,
    posterior_learning_rate=posterior_learning_rate,
    entropy_cost=entropy_cost,
  )
  sweep_dir = os.path.join(
    out or base.out, name or f"{base.env}-sweep-{time.strftime('%Y%m%d-%H%M%S')}"
  )
  return sweep_points(
    points,
    sweep_dir,
    max_parallel=max_parallel,
    memory_fraction=memory_fraction,
    evaluate=evaluate,
    quiet=quiet,
  )


def sweep_points(
  points: Sequence[Config],
  sweep_dir: str,
  *,
  max_parallel: int = 0,
  memory_fraction: float = 0.8,
  evaluate: bool = False,
  quiet: bool = False,
) -> list[dict]:
  """Trains `points`, configs that differ only in the seed and the fields of `SWEPT` (any set
  of them, not only a grid), as one vmapped program into `sweep_dir/<point name>/`; returns the
  sweep table (see `sweep`)."""
  points = [p.resolved() for p in points]
  _check_one_program(points, sweep_dir)
  base = points[0]
  parallel.select_device(base.device)
  refuse_existing(sweep_dir)
  varying = ["seed"] + [k for k in SWEPT if len({getattr(p, k) for p in points}) > 1]
  run_dirs = [os.path.join(sweep_dir, point_name(p, varying)) for p in points]
  if len(set(run_dirs)) != len(run_dirs):
    raise ConfigError("the grid has repeated points (a value listed twice)")
  return _train_points(
    base,
    points,
    run_dirs,
    varying,
    sweep_dir,
    resumed_at=None,
    max_parallel=max_parallel,
    memory_fraction=memory_fraction,
    evaluate=evaluate,
    quiet=quiet,
  )


def refuse_existing(sweep_dir: str) -> None:
  """ConfigError if `sweep_dir` already holds a sweep (its table), before anything is written."""
  if os.path.exists(os.path.join(sweep_dir, TABLE_FILE)):
    raise ConfigError(f"{sweep_dir} already holds a sweep: pick another name")


def _check_one_program(points: Sequence[Config], where: str) -> None:
  swept = ("seed", *SWEPT)
  if len({p.replace(**{k: getattr(points[0], k) for k in swept}) for p in points}) > 1:
    raise ConfigError(
      f"{where}: the points differ in more than {', '.join(swept)}, so they cannot share one "
      f"program; train them one by one with train.py"
    )


def resume_sweep(
  sweep_dir: str,
  *,
  total_steps: int | None = None,
  max_parallel: int = 0,
  memory_fraction: float = 0.8,
  evaluate: bool = False,
  quiet: bool = False,
) -> list[dict]:
  """Continues every point of a sweep directory from its last checkpoint, trained together as in
  `sweep` (one vmapped program), to the saved budget or `total_steps`; returns the sweep table.

  Each point restarts exactly as `train(resume=...)` restarts it alone (same env reset key,
  same loop key), so a resumed sweep equals its points resumed one by one, at a fraction of the
  device time (separate processes on one GPU lose the vmap). The points must stand at the same
  iteration, as a sweep stopped by SIGTERM leaves them.
  """
  if not os.path.isdir(sweep_dir):
    raise ConfigError(f"--resume {sweep_dir}: no such directory")
  run_dirs = sorted(
    os.path.join(sweep_dir, d)
    for d in os.listdir(sweep_dir)
    if rundir.is_run_dir(os.path.join(sweep_dir, d))
  )
  if not run_dirs:
    raise ConfigError(
      f"--resume {sweep_dir}: no point directories (with config.json) there, "
      f"so not a sweep directory"
    )
  # Every point is checked as `train(resume=...)` checks a run; nothing is written until all pass.
  points, iterations, changed = zip(
    *(resumable(d, total_steps=total_steps) for d in run_dirs), strict=True
  )
  _check_one_program(points, f"--resume {sweep_dir}")
  if len(set(iterations)) > 1:
    at = ", ".join(f"{os.path.basename(d)} {i}" for d, i in zip(run_dirs, iterations, strict=True))
    raise ConfigError(
      f"the points stand at different iterations ({at}), so they cannot be "
      f"resumed as one program; resume them one by one with train.py --resume"
    )
  for d, p, c in zip(run_dirs, points, changed, strict=True):
    if c:
      rundir.write_config(d, p)
  varying = ["seed"] + [k for k in SWEPT if len({getattr(p, k) for p in points}) > 1]
  base = points[0]
  parallel.select_device(base.device)
  if iterations[0] >= total_iterations(base):
    return _finished_points(
      base, list(points), run_dirs, varying, sweep_dir, iterations[0], evaluate, quiet
    )
  return _train_points(
    base,
    list(points),
    run_dirs,
    varying,
    sweep_dir,
    resumed_at=iterations[0],
    max_parallel=max_parallel,
    memory_fraction=memory_fraction,
    evaluate=evaluate,
    quiet=quiet,
  )


def _finished_points(
  base: Config,
  points: list[Config],
  run_dirs: list[str],
  varying: list[str],
  sweep_dir: str,
  at: int,
  evaluate: bool,
  quiet: bool,
) -> list[dict]:
  """The table of a sweep resumed at its end (e.g. its evaluation was cut off): each point's last
  logged row and (`evaluate`) its evaluation from its last checkpoint. Nothing is left to train,
  so the training program is not compiled; one learner serves every point's evaluation, as after
  training."""
  if not quiet:
    print(
      f"sweep {sweep_dir}: {len(points)} points at their end (iteration {at}); nothing to "
      f"train{', evaluating' if evaluate else ''}",
      flush=True,
    )
  learner = make_learner(base, data_parallel=False)
  template = jax.eval_shape(learner.init, jax.random.PRNGKey(0))
  rows: list[dict] = []
  for point, run_dir in zip(points, run_dirs, strict=True):
    logged = [r for r in rundir.read_metrics(run_dir) if r["iteration"] <= at]
    rows.append(
      _row(point, varying, logged[-1] if logged else {}, run_dir, 0.0, len(points), len(points))
    )
    if evaluate and base.eval_episodes >= 0:
      ts = checkpoint.restore(rundir.checkpoints(run_dir), template, step=at).replace(env_state=())
      rows[-1]["evaluation"] = _evaluate_point(point, run_dir, learner, ts)
  if parallel.is_main_process():
    write_table(sweep_dir, rows, varying)
  return rows


def _train_points(
  base: Config,
  points: list[Config],
  run_dirs: list[str],
  varying: list[str],
  sweep_dir: str,
  *,
  resumed_at: int | None,
  max_parallel: int,
  memory_fraction: float,
  evaluate: bool,
  quiet: bool,
) -> list[dict]:
  """Trains `points` (configs of `base`'s shape) in groups that fit, from fresh initial states or
  (`resumed_at`: the iteration) from each point's checkpoint; writes the sweep table."""
  learners: dict[int, Learner] = {}

  def learner_for(g: int) -> Learner:
    """The learner of a group of `g` points (Warp: room for their g * num_envs worlds)."""
    key = g if base.physics == "warp" else 0
    if key not in learners:
      learners[key] = make_learner(base, worlds=g * base.num_envs)
    return learners[key]

  g = min(len(points), max_parallel or len(points))  # the largest group, cut below if need be
  learner = learner_for(g)
  # A bad source fails here, before the group is compiled.
  source, warm = warm_start(base) if resumed_at is None and base.init_from else (None, None)
  par = learner.parallel
  chunk = chunk_iterations(base)

  def compiled_for(g: int):
    learner = learner_for(g)

    def init(key_init):
      return jax.vmap(learner.init)(key_init)

    def step(ts, key_loop, hyper):
      return jax.vmap(lambda t, k, h: learner.run(t, k, h, chunk))(ts, key_loop, hyper)

    keys = jax.ShapeDtypeStruct((g, *jax.random.PRNGKey(0).shape), jnp.uint32)
    abstract = jax.eval_shape(init, keys)
    hyper = jax.eval_shape(lambda: _stack([Hyper.from_config(base)] * g))
    kw = {}
    sh = None
    if par is not None:
      sh = par.state_shardings(abstract, lead=1)
      kw = {
        "in_shardings": (sh, par.replicated, par.replicated),
        "out_shardings": (sh, par.replicated),
      }
      init_fn = jax.jit(init, out_shardings=sh)
    else:
      init_fn = jax.jit(init)
    return init_fn, sh, jax.jit(step, donate_argnums=0, **kw).lower(abstract, keys, hyper).compile()

  def restored(padded: list[int], sh):
    """The group's points as checkpointed, with fresh env batches drawn as `train` does on
    resume."""
    template = jax.eval_shape(learner.init, jax.random.PRNGKey(0))
    states = [
      checkpoint.restore(rundir.checkpoints(run_dirs[i]), template, step=resumed_at).replace(
        env_state=()
      )
      for i in padded
    ]
    ts = jax.tree.map(lambda *x: jnp.stack(x), *states)
    key_env = jnp.stack(
      [jax.random.fold_in(run_keys(points[i].seed)[2], resumed_at) for i in padded]
    )
    reset = jax.jit(jax.vmap(lambda k: learner.env.reset(k, base.num_envs)))
    ts = ts.replace(env_state=reset(key_env))
    return ts if sh is None else jax.device_put(ts, sh)

  # Largest group that fits: compile for it and read the program's own memory needs.
  t_compile = time.time()
  while True:
    init_fn, shardings, program = compiled_for(g)
    need = program_bytes(program)
    budget = memory_fraction * _available_bytes()
    if max_parallel or need is None or need <= budget or g == 1:
      break
    g = max(1, math.floor(g * budget / need))
  learner = learner_for(g)
  groups = [list(range(i, min(i + g, len(points)))) for i in range(0, len(points), g)]
  if not quiet:
    how = "" if resumed_at is None else f", resumed at iteration {resumed_at}"
    print(
      f"sweep {sweep_dir}: {len(points)} points ({', '.join(varying)}) in {len(groups)} "
      f"group(s) of {g}{how}; compiled in {time.time() - t_compile:.1f}s",
      flush=True,
    )

  if resumed_at is None:
    record = None if warm is None else warm_start_record(base.init_from, source, warm)
    for i, p in enumerate(points):
      rundir.write_config(run_dirs[i], p)
      if record is not None:
        rundir.write_warm_start(run_dirs[i], record)
  rows: list[dict] = []
  for gi, idx in enumerate(groups):
    padded = idx + [idx[-1]] * (g - len(idx))
    keys = [run_keys(points[i].seed) for i in padded]
    key_init = jnp.stack([k[0] for k in keys])
    key_loop = jnp.stack([k[1] for k in keys])
    hyper = _stack([Hyper.from_config(points[i]) for i in padded])
    t0 = time.time()
    ts = init_fn(key_init) if resumed_at is None else restored(padded, shardings)
    if warm is not None:  # every point starts from the same source networks and statistics
      ts = ts.replace(
        **{
          f: _broadcast(getattr(warm, f), g, None if shardings is None else getattr(shardings, f))
          for f in ("params", "obs_stats")
        }
      )

    def progress(last, total_steps, dt, idx=idx, gi=gi):
      if quiet:
        return
      rets = [r.get("episode_return") for r in last]
      rets = [x for x in rets if x is not None and math.isfinite(x)]
      ret = (
        f"return min/mean/max {min(rets):.1f}/{np.mean(rets):.1f}/{max(rets):.1f}"
        if rets
        else "return -"
      )
      sps = sum(r["steps_per_second"] for r in last)
      # The points of a group step together, and every later group trains as long as this one.
      left = total_steps - last[0]["env_steps"] + (len(groups) - gi - 1) * total_steps
      eta = eta_seconds(left, last[0]["steps_per_second"], last[0].get("includes_compile", False))
      print(
        f"group {gi + 1}/{len(groups)} | it {last[0]['iteration']} | steps "
        f"{last[0]['env_steps']:,}/{total_steps:,} per point | {sps:,.0f} steps/s over "
        f"{len(idx)} points | {ret} | ETA {format_duration(eta)}",
        flush=True,
      )

    def run_chunk(ts, key_loop=key_loop, hyper=hyper):
      return program(ts, key_loop, hyper)

    ts, last = host_loop(
      base,
      run_chunk,
      ts,
      [run_dirs[i] for i in idx],
      batched=True,
      quiet=quiet,
      t_compile=t_compile if gi == 0 else t0,
      progress=progress,
    )
    wall = time.time() - t0
    stopped = any(r.get("stopped_early") for r in last)
    for j, i in enumerate(idx):
      rows.append(_row(points[i], varying, last[j], run_dirs[i], wall, len(idx), g))
      if evaluate and base.eval_episodes >= 0 and not stopped:
        point_ts = jax.tree.map(lambda x, j=j: x[j], ts.replace(env_state=()))
        rows[-1]["evaluation"] = _evaluate_point(points[i], run_dirs[i], learner, point_ts)
    if stopped:  # SIGTERM: the table gets what ran; later chunks of the grid are not started
      break
  if parallel.is_main_process():
    write_table(sweep_dir, rows, varying)
  return rows


def _evaluate_point(point: Config, run_dir: str, learner: Learner, ts) -> dict:
  """The standard evaluation of one point's state `ts` (its own config: seed, lambda, with the
  grid's env and networks, so every point reuses one compiled evaluation); the summary's
  numbers, for the sweep table."""
  ev = evaluation.evaluate_run(
    run_dir,
    learner=Learner(point, learner.env, learner.networks, learner.prior),
    ts=ts,
    quiet=True,
    episodes=point.eval_episodes or None,
  )
  return {k: v for k, v in ev["summary"].items() if isinstance(v, int | float)}


def _broadcast(tree, g: int, sharding):
  """`tree` repeated along a new leading axis of `g` points (placed with `sharding`)."""
  tree = jax.tree.map(lambda x: jnp.broadcast_to(x, (g, *x.shape)), tree)
  return tree if sharding is None else jax.device_put(tree, sharding)


def _stack(hypers: list[Hyper]) -> Hyper:
  return jax.tree.map(lambda *x: jnp.stack(x), *hypers)


def _row(point: Config, varying, last: dict, run_dir: str, wall: float, n: int, g: int) -> dict:
  row = {k: getattr(point, k) for k in ("seed", *SWEPT)}
  steady = last.get("steps_per_second", float("nan"))
  row.update(
    {
      "episode_return": last.get("episode_return"),
      "episode_length": last.get("episode_length"),
      "posterior_accuracy": last.get("posterior_accuracy_rollout"),
      "posterior_loss": last.get("posterior_loss"),
      "env_steps": last.get("env_steps"),
      "steps_per_second": steady,
      "group_steps_per_second": steady * g,
      "group_size": n,
      "wall_s": wall,
      "run_dir": run_dir,
    }
  )
  return row


def write_table(sweep_dir: str, rows: list[dict], varying: Sequence[str]) -> None:
  os.makedirs(sweep_dir, exist_ok=True)
  flat = [{k: v for k, v in r.items() if not isinstance(v, dict)} for r in rows]
  with open(os.path.join(sweep_dir, "sweep.csv"), "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(flat[0]))
    w.writeheader()
    w.writerows(flat)
  meta = {
    "device": jax.devices()[0].device_kind,
    "devices": jax.device_count(),
    "jax": jax.__version__,
    "finished": time.strftime("%Y-%m-%d %H:%M:%S"),
  }
  with open(os.path.join(sweep_dir, TABLE_FILE), "w") as f:
    json.dump({"meta": meta, "varying": list(varying), "rows": rows}, f, indent=1)
  plot_table(rows, varying, os.path.join(sweep_dir, "sweep.png"))


def plot_table(rows: list[dict], varying: Sequence[str], path: str) -> None:
  """Final return and posterior accuracy against the first swept value (the seed if only seeds
  vary), one marker per point, colour by the second swept value, and the mean over seeds."""
  x_key = varying[1] if len(varying) > 1 else "seed"
  c_key = varying[2] if len(varying) > 2 else None
  fig = Figure(figsize=(10, 4), layout="constrained")
  axes = fig.subplots(1, 2)
  groups = sorted({r[c_key] for r in rows}) if c_key else [None]
  for ax, (metric, label) in zip(
    axes,
    (
      ("episode_return", "final episode return"),
      ("posterior_accuracy", "posterior accuracy (rollout)"),
    ),
    strict=True,
  ):
    for gv in groups:
      sel = [r for r in rows if c_key is None or r[c_key] == gv]
      xs = np.array([r[x_key] for r in sel], float)
      ys = np.array([np.nan if r[metric] is None else r[metric] for r in sel], float)
      tag = "" if gv is None else f"{c_key}={gv:g}"
      ax.scatter(xs, ys, alpha=0.6, label=tag or None)
      ux = np.unique(xs)
      if x_key != "seed" and len(ux) > 1:
        ax.plot(ux, [np.nanmean(ys[xs == u]) for u in ux], "-", alpha=0.8)
    ax.set_xlabel(x_key)
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    if c_key:
      ax.legend(fontsize=8)
  fig.suptitle(f"sweep: {len(rows)} points (lines: mean over seeds)")
  fig.savefig(path, dpi=110)


def main(argv=None) -> int:
  """`python -m inforl_jax.sweep --env ant_direction --seeds 0 1 --posterior-weights 0 1`, or
  `python -m inforl_jax.sweep --resume SWEEP_DIR [--total-steps N]`"""
  p = argparse.ArgumentParser(
    prog="python -m inforl_jax.sweep",
    description="Sweep seeds x lambda x learning rates x entropy cost as one vmapped program; "
    "writes one run directory per point and sweep.csv/json/png.",
  )
  cli.add_config_args(p)
  p.add_argument("--seeds", type=int, nargs="+", default=None, help="(default: 0)")
  p.add_argument("--posterior-weights", type=float, nargs="+", default=None)
  p.add_argument("--learning-rates", type=float, nargs="+", default=None)
  p.add_argument("--posterior-learning-rates", type=float, nargs="+", default=None)
  p.add_argument("--entropy-costs", type=float, nargs="+", default=None)
  p.add_argument("--name", default="", help="sweep directory inside --out")
  p.add_argument(
    "--max-parallel",
    type=int,
    default=0,
    help="points trained at once (0 = as many as fit in device memory)",
  )
  p.add_argument("--evaluate", action="store_true", help="evaluate every point at the end")
  p.add_argument("--quiet", action="store_true")
  p.add_argument(
    "--resume",
    metavar="SWEEP_DIR",
    default=None,
    help="continue every point of SWEEP_DIR from its last checkpoint, together "
    "(its configs are used; only --total-steps may change)",
  )
  args = p.parse_args(argv)
  parallel.initialize_distributed()
  grid_flags = (
    "seeds",
    "posterior_weights",
    "learning_rates",
    "posterior_learning_rates",
    "entropy_costs",
  )
  try:
    if args.resume:
      given = [
        f.name
        for f in dataclasses.fields(Config)
        if f.name != "total_steps" and getattr(args, f.name) is not None
      ]
      given += [k for k in (*grid_flags, "name") if getattr(args, k) not in (None, "")]
      if given:
        raise ConfigError(
          f"--resume takes the configs and grid saved in {args.resume}; only "
          f"--total-steps may change (got --{given[0].replace('_', '-')})"
        )
      rows = resume_sweep(
        args.resume,
        total_steps=args.total_steps,
        max_parallel=args.max_parallel,
        evaluate=args.evaluate,
        quiet=args.quiet,
      )
    else:
      cfg = cli.config_from_args(args, lambdas=args.posterior_weights)
      rows = sweep(
        cfg,
        seeds=args.seeds or [0],
        posterior_weight=args.posterior_weights,
        learning_rate=args.learning_rates,
        posterior_learning_rate=args.posterior_learning_rates,
        entropy_cost=args.entropy_costs,
        out=cfg.out,
        name=args.name,
        max_parallel=args.max_parallel,
        evaluate=args.evaluate,
        quiet=args.quiet,
      )
  except (ConfigError, checkpoint.CheckpointError) as e:
    err(str(e))
    return 2
  cols = (
    "seed",
    *SWEPT,
    "episode_return",
    "posterior_accuracy",
    "steps_per_second",
  )
  print(" ".join(f"{c:>16}" for c in cols))
  for r in rows:
    print(
      " ".join(f"{r[c]:>16.4g}" if isinstance(r[c], int | float) else f"{'-':>16}" for c in cols)
    )
  sys.stdout.flush()
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
