"""InfoRL in JAX: PPO with a latent code c and a posterior reward, on MJX environments.

    import inforl_jax
    cfg = inforl_jax.config_for("ant_direction", total_steps=1_000_000)
    summary = inforl_jax.train(cfg)                 # host loop: logs, checkpoints, evaluation
    train_fn = inforl_jax.make_train(cfg)           # pure: jax.jit(train_fn)(key)
    rows = inforl_jax.sweep(cfg, seeds=range(4), posterior_weight=[0.0, 1.0])  # one program
"""

import warnings

# `python -m inforl_jax.sweep|evaluate|export` runs a module that this package has already
# imported (its functions are re-exported below), which makes runpy warn; those modules only
# define functions and run `main()` under `__main__`, so running them again is harmless.
warnings.filterwarnings("ignore", category=RuntimeWarning,
                        message=r"'inforl_jax\.\w+' found in sys.modules after import of package")

import envs_mjx  # noqa: E402,F401  (sets the CPU XLA flags before jax starts)
from inforl_jax.config import Config, ConfigError, preset  # noqa: E402
from inforl_jax.evaluate import evaluate_run  # noqa: E402
from inforl_jax.parallel import initialize_distributed  # noqa: E402
from inforl_jax.sweep import resume_sweep, sweep  # noqa: E402
from inforl_jax.training import load, make_learner, make_train, select_device, train  # noqa: E402
from inforl_jax.update import Hyper, TrainState  # noqa: E402


def config_for(env: str, device: str = "auto", **overrides) -> Config:
  """`Config` for `env` with its preset for `device` ('auto': GPU if jax sees one), then
  `overrides`."""
  if device == "auto":
    import jax
    device = "gpu" if jax.default_backend() == "gpu" else "cpu"
  return Config(env=env, **{**preset(env, device), **overrides})


__all__ = ["Config", "ConfigError", "Hyper", "TrainState", "config_for", "evaluate_run",
           "initialize_distributed", "load",
           "make_learner", "make_train", "preset", "resume_sweep", "select_device", "sweep", "train"]
