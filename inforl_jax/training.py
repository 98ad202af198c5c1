"""`make_train(config) -> train(key)`, a pure jittable/vmappable trainer, and the host-level
`train(config)` that runs it in chunks with progress output, metrics files, checkpoints and a
final evaluation."""

from __future__ import annotations

import dataclasses
import json
import os
import time

import jax

import envs_mjx
from inforl_jax import checkpoint
from inforl_jax.config import Config, ConfigError
from inforl_jax.envs import TrainingEnv
from inforl_jax.latent import make_prior
from inforl_jax.logger import RunLogger, chunk_row
from inforl_jax.networks import make_networks
from inforl_jax.update import Hyper, Learner, TrainState


def make_learner(config: Config) -> Learner:
  """Builds env, prior and networks for a (resolved) config."""
  config = config.resolved()
  env = envs_mjx.make(config.env)
  prior = make_prior(config.latent, config.latent_dim, config.posterior_logprob_min)
  tenv = TrainingEnv(env, prior, config.episode_length)
  networks = make_networks(tenv.obs_size, tenv.action_size, prior.size, prior.posterior_size,
                           config.policy_hidden, config.value_hidden, config.posterior_hidden)
  return Learner(config, tenv, networks, prior)


def make_train(config: Config):
  """Returns `train(key, hyper=None) -> (TrainState, metrics)`, pure: all iterations in one
  `lax.scan`, metrics stacked `[num_iterations]`. Jit it, or vmap it over keys and over a
  batched `Hyper` (lambda, learning rates, entropy cost are traced) for sweeps."""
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
          evaluate: bool = True) -> dict:
  """Trains, writing a run directory; returns a summary dict (run_dir, final metrics, eval).

  Run directory: `config.json`, `metrics.jsonl` (one row per chunk of `log_every`
  iterations), `tb/` (TensorBoard), `checkpoints/<iteration>/`, and `eval/` (figures and
  `evaluation.json` from `inforl_jax.evaluate`, unless `evaluate=False` or eval_episodes < 0).
  `resume=RUN_DIR` continues that run from its last checkpoint with its saved config.
  """
  if resume is not None:
    cfg_path = os.path.join(resume, "config.json")
    if not os.path.isfile(cfg_path):
      raise ConfigError(f"--resume {resume}: no config.json there, so not a run directory")
    if checkpoint.latest_step(os.path.join(resume, "checkpoints")) is None:
      raise checkpoint.CheckpointError(f"--resume {resume}: no checkpoint in "
                                       f"{resume}/checkpoints; nothing to resume from")
    with open(cfg_path) as f:
      config = config_from_json(json.load(f))
    run_dir = resume
  else:
    config = (config or Config()).resolved()
    run_dir = _new_run_dir(config)
  select_device(config.device)

  # Everything that can fail on bad input has run; only now touch the disk.
  learner = make_learner(config)
  config = learner.config
  os.makedirs(run_dir, exist_ok=True)
  if resume is None:
    with open(os.path.join(run_dir, "config.json"), "w") as f:
      json.dump(config_to_json(config), f, indent=2)

  key = jax.random.PRNGKey(config.seed)
  key_init, key_loop, key_env = jax.random.split(key, 3)
  hyper = Hyper.from_config(config)
  chunk = min(config.log_every, config.num_iterations)
  num_chunks = -(-config.num_iterations // chunk)
  total_iters = num_chunks * chunk
  total_steps = total_iters * config.steps_per_iteration

  t_compile = time.time()
  ts = jax.jit(learner.init)(key_init)
  mngr = checkpoint.manager(os.path.join(run_dir, "checkpoints"))
  if resume is not None:
    ts = checkpoint.restore(os.path.join(run_dir, "checkpoints"), ts)
    start = int(ts.iteration)
    ts = ts.replace(env_state=jax.jit(learner.env.reset, static_argnums=1)(
        jax.random.fold_in(key_env, start), config.num_envs))
    if not quiet:
      print(f"resumed {run_dir} at iteration {start}", flush=True)
  run_chunk = jax.jit(lambda ts, k: learner.run(ts, k, hyper, chunk), donate_argnums=0)

  log = RunLogger(run_dir, quiet=quiet)
  last_row: dict = {}
  last_ckpt = int(ts.iteration)
  if not quiet:
    print(f"run dir {run_dir}; {total_iters} iterations of {config.steps_per_iteration:,} steps; "
          f"compiling the training step...", flush=True)
  try:
    while int(ts.iteration) < total_iters:
      t0 = time.time()
      ts, metrics = run_chunk(ts, key_loop)
      metrics = jax.device_get(metrics)
      it = int(ts.iteration)
      dt = time.time() - t0
      first = last_row == {}
      if first and not quiet:
        print(f"compiled and ran the first chunk in {time.time() - t_compile:.1f}s", flush=True)
      last_row = chunk_row(metrics, it, it * config.steps_per_iteration,
                           chunk * config.steps_per_iteration / dt)
      if first:
        last_row["includes_compile"] = True
      log.log(last_row, total_steps)
      if it - last_ckpt >= config.checkpoint_every or it >= total_iters:
        checkpoint.save(mngr, ts)
        last_ckpt = it
  finally:
    log.close()
    mngr.close()

  summary = {"run_dir": run_dir, "final": last_row}
  if evaluate and config.eval_episodes >= 0:
    from inforl_jax.evaluate import evaluate_run
    summary["evaluation"] = evaluate_run(run_dir, learner=learner, ts=ts, quiet=quiet,
                                         episodes=config.eval_episodes or None)
  return summary


def load(run_dir: str) -> tuple[Learner, TrainState]:
  """The learner and the last checkpointed state of a run directory.

  The restore template is abstract (`jax.eval_shape`), so nothing is compiled and no env batch
  is reset (a 4096-env GPU run would otherwise reset 4096 MJX envs): `ts.env_state` is left as
  shapes only. Use `learner.env.reset` for a live batch."""
  with open(os.path.join(run_dir, "config.json")) as f:
    config = config_from_json(json.load(f))
  learner = make_learner(config)
  template = jax.eval_shape(learner.init, jax.random.PRNGKey(config.seed))
  return learner, checkpoint.restore(os.path.join(run_dir, "checkpoints"), template)
