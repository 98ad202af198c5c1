"""The one training configuration and its validation.

Batch semantics follow Brax's PPO so that configs compare one to one: every iteration collects
`batch_size * num_minibatches` segments of `unroll_length` steps (all `num_envs` envs step in
parallel for `num_unrolls` consecutive unrolls), then `num_updates_per_batch` epochs each shuffle
those segments into `num_minibatches` minibatches.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import envs_mjx
from envs_mjx import physics as mjx_physics

LATENT_TYPES = ("continuous", "categorical")
NETWORK_DTYPES = ("float32", "bfloat16")


class ConfigError(ValueError):
  """A config or command that cannot run; the message says what to change."""


class PhysicsOverflowError(ConfigError):
  """A Warp physics step ran out of contact or constraint room; the message names the capacity
  field to raise."""


def overflow_message(config: Config, where: str) -> str:
  """The one-line `PhysicsOverflowError` message for an overflow seen in `where`, with the
  per-world capacities the run had."""
  contacts, constraints = mjx_physics.default_capacity(envs_mjx.make(config.env).sys.mj_model)
  contacts = config.warp_contacts_per_world or contacts
  constraints = config.warp_constraints_per_world or constraints
  return (
    f"{where}: a MuJoCo Warp step of {config.env} ran out of room ({contacts} contacts, "
    f"{constraints} constraint rows per world): raise --warp-contacts-per-world and/or "
    f"--warp-constraints-per-world, e.g. to {2 * contacts} and {2 * constraints}"
  )


@dataclasses.dataclass(frozen=True)
class Config:
  """InfoRL training configuration. Every field is a `train.py` flag (`--field-name`)."""

  # --- task -------------------------------------------------------------------------------
  env: str = "ant_direction"
  """Registered env name (see `envs_mjx.names()`)."""
  episode_length: int = 1000
  """Steps after which an episode is truncated (Fetch envs use their own 50)."""
  latent: str = "auto"
  """Code prior: `continuous` (Uniform(0,1)^d), `categorical` (Cat(K)), or `auto` (the env's)."""
  latent_dim: int = 0
  """Code dimension d (continuous) or categories K (categorical); 0 = the env's default."""
  physics: str = "jax"
  """MJX implementation that steps the env: `jax` or `warp` (MuJoCo Warp; needs warp-lang)."""
  forward_ramp: bool = False
  """Speed envs: the forward reward rises linearly from 0 (standing) to 1 at the threshold speed
  and is as negative backward, instead of the paper's step from 0 to 1, so that a first slow
  step forward pays. Not the paper's."""
  velocity_average_s: float = 0.0
  """Speed envs: > 0 appends to the observation (last entry) an exponential average of the
  forward velocity with this time constant in seconds, for Q' to read the speed of a gait rather
  than of one step of it (point `posterior_obs_indices` at it). 0 = none. Not the paper's."""
  warp_contacts_per_world: int = 0
  """Warp: contacts each env copy has room for; 0 = MuJoCo Warp's default for the model."""
  warp_constraints_per_world: int = 0
  """Warp: constraint rows each env copy has room for; 0 = MuJoCo Warp's default."""

  # --- the posterior and its reward -------------------------------------------------------
  posterior_weight: float = 1.0
  """lambda in `r_env + lambda * r_post`; 0 gives plain PPO."""
  posterior_delay_steps: int = 0
  """Env steps at the start of a run with lambda = 0 (learn to move first); Q' trains
  throughout unless `posterior_hold_during_delay`. 0 = lambda from the first step (the
  paper's)."""
  posterior_ramp_steps: int = 0
  """Env steps over which lambda then rises linearly from 0 to `posterior_weight`."""
  posterior_hold_during_delay: bool = False
  """Q' keeps its initial weights during `posterior_delay_steps` and trains from their end:
  fitted to a policy that ignores its code, Q' predicts the prior mean from every state, and
  that reward is the same for every behaviour, so the policy never starts to use its code.
  Not the paper's."""
  posterior_final_share: float = 1.0
  """Lambda's share at the end of its fall: from `posterior_fall_start_steps` lambda falls
  linearly to this share of `posterior_weight` over `posterior_fall_steps` (spread the codes
  first, then let the env reward settle them). 1 = no fall (the paper's)."""
  posterior_fall_start_steps: int = 0
  """Env steps before lambda starts to fall (with `posterior_final_share` < 1)."""
  posterior_fall_steps: int = 0
  """Env steps over which lambda falls to its final share."""
  center_posterior_reward: bool = False
  """Continuous codes: add d/12 to r_post, so a posterior no better than the prior mean scores 0
  (as the categorical reward does at chance). Not the paper's."""
  nonnegative_posterior_reward: bool = False
  """Continuous codes, centered: clip r_post below at 0, so that a code Q' reads badly never
  makes ending the episode pay. Not the paper's."""
  posterior_logprob_min: float = -10.0
  """Categorical codes: lower clip of log Q'(c|s,a) in r_post."""
  posterior_input_noise: float = 0.0
  """Std of Gaussian noise on what Q' sees (training, and scoring unless `posterior_score_noise`
  is off): codes whose inputs differ by much less than this look alike to Q'. 0 = the paper's."""
  posterior_score_noise: bool = True
  """Whether r_post reads Q' on noisy inputs too. False: Q' is trained on noisy inputs and
  scores the clean ones, so r_post is smooth in the state but carries no noise of its own,
  which would drown the env reward's smaller signal."""
  posterior_obs_indices: tuple[int, ...] = ()
  """Observation entries Q' sees; empty = all (the paper's). E.g. the torso velocity (each
  locomotion env's `velocity_obs_indices`), so codes differ in where the robot goes."""
  posterior_action: bool = True
  """Whether Q' sees the action, as the paper's Q'(s, a) does."""
  posterior_periodic: bool = False
  """Continuous codes: the networks read, and Q' predicts, each code's point on a circle
  (cos 2 pi c, sin 2 pi c), so that codes 0 and 1 are one and no code sits at the seam of a
  line, where Q' cannot tell it from the codes at the other end (a heading is periodic). Not
  the paper's."""
  posterior_monotone: bool = False
  """Continuous codes: Q' non-decreasing in every input (positive weights, tanh), so that a
  larger code must mean more of what Q' sees (a faster walker). Not the paper's."""
  posterior_raw_obs: bool = False
  """Q' reads the raw observation entries instead of normalized ones, so that
  `posterior_input_noise` is in their own units (m/s for a velocity, m for a position)."""
  posterior_nearest_goal: bool = False
  """Goal envs: Q' reads only how much nearer the gripper is to each goal than to the others
  (the env's `nearest_goal_features` of the raw observation), not where it is, so that codes
  can differ only in the goal they reach. Needs `posterior_raw_obs`. Not the paper's."""
  posterior_nearest_goal_scale: float = 0.1
  """Length (m) of `posterior_nearest_goal`'s softmax over goals, or of each goal's closeness
  (`posterior_nearest_goal_softmax` false) (default: the env's own,
  `envs_mjx.fetch.NEAREST_GOAL_SCALE`): smaller is sharper, so that a gripper stopped between two
  goals reads as the nearer one, not as a place of its own."""
  posterior_nearest_goal_softmax: bool = True
  """`posterior_nearest_goal`'s features normalized over goals (a softmax, near 1 anywhere deep
  in a goal's cell); false: each goal's closeness on its own (1 at the goal, near 0 far from
  every goal), so that only reaching a goal, not going far out toward it, reads as that goal."""
  posterior_nearest_goal_reach: float = 0.0
  """Length (m) over which `posterior_nearest_goal`'s softmax fades to 1/N away from the nearest
  goal (0: it does not), so that the features grow toward the goal of the cell and going far
  out reads as the start does."""
  posterior_nearest_goal_linear: bool = False
  """`posterior_nearest_goal`'s softmax over -distance / scale, not -distance^2 / scale^2: a
  goal's feature is then nowhere larger than at that goal and lower above or below it, so that
  r_post pays the reach, the height included; with the square it does not change with the
  height and keeps growing out past the goal."""
  posterior_nearest_goal_final_scale: float = 0.0
  """Length (m) that `posterior_nearest_goal_scale` shrinks to, geometrically, from
  `posterior_sharpen_start_steps` over `posterior_sharpen_steps`; 0 = it stays. Soft while the
  codes spread (a code in a taken cell is pulled toward a free one), sharp while they settle
  (anywhere in a cell reads as its goal, so r_post is flat there and the env reward alone brings
  the code in)."""
  posterior_sharpen_start_steps: int = 0
  """Env steps before the nearest-goal scale starts to shrink to
  `posterior_nearest_goal_final_scale`."""
  posterior_sharpen_steps: int = 0
  """Env steps over which it shrinks to its final length."""
  posterior_cell_novelty: bool = False
  """Goal envs: r_post also pays -sum_k f_k log p_k - log N (at most log N), with f the
  nearest-goal softmax of the state and p its mean over the iteration's batch (each goal cell's
  share of the visits): the H(S) half of I(S; C), which Q' alone estimates only where the codes
  have been, so that a goal no code takes pays more than one two codes share. Not the paper's."""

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
  """Adam step size for the posterior Q' (its own optimizer)."""
  anneal_learning_rate: bool = False
  """Policy and value step falls linearly over the run, to learning_rate / num_iterations at
  the last iteration (CleanRL's anneal_lr), so the last updates, the ones evaluated, are small;
  the posterior's step stays."""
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
  policy_min_std: float = 1e-3
  """Floor on the policy's raw-action std (Brax's 1e-3); a larger floor keeps exploring where
  the policy's own std would shrink."""

  # --- networks ---------------------------------------------------------------------------
  policy_hidden: tuple[int, ...] = (256, 256)
  """Hidden layer sizes of the policy pi(a | s, c) (paper: 2 x 256)."""
  value_hidden: tuple[int, ...] = (256, 256)
  """Hidden layer sizes of the value V(s, c)."""
  posterior_hidden: tuple[int, ...] = (256, 256)
  """Hidden layer sizes of the posterior Q' (paper: 2 x 256)."""
  network_dtype: str = "float32"
  """Compute dtype of the MLPs: `float32` or `bfloat16` (parameters, losses stay float32)."""

  # --- run --------------------------------------------------------------------------------
  init_from: str = ""
  """Run directory whose policy, value and observation statistics this run starts from (a warm
  start); Q', optimizers and the step count start fresh. Empty = from scratch."""
  seed: int = 0
  """PRNG seed; the same seed gives the same run on the same device."""
  log_every: int = 10
  """Iterations per jitted chunk; one log line (and metrics.jsonl row) per chunk."""
  checkpoint_every: int = 50
  """Iterations between checkpoints (a final one is always written)."""
  keep_checkpoints: int = 3
  """How many of the latest checkpoints stay on disk; 0 = all of them."""
  eval_episodes: int = 0
  """Episodes per code in the evaluation that ends training: 0 = its default, -1 = none."""
  out: str = "runs"
  """Parent directory of run directories (`<out>/<env>-<timestamp>`)."""
  run_name: str = ""
  """Run directory name inside `out`; empty = `<env>-<timestamp>`."""
  device: str = "auto"
  """`auto` (GPU if present), `gpu` (fail if none) or `cpu`."""
  num_devices: int = 0
  """Devices to split the env batch over: 0 = all that jax sees, 1 = pin one device."""

  # ---------------------------------------------------------------------------------------
  def replace(self, **kw: Any) -> Config:
    return dataclasses.replace(self, **kw)

  def to_json(self) -> dict:
    return dataclasses.asdict(self)

  @classmethod
  def from_json(cls, d: dict) -> Config:
    """The config of a `to_json` dict; raises ConfigError for fields it does not know."""
    unknown = set(d) - {f.name for f in dataclasses.fields(cls)}
    if unknown:
      raise ConfigError(f"config.json has unknown fields {sorted(unknown)}")
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})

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

  def _iterations(self, steps: int) -> int:
    return math.ceil(steps / self.steps_per_iteration) if steps > 0 else 0

  @property
  def posterior_schedule(self) -> tuple[int, int]:
    """(delay, ramp) of lambda in iterations: 0 for the first `delay` iterations, then rising
    linearly to `posterior_weight` over `ramp` more; (0, 0) = constant."""
    return self._iterations(self.posterior_delay_steps), self._iterations(self.posterior_ramp_steps)

  @property
  def posterior_sharpen(self) -> tuple[int, int]:
    """(start, length) of the nearest-goal scale's shrinking, in iterations."""
    return (
      self._iterations(self.posterior_sharpen_start_steps),
      self._iterations(self.posterior_sharpen_steps),
    )

  @property
  def posterior_fall(self) -> tuple[int, int]:
    """(start, length) of lambda's fall to `posterior_final_share`, in iterations."""
    return (
      self._iterations(self.posterior_fall_start_steps),
      self._iterations(self.posterior_fall_steps),
    )

  def resolved(self) -> Config:
    """Fills `auto` fields from the env registry and validates."""
    if self.env not in envs_mjx.names():
      raise ConfigError(f"unknown env {self.env!r}; valid names: {', '.join(envs_mjx.names())}")
    spec = envs_mjx.spec(self.env)
    cfg = self
    if cfg.latent == "auto":
      cfg = cfg.replace(latent=spec.latent, latent_dim=cfg.latent_dim or spec.latent_dim)
    elif cfg.latent_dim == 0:
      same = cfg.latent == spec.latent
      cfg = cfg.replace(
        latent_dim=spec.latent_dim if same else (1 if cfg.latent == "continuous" else 2)
      )
    cfg.validate()
    return cfg

  def validate(self) -> None:
    """Raises `ConfigError` with a one-line fix for any config that cannot run."""
    if self.env not in envs_mjx.names():
      raise ConfigError(f"unknown env {self.env!r}; valid names: {', '.join(envs_mjx.names())}")
    if self.physics not in mjx_physics.IMPLEMENTATIONS:
      raise ConfigError(
        f"physics must be one of {mjx_physics.IMPLEMENTATIONS}, got {self.physics!r}"
      )
    if self.physics == "warp" and not mjx_physics.WARP_INSTALLED:
      raise ConfigError(
        f"--physics warp needs warp-lang, which is not installed: {mjx_physics.INSTALL_WARP}"
      )
    if self.physics not in envs_mjx.implementations(self.env):
      raise ConfigError(
        f"{self.env} runs on {' and '.join(envs_mjx.implementations(self.env))} physics only, "
        f"not {self.physics!r}"
      )
    for name, off in (("forward_ramp", "false"), ("velocity_average_s", "0")):
      if getattr(self, name) and not envs_mjx.accepts(self.env, name):
        speed = [n for n in envs_mjx.names() if envs_mjx.accepts(n, name)]
        raise ConfigError(
          f"{name} applies to the speed envs ({', '.join(speed)}), not {self.env}: leave it {off}"
        )
    for name in ("warp_contacts_per_world", "warp_constraints_per_world"):
      if getattr(self, name) < 0:
        raise ConfigError(
          f"{name} must be >= 0 (0 = MuJoCo Warp's default), got {getattr(self, name)}"
        )
    if self.latent not in LATENT_TYPES:
      raise ConfigError(f"latent must be one of {LATENT_TYPES} (or auto), got {self.latent!r}")
    if self.latent == "continuous" and self.latent_dim < 1:
      raise ConfigError(f"latent_dim must be >= 1 for continuous codes, got {self.latent_dim}")
    if self.latent == "categorical" and self.latent_dim < 2:
      raise ConfigError(f"latent_dim (categories K) must be >= 2, got {self.latent_dim}")
    if self.nonnegative_posterior_reward and not (
      self.latent == "continuous" and self.center_posterior_reward
    ):
      raise ConfigError(
        "nonnegative_posterior_reward needs a continuous code and "
        "--center-posterior-reward true (uncentered, r_post <= 0 would be all 0)"
      )
    if self.posterior_periodic and (self.latent != "continuous" or self.posterior_monotone):
      raise ConfigError(
        "posterior_periodic needs a continuous code and a Q' that is not monotone (it predicts "
        "points on a circle)"
      )
    if self.posterior_monotone and self.latent != "continuous":
      raise ConfigError(
        "posterior_monotone needs a continuous code (a monotone Q' predicts c itself, not logits)"
      )
    if any(i < 0 for i in self.posterior_obs_indices) or (
      len(set(self.posterior_obs_indices)) != len(self.posterior_obs_indices)
    ):
      raise ConfigError(
        "posterior_obs_indices must be distinct observation entries >= 0, got "
        f"{list(self.posterior_obs_indices)}"
      )
    if self.posterior_nearest_goal and (self.posterior_obs_indices or not self.posterior_raw_obs):
      raise ConfigError(
        "posterior_nearest_goal reads the whole raw observation: use --posterior-raw-obs true "
        "and no --posterior-obs-indices"
      )
    if self.posterior_nearest_goal_final_scale != 0 and not (
      self.posterior_nearest_goal and self.posterior_sharpen_steps > 0
    ):
      raise ConfigError(
        "posterior_nearest_goal_final_scale sharpens posterior_nearest_goal's features: use it "
        "with --posterior-nearest-goal true and --posterior-sharpen-steps > 0"
      )
    if not (self.posterior_nearest_goal or self.posterior_nearest_goal_softmax):
      raise ConfigError(
        "posterior_nearest_goal_softmax false changes posterior_nearest_goal's features: use it "
        "with --posterior-nearest-goal true"
      )
    # options that act on the nearest-goal softmax: each needs it on
    for field, does in (
      ("posterior_cell_novelty", "counts visits to the nearest-goal softmax's cells"),
      ("posterior_nearest_goal_reach", "fades posterior_nearest_goal's softmax"),
      ("posterior_nearest_goal_linear", "changes posterior_nearest_goal's softmax"),
    ):
      if getattr(self, field) and not (
        self.posterior_nearest_goal and self.posterior_nearest_goal_softmax
      ):
        raise ConfigError(
          f"{field} {does}: use it with --posterior-nearest-goal true and "
          "--posterior-nearest-goal-softmax true"
        )
    # each entry: the field as its message names it (the field is the first word)
    for label, what, bound, note in (
      ("velocity_average_s", "number of seconds", ">= 0", " (0 = none)"),
      ("posterior_input_noise", "number", ">= 0", " (0 = no noise)"),
      ("posterior_nearest_goal_reach", "length", ">= 0", " (m; 0 = off)"),
      ("posterior_nearest_goal_scale", "length", "> 0", " (m)"),
      ("posterior_nearest_goal_final_scale", "length", ">= 0", " (m; 0 = it stays)"),
      ("posterior_weight (lambda)", "number", ">= 0", ""),
    ):
      value = getattr(self, label.split()[0])
      if not (math.isfinite(value) and (value > 0 if bound == "> 0" else value >= 0)):
        raise ConfigError(f"{label} must be a finite {what} {bound}{note}, got {value}")
    if not 0.0 <= self.posterior_final_share <= 1.0:
      raise ConfigError(
        f"posterior_final_share must be in [0, 1] (1 = no fall), got {self.posterior_final_share}"
      )
    for name in (
      "posterior_delay_steps",
      "posterior_ramp_steps",
      "posterior_fall_start_steps",
      "posterior_fall_steps",
      "posterior_sharpen_start_steps",
      "posterior_sharpen_steps",
    ):
      if getattr(self, name) < 0:
        raise ConfigError(f"{name} must be >= 0 (0 = none), got {getattr(self, name)}")
    for name in (
      "num_envs",
      "unroll_length",
      "batch_size",
      "num_minibatches",
      "num_updates_per_batch",
      "episode_length",
      "log_every",
      "checkpoint_every",
    ):
      if getattr(self, name) < 1:
        raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
    if self.total_steps < 1:
      raise ConfigError(f"total_steps must be >= 1, got {self.total_steps}")
    if self.keep_checkpoints < 0:
      raise ConfigError(
        f"keep_checkpoints must be >= 0 (0 = keep all), got {self.keep_checkpoints}"
      )
    segments = self.batch_size * self.num_minibatches
    if segments % self.num_envs:
      fit = max(d for d in range(1, min(self.num_envs, segments) + 1) if segments % d == 0)
      raise ConfigError(
        f"batch_size * num_minibatches ({self.batch_size} * {self.num_minibatches} = "
        f"{segments}) must be a multiple of num_envs ({self.num_envs}): use e.g. --num-envs "
        f"{fit}, or change --batch-size/--num-minibatches"
      )
    for name in ("learning_rate", "posterior_learning_rate", "reward_scaling", "policy_min_std"):
      if not getattr(self, name) > 0:
        raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
    if not 0 < self.discounting <= 1 or not 0 <= self.gae_lambda <= 1:
      raise ConfigError("discounting must be in (0, 1] and gae_lambda in [0, 1]")
    if self.network_dtype not in NETWORK_DTYPES:
      raise ConfigError(
        f"network_dtype must be one of {NETWORK_DTYPES}, got {self.network_dtype!r}"
      )
    if self.device not in ("auto", "gpu", "cpu"):
      raise ConfigError(f"device must be auto, gpu or cpu, got {self.device!r}")
    if self.num_devices < 0:
      raise ConfigError(f"num_devices must be >= 0 (0 = all devices), got {self.num_devices}")
    if self.eval_episodes < -1:
      raise ConfigError(
        f"eval_episodes must be >= -1 (-1 = no evaluation), got {self.eval_episodes}"
      )
