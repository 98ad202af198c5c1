"""The one training configuration, its validation, and per-env presets.

Batch semantics follow Brax's PPO so that configs can be compared one to one: every iteration
collects `batch_size * num_minibatches` segments of `unroll_length` steps, with all `num_envs`
envs stepping in parallel for `batch_size * num_minibatches / num_envs` consecutive unrolls; then
`num_updates_per_batch` epochs each shuffle those segments into `num_minibatches` minibatches.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import envs_mjx

LATENT_TYPES = ("continuous", "categorical")
NETWORK_DTYPES = ("float32", "bfloat16")


class ConfigError(ValueError):
  """A config that cannot run; the message says what to change."""


@dataclasses.dataclass(frozen=True)
class Config:
  """InfoRL training configuration. Every field is a `train.py` flag (`--field-name`)."""

  # --- task -------------------------------------------------------------------------------
  env: str = "ant_direction"
  """Registered env name (see `envs_mjx.names()`)."""
  episode_length: int = 1000
  """Steps after which an episode is truncated (Fetch envs use their own 50)."""
  latent: str = "auto"
  """Latent code prior: `continuous` (Uniform(0,1)^d), `categorical` (Cat(K)), or `auto` for the
  env's registered default (continuous for locomotion, categorical with K = goals for Fetch)."""
  latent_dim: int = 0
  """Code dimension d (continuous) or categories K (categorical); 0 = the env's default."""
  circular_code: bool = False
  """Continuous codes: read each entry of c as an angle 2 pi c, so c and c + 1 are one code.
  The policy and value see (cos, sin) of it and Q' predicts that point on the unit circle,
  scored by the squared chord over 12 (so that chance, the circle's centre, errs by d/12 as a
  linear code's prior mean does, and lambda keeps its meaning). A linear code's ends, c = 0 and
  c = 1, are the worst pair to confuse, so a posterior trained by MSE keeps their behaviours
  apart: for a direction that caps a fan of headings below the full circle. On a circle no
  pair of codes is special, and the posterior reward is highest when the headings spread
  evenly around it. Not the paper's (which has Uniform(0, 1) and MSE); the code is still drawn
  from Uniform(0, 1). On the CPU ant (results/NOTES.md, session 14) the fan folded instead: out
  and back across one arc."""
  posterior_weight: float = 1.0
  """lambda: weight of the posterior reward in `r_env + lambda * r_post`; 0 gives plain PPO."""
  center_posterior_reward: bool = False
  """Continuous codes: r_post = d/12 - ||Q'(s,a) - c||^2 instead of -||Q'(s,a) - c||^2, so that a
  posterior no better than guessing the prior mean scores 0, as the categorical reward does at
  chance. Uncentered, r_post < 0 on average, and where lambda * d/12 outweighs the env's reward
  per step, ending an episode early pays. Categorical codes: no effect."""
  nonnegative_posterior_reward: bool = False
  """Continuous codes, with `center_posterior_reward`: r_post = max(0, d/12 - ||Q'(s,a) - c||^2),
  so that no step pays less than the env's own reward, however badly Q' reads the code, and a
  badly read code cannot make ending the episode pay. Without it, a step that Q' reads worse
  than chance costs lambda (squared error - d/12): an ant at rest at an episode's start, whose
  velocity says nothing of the code, is guessed near the middle, a squared error of ~0.25 for c
  near 0 or 1, which at lambda 60 costs ~10 per step against an env reward of ~1, and a CPU ant
  ended those codes' episodes within 5-40 steps (results/NOTES.md, session 15; with the clip,
  session 16, the same run's fan was wider and better ordered). Not the paper's."""
  posterior_logprob_min: float = -10.0
  """Categorical codes: log Q'(c|s,a) is clipped below at this before the chance offset, so a
  confident wrong posterior cannot produce unbounded negative rewards."""
  posterior_input_noise: float = 0.0
  """Std of Gaussian noise added to Q'(s, a)'s inputs (normalized observation and action), both
  when Q' is trained and when it scores the rollout. Codes whose (s, a) differ by much less than
  this look alike to Q', so only codes with clearly different behaviour earn the posterior
  reward. 0 is the paper's Q'(s, a)."""
  posterior_obs_indices: tuple[int, ...] = ()
  """Entries of the (normalized) observation that Q' sees; empty = all of them (the paper). Q'
  restricted to, say, the torso velocity can tell codes apart only by where and how fast the
  robot goes, not by details of its gait (DIAYN's x-y prior). The torso velocity's entries are
  each locomotion env's `velocity_obs_indices`: ant_direction 13 14 (x, y), walker2d_speed 8
  (x), humanoid_speed 22 (x)."""
  posterior_action: bool = True
  """Whether Q' sees the action, as the paper's Q'(s, a) does; false = Q'(s) on the entries of
  `posterior_obs_indices`."""
  posterior_monotone: bool = False
  """Continuous codes: Q' is non-decreasing in each entry it sees (positive weights, tanh), so
  that a larger code must mean more of it, e.g. a faster walker. The objective alone is
  symmetric under c -> 1 - c: with a plain Q', whether the speed rises or falls with the code
  is chance (results/NOTES.md: a walker's fell, Spearman -0.97). A monotone Q' reads a falling
  speed no better than chance, so only a rising one earns the posterior reward. Meant for Q'
  on one velocity entry (`posterior_obs_indices`, `--posterior-action false`). Not the
  paper's."""
  posterior_raw_obs: bool = False
  """Q' reads the raw observation entries instead of the normalized ones, so that
  `posterior_input_noise` is in the entries' own units (m/s for a velocity). Normalized noise
  scales with the spread of the behaviour: codes that spread further apart (a wider fan of
  directions) widen the normalizer by as much, so they stand out no more from the noise. Raw
  noise has a fixed size, against which a wider spread can pay (results/NOTES.md, session 13:
  on the CPU ant it ordered one seed's fan better and widened none)."""

  # --- budget and batch -------------------------------------------------------------------
  total_steps: int = 50_000_000
  """Environment steps to train for (rounded up to whole iterations)."""
  num_envs: int = 4096
  """Parallel environments."""
  unroll_length: int = 5
  """Steps per segment (T)."""
  batch_size: int = 2048
  """Segments per minibatch."""
  num_minibatches: int = 32
  """Minibatches per epoch."""
  num_updates_per_batch: int = 4
  """Epochs over each iteration's data."""

  # --- PPO --------------------------------------------------------------------------------
  learning_rate: float = 3e-4
  """Adam step size for policy and value."""
  posterior_learning_rate: float = 3e-4
  """Adam step size for the posterior Q'(s, a) (its own optimizer)."""
  discounting: float = 0.97
  """Discount gamma."""
  gae_lambda: float = 0.95
  """GAE lambda."""
  clipping_epsilon: float = 0.3
  """PPO ratio clip."""
  entropy_cost: float = 1e-2
  """Weight of the entropy bonus."""
  value_loss_coef: float = 0.5
  """Weight of the value loss."""
  reward_scaling: float = 10.0
  """Multiplies the total reward (env + lambda * posterior) before GAE."""
  normalize_advantage: bool = True
  """Standardize advantages per minibatch."""
  max_grad_norm: float = 1.0
  """Global gradient-norm clip for policy/value and for the posterior."""
  normalize_observations: bool = True
  """Running mean/std observation normalization (the code is not normalized)."""

  # --- networks ---------------------------------------------------------------------------
  policy_hidden: tuple[int, ...] = (256, 256)
  """Hidden layer sizes of the policy pi(a | s, c) (paper: 2 x 256)."""
  value_hidden: tuple[int, ...] = (256, 256)
  """Hidden layer sizes of the value V(s, c)."""
  posterior_hidden: tuple[int, ...] = (256, 256)
  """Hidden layer sizes of the posterior Q'(s, a) (paper: 2 x 256)."""

  # --- speed (same algorithm; see benchmarks/update_path.py) ----------------------------
  minibatch_unroll: int = 1
  """Minibatch updates per loop step of the scan over minibatches (`lax.scan(unroll=...)`):
  more gives XLA fewer, longer loop bodies to launch on a GPU, at a longer compile. The updates
  and their results are the same."""
  flat_optimizer: bool = False
  """Run each Adam (policy+value, posterior) on its parameters raveled into one vector
  (`optax.flatten`), so an update is a few large kernels instead of a few per weight array. Same
  update rule; floating-point sums may differ in the last bits."""

  full_restart: bool = False
  """Restart a finished slot by selecting every field of its physics state from the fresh one
  (Brax's `AutoResetWrapper` does so) instead of only those the next step reads before it
  recomputes them (`envs.MJX_RESTART_FIELDS`): the same trajectories (tests/test_wrapper.py), with
  ~100 per-field selects per env step more. For speed comparisons."""

  network_dtype: str = "float32"
  """Compute dtype of the three MLPs' matmuls and activations: `float32` or `bfloat16` (half
  the bytes per activation; parameters, optimizer, log-probs and losses stay float32). Not the
  same arithmetic: bfloat16 keeps 8 bits of mantissa."""

  # --- run --------------------------------------------------------------------------------
  init_from: str = ""
  """Run directory (a training run's, or an exported `results/<env>`) whose policy, value and
  observation statistics this run starts from: a warm start, e.g. to teach a policy that
  already walks to use its code with a new Q' or lambda. Q', both optimizers, the iteration
  count and the env batch start fresh, so `total_steps` counts this run's steps only (the
  source's steps, device and config are copied into this run's warm_start.json). The source must have the same env, code
  (latent, latent_dim, circular_code), policy and value sizes and observation normalization.
  Empty = from scratch (the paper)."""
  seed: int = 0
  """PRNG seed; the same seed gives the same run on the same device."""
  log_every: int = 10
  """Iterations per jitted chunk; one log line (and metrics.jsonl row) per chunk."""
  checkpoint_every: int = 50
  """Iterations between checkpoints (a final one is always written)."""
  keep_checkpoints: int = 3
  """How many of the latest checkpoints stay on disk; 0 = all of them (to evaluate a run at
  several points of its training: `python -m inforl_jax.export --step`)."""
  eval_episodes: int = 0
  """Episodes per code in the evaluation that ends training (`inforl_jax.evaluate`): 0 = its
  default (10 per swept code, 100 per category), -1 = no evaluation."""
  out: str = "runs"
  """Parent directory of run directories (`<out>/<env>-<timestamp>`)."""
  run_name: str = ""
  """Run directory name inside `out`; empty = `<env>-<timestamp>`."""
  device: str = "auto"
  """`auto` (GPU if present), `gpu` (fail if none) or `cpu`."""
  num_devices: int = 0
  """Devices to split the env batch over (data parallel): 0 = all that jax sees (every host's,
  in a multi-host job), 1 = pin one device. num_envs and batch_size must divide by it."""

  # ---------------------------------------------------------------------------------------
  def replace(self, **kw: Any) -> Config:
    return dataclasses.replace(self, **kw)

  @property
  def num_unrolls(self) -> int:
    """Consecutive unrolls per iteration."""
    return self.batch_size * self.num_minibatches // self.num_envs

  @property
  def steps_per_iteration(self) -> int:
    return self.batch_size * self.num_minibatches * self.unroll_length

  @property
  def num_iterations(self) -> int:
    return max(1, math.ceil(self.total_steps / self.steps_per_iteration))

  def resolved(self) -> Config:
    """Fills `auto` fields from the env registry and validates."""
    spec = envs_mjx.spec(self.env)  # raises a ValueError listing valid names
    cfg = self
    if cfg.latent == "auto":
      cfg = cfg.replace(latent=spec.latent, latent_dim=cfg.latent_dim or spec.latent_dim)
    elif cfg.latent_dim == 0:
      same = cfg.latent == spec.latent
      cfg = cfg.replace(latent_dim=spec.latent_dim if same else (1 if cfg.latent == "continuous" else 2))
    cfg.validate()
    return cfg

  def validate(self) -> None:
    """Raises `ConfigError` with a one-line fix for any config that cannot run."""
    if self.env not in envs_mjx.names():
      raise ConfigError(f"unknown env {self.env!r}; valid names: {', '.join(envs_mjx.names())}")
    if self.latent not in LATENT_TYPES:
      raise ConfigError(f"latent must be one of {LATENT_TYPES} (or auto), got {self.latent!r}")
    if self.latent == "continuous" and self.latent_dim < 1:
      raise ConfigError(f"latent_dim must be >= 1 for continuous codes, got {self.latent_dim}")
    if self.circular_code and self.latent != "continuous":
      raise ConfigError("circular_code needs a continuous code (--latent continuous); "
                        f"{self.env} has {self.latent}")
    if self.nonnegative_posterior_reward and not (
        self.latent == "continuous" and self.center_posterior_reward):
      raise ConfigError("nonnegative_posterior_reward needs a continuous code and "
                        "--center-posterior-reward true (uncentered, r_post <= 0 would be all 0)")
    if self.posterior_monotone and (self.latent != "continuous" or self.circular_code):
      raise ConfigError("posterior_monotone needs a continuous, non-circular code (a monotone "
                        "Q' predicts c itself, not logits or a point on a circle)")
    if self.latent == "categorical" and self.latent_dim < 2:
      raise ConfigError(f"latent_dim (categories K) must be >= 2, got {self.latent_dim}")
    if not (self.posterior_input_noise >= 0 and math.isfinite(self.posterior_input_noise)):
      raise ConfigError("posterior_input_noise must be a finite number >= 0 (0 = no noise), got "
                        f"{self.posterior_input_noise}")
    if any(i < 0 for i in self.posterior_obs_indices) or (
        len(set(self.posterior_obs_indices)) != len(self.posterior_obs_indices)):
      raise ConfigError("posterior_obs_indices must be distinct observation entries >= 0, got "
                        f"{list(self.posterior_obs_indices)}")
    if not (self.posterior_weight >= 0 and math.isfinite(self.posterior_weight)):
      raise ConfigError(f"posterior_weight (lambda) must be a finite number >= 0, got {self.posterior_weight}")
    for name in ("num_envs", "unroll_length", "batch_size", "num_minibatches",
                 "num_updates_per_batch", "episode_length", "log_every", "checkpoint_every",
                 "minibatch_unroll"):
      if getattr(self, name) < 1:
        raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
    if self.total_steps < 1:
      raise ConfigError(f"total_steps must be >= 1, got {self.total_steps}")
    if self.keep_checkpoints < 0:
      raise ConfigError(f"keep_checkpoints must be >= 0 (0 = keep all), got {self.keep_checkpoints}")
    segments = self.batch_size * self.num_minibatches
    if segments % self.num_envs:
      fit = max(d for d in range(1, min(self.num_envs, segments) + 1) if segments % d == 0)
      raise ConfigError(
          f"batch_size * num_minibatches ({self.batch_size} * {self.num_minibatches} = {segments}) "
          f"must be a multiple of num_envs ({self.num_envs}): use e.g. --num-envs {fit}, or change "
          f"--batch-size/--num-minibatches")
    for name in ("learning_rate", "posterior_learning_rate", "reward_scaling"):
      if not getattr(self, name) > 0:
        raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
    if not 0 < self.discounting <= 1 or not 0 <= self.gae_lambda <= 1:
      raise ConfigError("discounting must be in (0, 1] and gae_lambda in [0, 1]")
    if self.network_dtype not in NETWORK_DTYPES:
      raise ConfigError(f"network_dtype must be one of {NETWORK_DTYPES}, got {self.network_dtype!r}")
    if self.device not in ("auto", "gpu", "cpu"):
      raise ConfigError(f"device must be auto, gpu or cpu, got {self.device!r}")
    if self.num_devices < 0:
      raise ConfigError(f"num_devices must be >= 0 (0 = all devices), got {self.num_devices}")
    if self.eval_episodes < -1:
      raise ConfigError(f"eval_episodes must be >= -1 (-1 = no evaluation), got {self.eval_episodes}")


# Per-env hyperparameters. GPU presets start from Brax's published PPO settings for the same
# robots; CPU presets shrink the batch so that the default command finishes in ~15 minutes on a
# 2-core machine (measured numbers are in the README).
_GPU_PRESETS: dict[str, dict[str, Any]] = {
    "ant_direction": dict(total_steps=50_000_000, num_envs=4096, unroll_length=5, batch_size=2048,
                          num_minibatches=32, num_updates_per_batch=4, discounting=0.97,
                          learning_rate=3e-4, entropy_cost=1e-2, reward_scaling=10.0,
                          episode_length=1000),
    "walker2d_speed": dict(total_steps=50_000_000, num_envs=2048, unroll_length=20, batch_size=512,
                           num_minibatches=32, num_updates_per_batch=8, discounting=0.997,
                           learning_rate=3e-4, entropy_cost=1e-3, reward_scaling=1.0,
                           episode_length=1000),
    "humanoid_speed": dict(total_steps=100_000_000, num_envs=2048, unroll_length=10, batch_size=1024,
                           num_minibatches=32, num_updates_per_batch=8, discounting=0.97,
                           learning_rate=3e-4, entropy_cost=1e-3, reward_scaling=0.1,
                           episode_length=1000),
}
_FETCH_GPU = dict(total_steps=20_000_000, num_envs=2048, unroll_length=10, batch_size=1024,
                  num_minibatches=16, num_updates_per_batch=4, discounting=0.95,
                  learning_rate=3e-4, entropy_cost=1e-3, reward_scaling=1.0, episode_length=50)
for _n in (2, 3, 4):
  _GPU_PRESETS[f"fetch_reach_{_n}goal"] = dict(_FETCH_GPU)

_CPU_OVERRIDES: dict[str, Any] = dict(num_envs=128, batch_size=128, num_minibatches=8,
                                      unroll_length=10, num_updates_per_batch=4, log_every=5,
                                      checkpoint_every=25)
_CPU_STEPS = {"ant_direction": 2_000_000, "walker2d_speed": 2_000_000,
              "humanoid_speed": 1_000_000}


def preset(env: str, device: str) -> dict[str, Any]:
  """Hyperparameters for `env` on `device` ('gpu' or 'cpu'), as Config field overrides."""
  if env not in envs_mjx.names():
    raise ConfigError(f"unknown env {env!r}; valid names: {', '.join(envs_mjx.names())}")
  p = dict(_GPU_PRESETS.get(env, {}))
  if device == "cpu":
    p.update(_CPU_OVERRIDES)
    p["total_steps"] = _CPU_STEPS.get(env, 1_000_000)
  return p
