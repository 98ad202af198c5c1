"""`make_train(config) -> train(key)`, a pure jittable/vmappable trainer, and the host-level
`train(config)` that runs it in chunks with progress output, metrics files, checkpoints and a
final evaluation."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import threading
import time

import jax

import envs_mjx
from inforl_jax import checkpoint, parallel
from inforl_jax.config import Config, ConfigError
from inforl_jax.envs import TrainingEnv
from inforl_jax.latent import make_prior
from inforl_jax.logger import RunLogger, chunk_row
from inforl_jax.networks import make_networks
from inforl_jax.update import Hyper, Learner, TrainState


def make_learner(config: Config, data_parallel: bool = True) -> Learner:
  """Builds env, prior and networks for a (resolved) config, and the data-parallel layout over
  `config.num_devices` devices (`data_parallel=False`: none, e.g. to evaluate or load)."""
  config = config.resolved()
  env = envs_mjx.make(config.env)
  prior = make_prior(config.latent, config.latent_dim, config.posterior_logprob_min,
                     centered=config.center_posterior_reward, circular=config.circular_code,
                     nonnegative=config.nonnegative_posterior_reward)
  tenv = TrainingEnv(env, prior, config.episode_length, full_restart=config.full_restart)
  outside = [i for i in config.posterior_obs_indices if i >= tenv.obs_size]
  if outside:
    raise ConfigError(f"posterior_obs_indices {outside} are outside {config.env}'s observation "
                      f"(entries 0..{tenv.obs_size - 1})")
  networks = make_networks(tenv.obs_size, tenv.action_size, prior.encoded_size,
                           prior.posterior_size, config.policy_hidden, config.value_hidden,
                           config.posterior_hidden, config.network_dtype,
                           config.posterior_obs_indices, config.posterior_action,
                           config.posterior_monotone)
  par = (parallel.make_parallel(config.num_devices, config.num_envs, config.batch_size)
         if data_parallel else None)
  return Learner(config, tenv, networks, prior, par)


def make_train(config: Config):
  """Returns `train(key, hyper=None) -> (TrainState, metrics)`, pure: all iterations in one
  `lax.scan`, metrics stacked `[num_iterations]`. Jit it, or vmap it over keys and over a
  batched `Hyper` (lambda, learning rates, entropy cost are traced) for sweeps."""
  if config.init_from:
    raise ConfigError("init_from (a warm start) is read by the host-level train(config) and "
                      "by sweeps, not by make_train: drop it, or train with train.py")
  learner = make_learner(config)
  n = learner.config.num_iterations

  def train(key: jax.Array, hyper: Hyper | None = None):
    hyper = Hyper.from_config(learner.config) if hyper is None else hyper
    key_init, key_loop = jax.random.split(key)
    return learner.run(learner.init(key_init), key_loop, hyper, n)

  train.learner = learner
  return train


# --- host level -------------------------------------------------------------------------
def select_device(device: str) -> str:
  """Checks the requested device against what jax sees; returns 'gpu' or 'cpu'."""
  backend = jax.default_backend()
  if device == "gpu" and backend != "gpu":
    raise ConfigError("--device gpu but jax sees no GPU: install the CUDA build "
                      "(pip install -e '.[cuda]') or use --device cpu")
  if device == "cpu" and backend != "cpu":
    raise ConfigError("--device cpu must be chosen before jax starts: set JAX_PLATFORMS=cpu")
  return "gpu" if backend == "gpu" else "cpu"


def config_to_json(config: Config) -> dict:
  return dataclasses.asdict(config)


def config_from_json(d: dict) -> Config:
  fields = {f.name: f for f in dataclasses.fields(Config)}
  unknown = set(d) - set(fields)
  if unknown:
    raise ConfigError(f"config.json has unknown fields {sorted(unknown)}")
  kw = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
  return Config(**kw)


def _new_run_dir(config: Config) -> str:
  name = config.run_name or f"{config.env}-{time.strftime('%Y%m%d-%H%M%S')}"
  run_dir = os.path.join(config.out, name)
  if os.path.exists(os.path.join(run_dir, "config.json")):
    raise ConfigError(f"run directory {run_dir} already holds a run: pick another --run-name "
                      f"or continue it with --resume {run_dir}")
  return run_dir


def train(config: Config | None = None, *, resume: str | None = None, quiet: bool = False,
          evaluate: bool = True, num_devices: int | None = None,
          total_steps: int | None = None) -> dict:
  """Trains, writing a run directory; returns a summary dict (run_dir, final metrics, eval).

  Run directory: `config.json`, `metrics.jsonl` (one row per chunk of `log_every`
  iterations), `tb/` (TensorBoard), `checkpoints/<iteration>/`, and `eval/` (figures and
  `evaluation.json` from `inforl_jax.evaluate`, unless `evaluate=False` or eval_episodes < 0).
  `resume=RUN_DIR` continues that run from its last checkpoint with its saved config, except
  `num_devices` if given (a checkpoint restores on any device count) and `total_steps` if given
  (a finished run trained on to a larger budget). With several devices the env batch is split
  over them (see `parallel.py`).
  """
  if resume is not None:
    config, _, changed = resumable(resume, num_devices=num_devices, total_steps=total_steps)
    if changed:
      write_config(resume, config)
    run_dir = resume
  else:
    config = (config or Config()).resolved()
    run_dir = _new_run_dir(config)
  select_device(config.device)

  learner = make_learner(config)
  config = learner.config
  source, warm = warm_start(config) if resume is None and config.init_from else (None, None)
  # Everything that can fail on bad input has run; only now touch the disk.
  if resume is None:
    write_config(run_dir, config)
  if warm is not None:
    write_warm_start(run_dir, config.init_from, source, warm)

  key_init, key_loop, key_env = run_keys(config.seed)
  par = learner.parallel
  shardings = None if par is None else par.state_shardings(
      jax.eval_shape(learner.init, key_init))
  t_compile = time.time()
  ts = jax.jit(learner.init, **({} if par is None else {"out_shardings": shardings}))(key_init)
  if warm is not None:
    place = (lambda x: x) if par is None else (lambda x: jax.device_put(x, par.replicated))
    ts = ts.replace(params=jax.tree.map(place, warm.params),
                    obs_stats=jax.tree.map(place, warm.obs_stats))
    if not quiet:
      print(f"warm start: policy, value and observation statistics of {config.init_from} "
            f"(iteration {int(warm.iteration)}); Q' and the optimizers start fresh", flush=True)
  if resume is not None:
    ts = checkpoint.restore(os.path.join(run_dir, "checkpoints"), ts,
                            sharding=None if par is None else par.replicated)
    start = int(ts.iteration)
    reset = jax.jit(learner.env.reset, static_argnums=1,
                    **({} if par is None else {"out_shardings": shardings.env_state}))
    ts = ts.replace(env_state=reset(jax.random.fold_in(key_env, start), config.num_envs))
    if not quiet:
      print(f"resumed {run_dir} at iteration {start}", flush=True)
  if not quiet:
    where = "" if par is None else f", env batch split over {par.num_devices} devices"
    print(f"run dir {run_dir}; {_total_iterations(config)} iterations of "
          f"{config.steps_per_iteration:,} steps{where}; compiling the training step...",
          flush=True)
  placement = {} if par is None else {"in_shardings": (shardings, par.replicated),
                                       "out_shardings": (shardings, par.replicated)}
  run_chunk = jax.jit(lambda ts, k: learner.run(ts, k, Hyper.from_config(config),
                                                chunk_iterations(config)),
                      donate_argnums=0, **placement)
  ts, rows = host_loop(learner.config, lambda ts: run_chunk(ts, key_loop), ts, [run_dir],
                       batched=False, quiet=quiet, t_compile=t_compile)

  summary = {"run_dir": run_dir, "final": rows[0]}
  if evaluate and config.eval_episodes >= 0 and not rows[0].get("stopped_early"):
    from inforl_jax.evaluate import evaluate_run
    summary["evaluation"] = evaluate_run(run_dir, learner=learner, ts=ts, quiet=quiet,
                                         episodes=config.eval_episodes or None)
  return summary


_WARM_START_MATCH = ("env", "latent", "latent_dim", "circular_code", "policy_hidden",
                     "value_hidden", "normalize_observations")
"""Config fields a warm start's source must share: they fix the shapes and meaning of the
policy's and value's inputs and parameters."""


def warm_start(config: Config) -> tuple[Config, TrainState]:
  """The config of `config.init_from` and the state of its last checkpoint (abstract env
  batch; its `params`, `obs_stats` and `iteration` are what a warm start uses), after checking
  that the configs match on `_WARM_START_MATCH`. Raises a ConfigError or CheckpointError;
  writes nothing."""
  src = config.init_from
  cfg_path = os.path.join(src, "config.json")
  if not os.path.isfile(cfg_path):
    raise ConfigError(f"--init-from {src}: no config.json there, so not a run directory")
  if checkpoint.latest_step(os.path.join(src, "checkpoints")) is None:
    raise checkpoint.CheckpointError(f"--init-from {src}: no checkpoint in {src}/checkpoints "
                                     "to start from")
  with open(cfg_path) as f:
    source = config_from_json(json.load(f)).resolved()
  for name in _WARM_START_MATCH:
    if getattr(source, name) != getattr(config, name):
      raise ConfigError(f"--init-from {src}: its {name} is {getattr(source, name)!r}, this "
                        f"run's is {getattr(config, name)!r}; they must match (set --"
                        f"{name.replace('_', '-')} to the source's)")
  return source, load(src)[1]


WARM_START_FILE = "warm_start.json"


def write_warm_start(run_dir: str, src: str, source: Config, ts: TrainState) -> None:
  """`warm_start.json`: what a warm-started run started from, kept with the run (and its
  exports) so that its whole training is on record even if the source directory moves: the
  source's path, iteration and env steps, its run_info sessions (device, wall time) and its
  whole config."""
  iteration = int(ts.iteration)
  record = {"init_from": src, "iteration": iteration,
            "env_steps": iteration * source.steps_per_iteration, **read_run_info(src),
            "config": config_to_json(source)}
  os.makedirs(run_dir, exist_ok=True)
  with open(os.path.join(run_dir, WARM_START_FILE), "w") as f:
    json.dump(record, f, indent=1)


def resumable(run_dir: str, *, num_devices: int | None = None,
              total_steps: int | None = None) -> tuple[Config, int, bool]:
  """What resuming `run_dir` starts from: its saved config (with `num_devices` and
  `total_steps` if given and different), the iteration of its last checkpoint, and whether the
  config changed (the caller writes it). Raises a ConfigError or CheckpointError that says what
  to do; writes nothing."""
  cfg_path = os.path.join(run_dir, "config.json")
  if not os.path.isfile(cfg_path):
    raise ConfigError(f"--resume {run_dir}: no config.json there, so not a run directory")
  done_iterations = checkpoint.latest_step(os.path.join(run_dir, "checkpoints"))
  if done_iterations is None:
    raise checkpoint.CheckpointError(f"--resume {run_dir}: no checkpoint in "
                                     f"{run_dir}/checkpoints; nothing to resume from")
  if checkpoint.is_params_only(os.path.join(run_dir, "checkpoints")):
    raise checkpoint.CheckpointError(
        f"--resume {run_dir}: its checkpoint holds only the trained networks (exported for "
        f"evaluation, no optimizer state); resume the original run directory instead")
  with open(cfg_path) as f:
    config = config_from_json(json.load(f))
  changes = {}
  if num_devices is not None and num_devices != config.num_devices:
    changes["num_devices"] = num_devices
  if total_steps is not None and total_steps != config.total_steps:
    done = done_iterations * config.steps_per_iteration
    if total_steps < done:
      raise ConfigError(f"--resume {run_dir} --total-steps {total_steps}: the run has already "
                        f"trained {done:,} steps; give a larger budget")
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


def write_config(run_dir: str, config: Config) -> None:
  if parallel.is_main_process():
    os.makedirs(run_dir, exist_ok=True)
    with open(os.path.join(run_dir, "config.json"), "w") as f:
      json.dump(config_to_json(config), f, indent=2)


def chunk_iterations(config: Config) -> int:
  """Iterations per jitted chunk (one log row each)."""
  return min(config.log_every, config.num_iterations)


def _total_iterations(config: Config) -> int:
  chunk = chunk_iterations(config)
  return -(-config.num_iterations // chunk) * chunk


def _point(tree, g: int | None):
  return tree if g is None else jax.tree.map(lambda x: x[g], tree)


def host_loop(config: Config, step, ts: TrainState, run_dirs: list[str], *, batched: bool,
              quiet: bool, t_compile: float, progress=None) -> tuple[TrainState, list[dict]]:
  """Runs `ts, metrics = step(ts)` chunk by chunk to the end of the budget, writing for each
  run directory (one per grid point when `batched`; extra leading entries of a padded grid
  have no directory) its metrics.jsonl/TensorBoard rows and checkpoints. Returns the final
  state and each point's last row."""
  chunk = chunk_iterations(config)
  total_iters = _total_iterations(config)
  total_steps = total_iters * config.steps_per_iteration
  main = parallel.is_main_process()
  logs = [RunLogger(d, quiet=quiet or batched) if main else None for d in run_dirs]
  mngrs = [checkpoint.manager(os.path.join(d, "checkpoints"),
                              max_to_keep=config.keep_checkpoints or None) for d in run_dirs]
  last = [{} for _ in run_dirs]
  t_start = time.time()
  iteration = lambda ts: int(jax.device_get(ts.iteration if not batched else ts.iteration[0]))  # noqa: E731
  last_ckpt = iteration(ts)

  def save_all(ts):
    for g, m in enumerate(mngrs):
      checkpoint.save(m, _point(ts.replace(env_state=()), g if batched else None))

  stop = _SigtermStop()
  try:
    while iteration(ts) < total_iters and not stop.requested:
      t0 = time.time()
      ts, metrics = step(ts)
      metrics = jax.device_get(metrics)
      it = iteration(ts)
      dt = time.time() - t0
      first = last[0] == {}
      if first and not quiet:
        print(f"compiled and ran the first chunk in {time.time() - t_compile:.1f}s", flush=True)
      save = it - last_ckpt >= config.checkpoint_every or it >= total_iters or stop.requested
      for g in range(len(run_dirs)):
        row = chunk_row(_point(metrics, g if batched else None), it,
                        it * config.steps_per_iteration, chunk * config.steps_per_iteration / dt)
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
    if stop.requested and last_ckpt < iteration(ts):  # the signal came after this chunk's save
      save_all(ts)
  finally:
    stop.restore()
    for log in logs:
      if log is not None:
        log.close()
    for m in mngrs:
      m.close()
  stopped = stop.requested and iteration(ts) < total_iters
  if stopped:
    for row in last:
      row["stopped_early"] = True
  if main:
    for d, row in zip(run_dirs, last, strict=True):
      write_run_info(d, {"wall_s": time.time() - t_start, "wall_s_with_compile":
                         time.time() - t_compile, "runs_trained_together": len(run_dirs) if batched else 1,
                         "iteration": row.get("iteration"), "env_steps": row.get("env_steps"),
                         "stopped_early": bool(row.get("stopped_early", False))})
  if stopped and main and not quiet:
    print(f"SIGTERM: stopped at iteration {iteration(ts)} of {total_iters} with a checkpoint; "
          f"continue with --resume {run_dirs[0]}", flush=True)
  return ts, last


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


def read_run_info(run_dir: str) -> dict:
  """`run_dir`'s `run_info.json` ({} if it has none)."""
  path = os.path.join(run_dir, "run_info.json")
  if not os.path.exists(path):
    return {}
  with open(path) as f:
    return json.load(f)


def write_run_info(run_dir: str, info: dict) -> None:
  """`run_info.json`: where and how long the training ran (appended to across resumes)."""
  path = os.path.join(run_dir, "run_info.json")
  history = read_run_info(run_dir).get("sessions", [])
  history.append({"device": jax.devices()[0].device_kind, "backend": jax.default_backend(),
                  "devices": jax.device_count(), "jax": jax.__version__,
                  "finished": time.strftime("%Y-%m-%d %H:%M:%S"), **info})
  with open(path, "w") as f:
    json.dump({"sessions": history}, f, indent=1)


def load(run_dir: str, step: int | None = None) -> tuple[Learner, TrainState]:
  """The learner and the last checkpointed state of a run directory (or that of iteration
  `step`, one of `checkpoint.all_steps`).

  The restore template is abstract (`jax.eval_shape`), so nothing is compiled and no env batch
  is reset (a 4096-env GPU run would otherwise reset 4096 MJX envs): `ts.env_state` is left as
  shapes only. Use `learner.env.reset` for a live batch."""
  with open(os.path.join(run_dir, "config.json")) as f:
    config = config_from_json(json.load(f))
  learner = make_learner(config, data_parallel=False)
  template = jax.eval_shape(learner.init, jax.random.PRNGKey(config.seed))
  return learner, checkpoint.restore(os.path.join(run_dir, "checkpoints"), template, step=step)
