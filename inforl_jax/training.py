"""`make_train(config) -> train(key)`, a pure jittable/vmappable trainer, and the host-level
`train(config)` that runs it in chunks with progress output, metrics files, checkpoints and a
final evaluation (`host_loop` is shared with sweeps)."""

from __future__ import annotations

import signal
import threading
import time

import jax
import numpy as np

from envs_mjx.physics import OVERFLOW_METRIC
from inforl_jax import checkpoint, evaluation, parallel, rundir
from inforl_jax.config import Config, ConfigError, PhysicsOverflowError, overflow_message
from inforl_jax.learner import Hyper, LearnerState, make_learner
from inforl_jax.logger import RunLogger, chunk_row


def make_train(config: Config):
  """Returns `train(key, hyper=None) -> (LearnerState, metrics)`, pure: all iterations in one
  `lax.scan`, metrics stacked `[num_iterations]`. Jit it, or vmap it over keys and over a
  batched `Hyper` (lambda, learning rates, entropy cost are traced) for sweeps."""
  if config.init_from:
    raise ConfigError(
      "init_from (a warm start) is read by the host-level train(config) and "
      "by sweeps, not by make_train: drop it, or train with train.py"
    )
  learner = make_learner(config)
  n = learner.config.num_iterations

  def train(key: jax.Array, hyper: Hyper | None = None):
    hyper = Hyper.from_config(learner.config) if hyper is None else hyper
    key_init, key_loop = jax.random.split(key)
    return learner.run(learner.init(key_init), key_loop, hyper, n)

  train.learner = learner
  return train


# --- host level -------------------------------------------------------------------------
def train(
  config: Config | None = None,
  *,
  resume: str | None = None,
  quiet: bool = False,
  evaluate: bool = True,
  num_devices: int | None = None,
  total_steps: int | None = None,
) -> dict:
  """Trains, writing a run directory (`rundir.py`); returns a summary dict (run_dir, final
  metrics, evaluation).

  `resume=RUN_DIR` continues that run from its last checkpoint with its saved config, except
  `num_devices` if given (a checkpoint restores on any device count) and `total_steps` if given
  (a finished run trained on to a larger budget). The evaluation at the end is skipped with
  `evaluate=False` or `eval_episodes < 0`. With several devices the env batch is split over
  them (see `parallel.py`).
  """
  if resume is not None:
    config, _, changed = resumable(resume, num_devices=num_devices, total_steps=total_steps)
    run_dir = resume
  else:
    config, changed = (config or Config()).resolved(), True
    run_dir = rundir.new(config)
  parallel.select_device(config.device)

  learner = make_learner(config)
  config = learner.config
  source, warm = warm_start(config) if resume is None and config.init_from else (None, None)
  # Everything that can fail on bad input has run; only now touch the disk.
  if changed:
    rundir.write_config(run_dir, config)
  if warm is not None:
    rundir.write_warm_start(run_dir, warm_start_record(config.init_from, source, warm))

  key_init, key_loop, key_env = run_keys(config.seed)
  par = learner.parallel
  shardings = None if par is None else par.state_shardings(jax.eval_shape(learner.init, key_init))
  t_compile = time.time()
  ts = jax.jit(learner.init, **({} if par is None else {"out_shardings": shardings}))(key_init)
  if warm is not None:
    place = (lambda x: x) if par is None else (lambda x: jax.device_put(x, par.replicated))
    ts = ts.replace(
      params=jax.tree.map(place, warm.params), obs_stats=jax.tree.map(place, warm.obs_stats)
    )
    if not quiet:
      print(
        f"warm start: policy, value and observation statistics of {config.init_from} "
        f"(iteration {int(warm.iteration)}); Q' and the optimizers start fresh",
        flush=True,
      )
  if resume is not None:
    ts = checkpoint.restore(
      rundir.checkpoints(run_dir), ts, sharding=None if par is None else par.replicated
    )
    start = int(ts.iteration)
    reset = jax.jit(
      learner.env.reset,
      static_argnums=1,
      **({} if par is None else {"out_shardings": shardings.env_state}),
    )
    ts = ts.replace(env_state=reset(jax.random.fold_in(key_env, start), config.num_envs))
    if not quiet:
      print(f"resumed {run_dir} at iteration {start}", flush=True)
  if not quiet:
    where = "" if par is None else f", env batch split over {par.num_devices} devices"
    print(
      f"run dir {run_dir}; {total_iterations(config)} iterations of "
      f"{config.steps_per_iteration:,} steps{where}; compiling the training step...",
      flush=True,
    )
  placement = (
    {}
    if par is None
    else {"in_shardings": (shardings, par.replicated), "out_shardings": (shardings, par.replicated)}
  )
  run_chunk = jax.jit(
    lambda ts, k: learner.run(ts, k, Hyper.from_config(config), chunk_iterations(config)),
    donate_argnums=0,
    **placement,
  )
  ts, rows = host_loop(
    config,
    lambda ts: run_chunk(ts, key_loop),
    ts,
    [run_dir],
    batched=False,
    quiet=quiet,
    t_compile=t_compile,
  )

  summary = {"run_dir": run_dir, "final": rows[0]}
  if evaluate and config.eval_episodes >= 0 and not rows[0].get("stopped_early"):
    summary["evaluation"] = evaluation.evaluate_run(
      run_dir, learner=learner, ts=ts, quiet=quiet, episodes=config.eval_episodes or None
    )
  return summary


WARM_START_MATCH = (
  "env",
  "latent",
  "latent_dim",
  "policy_hidden",
  "value_hidden",
  "normalize_observations",
)
"""Config fields a warm start's source must share: they fix the shapes and meaning of the
policy's and value's inputs and parameters."""


def warm_start(config: Config) -> tuple[Config, LearnerState]:
  """The config of `config.init_from` and the state of its last checkpoint (abstract env
  batch; its `params`, `obs_stats` and `iteration` are what a warm start uses), after checking
  that the configs match on `WARM_START_MATCH`. Raises a ConfigError or CheckpointError;
  writes nothing."""
  src = config.init_from
  rundir.require(src, "--init-from")
  if checkpoint.latest_step(rundir.checkpoints(src)) is None:
    raise checkpoint.CheckpointError(
      f"--init-from {src}: no checkpoint in {rundir.checkpoints(src)} to start from"
    )
  source = rundir.read_config(src).resolved()
  for name in WARM_START_MATCH:
    if getattr(source, name) != getattr(config, name):
      raise ConfigError(
        f"--init-from {src}: its {name} is {getattr(source, name)!r}, this "
        f"run's is {getattr(config, name)!r}; they must match (set --"
        f"{name.replace('_', '-')} to the source's)"
      )
  return source, rundir.load(src)[1]


def warm_start_record(src: str, source: Config, ts: LearnerState) -> dict:
  """What a warm-started run started from, kept with the run (and its exports) so that its
  whole training stays on record if the source moves: the source's path, iteration and env
  steps, its run_info sessions (device, wall time) and its whole config."""
  iteration = int(ts.iteration)
  return {
    "init_from": src,
    "iteration": iteration,
    "env_steps": iteration * source.steps_per_iteration,
    **rundir.read_run_info(src),
    "config": source.to_json(),
  }


def resumable(
  run_dir: str, *, num_devices: int | None = None, total_steps: int | None = None
) -> tuple[Config, int, bool]:
  """What resuming `run_dir` starts from: its saved config (with `num_devices` and
  `total_steps` if given and different), the iteration of its last checkpoint, and whether the
  config changed (the caller writes it). Raises a ConfigError or CheckpointError that says what
  to do; writes nothing."""
  rundir.require(run_dir, "--resume")
  ckpts = rundir.checkpoints(run_dir)
  done_iterations = checkpoint.latest_step(ckpts)
  if done_iterations is None:
    raise checkpoint.CheckpointError(
      f"--resume {run_dir}: no checkpoint in {ckpts}; nothing to resume from"
    )
  if checkpoint.is_params_only(ckpts):
    raise checkpoint.CheckpointError(
      f"--resume {run_dir}: its checkpoint holds only the trained networks (exported for "
      f"evaluation, no optimizer state); resume the original run directory instead"
    )
  config = rundir.read_config(run_dir)
  changes = {}
  if num_devices is not None and num_devices != config.num_devices:
    changes["num_devices"] = num_devices
  if total_steps is not None and total_steps != config.total_steps:
    done = done_iterations * config.steps_per_iteration
    if total_steps < done:
      raise ConfigError(
        f"--resume {run_dir} --total-steps {total_steps}: the run has already "
        f"trained {done:,} steps; give a larger budget"
      )
    changes["total_steps"] = total_steps
  if changes:
    config = config.replace(**changes)
    config.validate()
  return config, done_iterations, bool(changes)


def run_keys(seed: int) -> tuple[jax.Array, jax.Array, jax.Array]:
  """(init, loop, env-reset-on-resume) keys of a run; sweeps derive theirs the same way, so a
  grid point equals the separate run with its seed."""
  key_init, key_loop, key_env = jax.random.split(jax.random.PRNGKey(seed), 3)
  return key_init, key_loop, key_env


def chunk_iterations(config: Config) -> int:
  """Iterations per jitted chunk (one log row each)."""
  return min(config.log_every, config.num_iterations)


def total_iterations(config: Config) -> int:
  """Iterations a run trains: its budget rounded up to whole chunks."""
  chunk = chunk_iterations(config)
  return -(-config.num_iterations // chunk) * chunk


def _point(tree, g: int | None):
  return tree if g is None else jax.tree.map(lambda x: x[g], tree)


def host_loop(
  config: Config,
  step,
  ts: LearnerState,
  run_dirs: list[str],
  *,
  batched: bool,
  quiet: bool,
  t_compile: float,
  progress=None,
) -> tuple[LearnerState, list[dict]]:
  """Runs `ts, metrics = step(ts)` chunk by chunk to the end of the budget, writing for each
  run directory (one per grid point when `batched`; extra leading entries of a padded grid
  have no directory) its metrics.jsonl/TensorBoard rows and checkpoints. Returns the final
  state and each point's last row.

  A chunk in which a Warp physics step overflowed its capacity (`env/physics_overflow` > 0) is
  neither logged nor checkpointed: the run stops with a `PhysicsOverflowError`, its last
  checkpoint being the last good state."""
  chunk = chunk_iterations(config)
  total_iters = total_iterations(config)
  total_steps = total_iters * config.steps_per_iteration
  main = parallel.is_main_process()
  iteration = lambda ts: int(jax.device_get(ts.iteration if not batched else ts.iteration[0]))  # noqa: E731
  last_ckpt = iteration(ts)
  logs = [
    RunLogger(d, quiet=quiet or batched, iteration=last_ckpt) if main else None for d in run_dirs
  ]
  mngrs = [
    checkpoint.manager(rundir.checkpoints(d), max_to_keep=config.keep_checkpoints or None)
    for d in run_dirs
  ]
  last = [{} for _ in run_dirs]
  t_start = time.time()

  def save_all(ts):
    for g, m in enumerate(mngrs):
      checkpoint.save(m, _point(ts.replace(env_state=()), g if batched else None))

  stop = _SigtermStop()
  overflow = ""
  try:
    while iteration(ts) < total_iters and not stop.requested:
      t0 = time.time()
      ts, metrics = step(ts)
      metrics = jax.device_get(metrics)
      it = iteration(ts)
      dt = time.time() - t0
      overflow = _overflow_where(metrics.get(f"env/{OVERFLOW_METRIC}"), run_dirs, batched)
      if overflow:
        overflow += f", iterations {it - chunk + 1}-{it} (last checkpoint: iteration {last_ckpt})"
        break
      first = last[0] == {}
      if first and not quiet:
        print(f"compiled and ran the first chunk in {time.time() - t_compile:.1f}s", flush=True)
      save = it - last_ckpt >= config.checkpoint_every or it >= total_iters or stop.requested
      for g in range(len(run_dirs)):
        row = chunk_row(
          _point(metrics, g if batched else None),
          it,
          it * config.steps_per_iteration,
          chunk * config.steps_per_iteration / dt,
        )
        if first:
          row["includes_compile"] = True
        if logs[g] is not None:
          logs[g].log(row, total_steps)
        last[g] = row
      if save:
        save_all(ts)
        last_ckpt = it
      if progress is not None:
        progress(last, total_steps, dt)
    if stop.requested and last_ckpt < iteration(ts) and not overflow:  # signal after the save
      save_all(ts)
  finally:
    stop.restore()
    for log in logs:
      if log is not None:
        log.close()
    for m in mngrs:
      m.close()
  stopped = (stop.requested or bool(overflow)) and iteration(ts) < total_iters
  if stopped:
    for row in last:
      row["stopped_early"] = True
  if main:
    for d, row in zip(run_dirs, last, strict=True):
      if row.get("iteration") is None:  # resumed at its end: nothing trained, nothing to add
        continue
      rundir.append_session(
        d,
        {
          "wall_s": time.time() - t_start,
          "wall_s_with_compile": time.time() - t_compile,
          "runs_trained_together": len(run_dirs) if batched else 1,
          "iteration": row.get("iteration"),
          "env_steps": row.get("env_steps"),
          "stopped_early": bool(row.get("stopped_early", False)),
        },
      )
  if overflow:
    raise PhysicsOverflowError(overflow_message(config, overflow))
  if stopped and main and not quiet:
    print(
      f"SIGTERM: stopped at iteration {iteration(ts)} of {total_iters} with a checkpoint; "
      f"continue with --resume {run_dirs[0]}",
      flush=True,
    )
  return ts, last


def _overflow_where(overflow, run_dirs: list[str], batched: bool) -> str:
  """The run directories whose chunk metrics show a physics overflow ("" if none); `overflow`:
  the chunk's `env/physics_overflow`, `[K]` (or `[G, K]` when batched; None without it)."""
  if overflow is None or not np.any(np.asarray(overflow) > 0):
    return ""
  overflow = np.asarray(overflow)
  per_point = overflow.reshape(overflow.shape[0] if batched else 1, -1).max(-1)
  bad = [d for d, o in zip(run_dirs, per_point, strict=False) if o > 0]  # (padding: no dir)
  return ", ".join(bad or run_dirs)


class _SigtermStop:
  """Turns SIGTERM (`timeout`, cluster preemption) into "finish this chunk, checkpoint, stop", so
  that a run killed at its time limit keeps its last chunk, metrics and run_info. Only the main
  thread can own signal handlers; elsewhere this does nothing."""

  def __init__(self):
    self.requested = False
    self._previous = None
    if threading.current_thread() is threading.main_thread():
      self._previous = signal.signal(signal.SIGTERM, self._handle)

  def _handle(self, signum, frame):
    self.requested = True

  def restore(self) -> None:
    if self._previous is not None:
      signal.signal(signal.SIGTERM, self._previous)
      self._previous = None
