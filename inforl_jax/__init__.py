"""InfoRL in JAX: PPO with a latent code c and a posterior reward, on MJX environments.

import inforl_jax
cfg = inforl_jax.config_for("ant_direction", total_steps=1_000_000)
summary = inforl_jax.train(cfg)                 # host loop: logs, checkpoints, evaluation
train_fn = inforl_jax.make_train(cfg)           # pure: jax.jit(train_fn)(key)
rows = inforl_jax.sweep(cfg, seeds=range(4), posterior_weight=[0.0, 1.0])  # one program
"""

import warnings

# `python -m inforl_jax.sweep` runs a module this package has already imported (for
# `inforl_jax.sweep(...)`), which makes runpy warn; the module only defines functions and runs
# `main()` under `__main__`, so running it again is harmless.
warnings.filterwarnings(
  "ignore",
  category=RuntimeWarning,
  message=r"'inforl_jax\.\w+' found in sys.modules after import of package",
)

import envs_mjx  # noqa: E402,F401  (sets the CPU XLA flags before jax starts)
from inforl_jax.config import Config, ConfigError  # noqa: E402
from inforl_jax.evaluation import evaluate_run  # noqa: E402
from inforl_jax.learner import Hyper, LearnerState, make_learner  # noqa: E402
from inforl_jax.parallel import initialize_distributed, select_device  # noqa: E402
from inforl_jax.presets import config_for, preset  # noqa: E402
from inforl_jax.rundir import load  # noqa: E402
from inforl_jax.sweep import resume_sweep, sweep  # noqa: E402
from inforl_jax.training import make_train, train  # noqa: E402

__all__ = [
  "Config",
  "ConfigError",
  "Hyper",
  "LearnerState",
  "config_for",
  "evaluate_run",
  "initialize_distributed",
  "load",
  "make_learner",
  "make_train",
  "preset",
  "resume_sweep",
  "select_device",
  "sweep",
  "train",
]
