"""The learner: one InfoRL iteration (Algorithm 1) as a single pure function to jit,

    rollout (U unrolls x T steps x B envs)
      -> observation statistics
      -> posterior reward with Q'_phi_i (before its update)
      -> epochs x minibatches of PPO + posterior steps (nested lax.scan)

and `make_learner(config)`, which builds env, prior and networks for a config.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import jax
import jax.numpy as jnp
import optax
from brax.envs.base import State
from flax import struct

import envs_mjx
from inforl_jax import losses, parallel
from inforl_jax import networks as nets
from inforl_jax.config import Config, ConfigError
from inforl_jax.latent import LatentPrior, make_prior
from inforl_jax.normalization import RunningStats, init_stats, normalize, update_stats
from inforl_jax.parallel import DataParallel
from inforl_jax.rollout import Transition, finished_episode_stats, unroll
from inforl_jax.wrapper import TrainingEnv


@struct.dataclass
class Hyper:
  """Scalars that are traced (not compiled in), so one program can be vmapped over them."""

  posterior_weight: jax.Array
  learning_rate: jax.Array
  posterior_learning_rate: jax.Array
  entropy_cost: jax.Array

  @classmethod
  def from_config(cls, c: Config) -> Hyper:
    f = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    return cls(
      f(c.posterior_weight), f(c.learning_rate), f(c.posterior_learning_rate), f(c.entropy_cost)
    )


@struct.dataclass
class LearnerState:
  params: nets.NetworkParams
  posterior_params: dict
  opt_state: optax.OptState
  posterior_opt_state: optax.OptState
  obs_stats: RunningStats
  env_state: State
  iteration: jax.Array
  """Iterations completed `[]` int32."""


def make_optimizer(max_grad_norm: float) -> optax.GradientTransformation:
  # The step size is applied outside (see `_apply`) so it can be a traced sweep value.
  return optax.chain(optax.clip_by_global_norm(max_grad_norm), optax.scale_by_adam())


def _apply(params, updates, lr):
  return jax.tree.map(lambda p, u: p - lr * u, params, updates)


class Learner:
  """Everything static about a run: env, prior, networks, optimizer, config."""

  def __init__(
    self,
    config: Config,
    env: TrainingEnv,
    networks: nets.Networks,
    prior: LatentPrior,
    parallel: DataParallel | None = None,
  ):
    self.config = config
    self.env = env
    self.networks = networks
    self.prior = prior
    self.parallel = parallel
    self.optimizer = make_optimizer(config.max_grad_norm)

  def _split(self, tree, axis: int = 0):
    """Marks the env/segment axis as split over devices (a no-op on one device)."""
    return tree if self.parallel is None else self.parallel.constrain(tree, axis)

  # --- init ------------------------------------------------------------------------------
  def init(self, key: jax.Array) -> LearnerState:
    key_net, key_env = jax.random.split(key)
    params, post_params = self.networks.init(key_net)
    return LearnerState(
      params=params,
      posterior_params=post_params,
      opt_state=self.optimizer.init(params),
      posterior_opt_state=self.optimizer.init(post_params),
      obs_stats=init_stats(self.env.obs_size),
      env_state=self.env.reset(key_env, self.config.num_envs),
      iteration=jnp.zeros((), jnp.int32),
    )

  # --- acting ----------------------------------------------------------------------------
  def act_fn(
    self, params: nets.NetworkParams, stats: RunningStats, deterministic: bool = False
  ) -> Callable:
    norm = self.config.normalize_observations

    def act(key, obs, code):
      loc, scale = self.networks.policy_dist(
        params, normalize(stats, obs, norm), self.prior.encode(code)
      )
      raw = loc if deterministic else nets.sample_raw(key, loc, scale)
      return raw, jnp.tanh(raw), nets.raw_log_prob(raw, loc, scale)

    return act

  # --- stages ----------------------------------------------------------------------------
  def rollout(self, ts: LearnerState, key: jax.Array) -> tuple[State, Transition]:
    """`num_unrolls` consecutive unrolls → data `[U, T, B, ...]`.

    One pool of fresh reset states serves the whole iteration: a reset costs about a physics
    step, so a pool per unroll (every 5 steps for ant) cost a few percent of the env time. A slot
    that ends two episodes within one iteration restarts the second from the same state, with a
    new code."""
    act = self.act_fn(ts.params, ts.obs_stats)
    key_pool, key_unrolls = jax.random.split(key)
    pool = self._split(self.env.fresh_states(key_pool, ts.env_state.obs.shape[0]))

    def one(env_state, key_u):
      return unroll(self.env, env_state, act, key_u, self.config.unroll_length, pool, self._split)

    env_state, data = jax.lax.scan(
      one, ts.env_state, jax.random.split(key_unrolls, self.config.num_unrolls)
    )
    return env_state, self._split(data, axis=2)

  def _split_keys(self, key: jax.Array, n: int) -> tuple[jax.Array, jax.Array | None]:
    """`n` keys, plus one for `posterior_input_noise` (None without noise). The extra key is
    split off only when noise is on, so runs without it keep their key stream."""
    if self.config.posterior_input_noise:
      keys = jax.random.split(key, n + 1)
      return keys[:n], keys[n]
    return jax.random.split(key, n), None

  def posterior_obs(self, obs: jax.Array, obs_n: jax.Array, iteration: jax.Array) -> jax.Array:
    """The observation Q' reads at `iteration`: the normalized one, the raw one
    (`posterior_raw_obs`), or the env's nearness to each goal of the raw one
    (`posterior_nearest_goal`, its scale shrinking with
    `posterior_nearest_goal_final_scale`), to which `posterior_input_noise` is then added."""
    c = self.config
    if c.posterior_nearest_goal:
      scale = c.posterior_nearest_goal_scale
      if c.posterior_nearest_goal_final_scale:
        ratio = c.posterior_nearest_goal_final_scale / scale
        scale = scale * ratio ** _progress(iteration, *c.posterior_sharpen)
      return self.env.env.nearest_goal_features(
        obs,
        scale,
        c.posterior_nearest_goal_softmax,
        c.posterior_nearest_goal_reach,
        c.posterior_nearest_goal_linear,
      )
    return obs if c.posterior_raw_obs else obs_n

  def posterior_inputs(self, key: jax.Array | None, obs_n: jax.Array, action: jax.Array):
    """Q'(s, a)'s inputs (`obs_n`: from `posterior_obs`), with `posterior_input_noise` added
    when it is > 0 and `key` is given (None: the clean inputs, as r_post reads them with
    `posterior_score_noise` off)."""
    sigma = self.config.posterior_input_noise
    if sigma == 0 or key is None:
      return obs_n, action
    key_obs, key_act = jax.random.split(key)
    # noise only where Q' looks: with `posterior_obs_indices` the other entries are dropped by
    # `posterior_fn`, and drawing normals for them (243 of humanoid's 244) would be waste
    idx = self.networks.posterior_obs_indices
    if idx:
      cols = jnp.asarray(idx)
      draw = jax.random.normal(key_obs, obs_n.shape[:-1] + (len(idx),), obs_n.dtype)
      obs_n = obs_n.at[..., cols].add(sigma * draw)
    else:
      obs_n = obs_n + sigma * jax.random.normal(key_obs, obs_n.shape, obs_n.dtype)
    if self.networks.posterior_action:
      action = action + sigma * jax.random.normal(key_act, action.shape, action.dtype)
    return obs_n, action

  def posterior_reward(
    self, post_params, obs_n: jax.Array, data: Transition, key: jax.Array | None = None
  ):
    """r_post `[...]` and Q' accuracy from the *current* posterior, gradients stopped."""
    obs_q, act_q = self.posterior_inputs(key, obs_n, data.action)
    out = jax.lax.stop_gradient(self.networks.posterior_fn(post_params, obs_q, act_q))
    return self.prior.posterior_reward(out, data.code), self.prior.posterior_accuracy(
      out, data.code
    )

  def sgd_step(self, carry, mb, hyper: Hyper):
    """One minibatch: a PPO step and a posterior step. `mb` leaves are `[T, batch_size, ...]`."""
    params, opt_state, post_params, post_opt_state, key = carry
    c = self.config
    (key, key_loss), key_noise = self._split_keys(key, 2)
    (_, m), grads = jax.value_and_grad(losses.ppo_loss, has_aux=True)(
      params,
      self.networks,
      self.prior,
      mb["obs_n"],
      mb["next_obs_n"],
      mb["data"],
      mb["rewards"],
      key_loss,
      discount=c.discounting,
      gae_lambda=c.gae_lambda,
      clipping_epsilon=c.clipping_epsilon,
      entropy_cost=hyper.entropy_cost,
      value_loss_coef=c.value_loss_coef,
      normalize_advantage=c.normalize_advantage,
    )
    updates, opt_state = self.optimizer.update(grads, opt_state)
    params = _apply(params, updates, hyper.learning_rate)

    obs_q, act_q = self.posterior_inputs(key_noise, mb.get("obs_q", mb["obs_n"]), mb["data"].action)
    (_, pm), pgrads = jax.value_and_grad(losses.posterior_loss, has_aux=True)(
      post_params, self.networks, self.prior, obs_q, act_q, mb["data"].code
    )
    pupdates, post_opt_state = self.optimizer.update(pgrads, post_opt_state)
    post_params = _apply(post_params, pupdates, hyper.posterior_learning_rate)
    return (params, opt_state, post_params, post_opt_state, key), {**m, **pm}

  def epoch(self, carry, key_perm: jax.Array, batch: dict, hyper: Hyper):
    """Shuffles the `[S, T, ...]` segments into minibatches and scans `sgd_step` over them."""
    c = self.config
    perm = jax.random.permutation(key_perm, c.num_envs * c.num_unrolls)

    def to_minibatches(x):
      x = x[perm].reshape(c.num_minibatches, c.batch_size, *x.shape[1:])
      return jnp.swapaxes(x, 1, 2)  # [M, T, batch_size, ...]: time-major for GAE

    mbs = self._split(jax.tree.map(to_minibatches, batch), axis=2)
    return jax.lax.scan(lambda cr, mb: self.sgd_step(cr, mb, hyper), carry, mbs)

  def posterior_scale(self, iteration: jax.Array) -> jax.Array | float:
    """The share of lambda paid at `iteration` (`Config.posterior_schedule`): 0 during the
    delay, then a linear ramp to 1; with `posterior_final_share` < 1, a linear fall to it
    (`Config.posterior_fall`). Exactly 1.0 (a Python float, so the program is unchanged)
    without a schedule."""
    delay, ramp = self.config.posterior_schedule
    share = self.config.posterior_final_share
    scale = _progress(iteration, delay, ramp) if delay or ramp else 1.0
    if share < 1.0:
      fall = _progress(iteration, *self.config.posterior_fall)
      scale = jnp.minimum(scale, 1.0 - (1.0 - share) * fall)
    return scale

  # --- the iteration ---------------------------------------------------------------------
  def iteration_keys(self, key: jax.Array) -> tuple[jax.Array, tuple]:
    """One iteration's `key` split into the rollout's key and `learn`'s keys."""
    (key_roll, key_sgd, key_epochs), key_noise = self._split_keys(key, 3)
    return key_roll, (key_sgd, key_epochs, key_noise)

  def iteration(self, ts: LearnerState, key: jax.Array, hyper: Hyper) -> tuple[LearnerState, dict]:
    key_roll, keys_learn = self.iteration_keys(key)
    env_state, data = self.rollout(ts, key_roll)  # [U, T, B, ...]
    return self.learn(ts, env_state, data, keys_learn, hyper)

  def learn(
    self, ts: LearnerState, env_state: State, data: Transition, keys: tuple, hyper: Hyper
  ) -> tuple[LearnerState, dict]:
    """Everything of an iteration after its rollout `data` `[U, T, B, ...]`: observation
    statistics, posterior rewards, the epochs of minibatch updates, metrics. Its own stage so
    that it can be timed and profiled apart from the physics (benchmarks/)."""
    c = self.config
    key_sgd, key_epochs, key_noise = keys
    stats = update_stats(ts.obs_stats, data.obs) if c.normalize_observations else ts.obs_stats
    obs_n = normalize(stats, data.obs, c.normalize_observations)
    next_obs_n = normalize(stats, data.next_obs, c.normalize_observations)
    obs_q = self.posterior_obs(data.obs, obs_n, ts.iteration)
    score_key = key_noise if c.posterior_score_noise else None
    r_post, post_acc = self.posterior_reward(ts.posterior_params, obs_q, data, score_key)
    novelty = cell_novelty(obs_q) if c.posterior_cell_novelty else None
    if novelty is not None:
      r_post = r_post + novelty
    weight = hyper.posterior_weight * self.posterior_scale(ts.iteration)
    rewards = (data.reward + weight * r_post) * c.reward_scaling
    if c.anneal_learning_rate:
      frac = 1.0 - ts.iteration.astype(jnp.float32) / c.num_iterations
      hyper = hyper.replace(learning_rate=hyper.learning_rate * frac)

    def segments(x):  # [U, T, B, ...] -> [B * U, T, ...]
      # Env-major, so that each device's block of segments comes from its own envs.
      x = jnp.moveaxis(x, 2, 0)
      return x.reshape(x.shape[0] * x.shape[1], *x.shape[2:])

    # Only what the losses read is shuffled each epoch (gathers cost memory bandwidth).
    lean = data.replace(
      obs=(), next_obs=(), reward=(), episode_return=(), episode_length=(), nan=(), metrics={}
    )
    # (Q' on raw entries: shuffled with the rest, by the same permutation)
    raw = {"obs_q": obs_q} if c.posterior_raw_obs else {}
    batch = self._split(
      jax.tree.map(
        segments,
        {"obs_n": obs_n, "next_obs_n": next_obs_n, "data": lean, "rewards": rewards, **raw},
      )
    )
    carry = (ts.params, ts.opt_state, ts.posterior_params, ts.posterior_opt_state, key_sgd)
    carry, sgd_metrics = jax.lax.scan(
      lambda cr, k: self.epoch(cr, k, batch, hyper),
      carry,
      jax.random.split(key_epochs, c.num_updates_per_batch),
    )
    params, opt_state, post_params, post_opt_state, _ = carry
    if c.posterior_hold_during_delay and c.posterior_schedule[0]:
      # Q' stays as initialized, not fitted to a code-blind policy, until lambda pays it
      held = ts.iteration < c.posterior_schedule[0]
      keep = lambda old, new: jax.tree.map(lambda o, n: jnp.where(held, o, n), old, new)  # noqa: E731
      post_params = keep(ts.posterior_params, post_params)
      post_opt_state = keep(ts.posterior_opt_state, post_opt_state)

    metrics = {
      **jax.tree.map(jnp.mean, sgd_metrics),
      **finished_episode_stats(data),
      "reward_env": jnp.mean(data.reward),
      "reward_posterior": jnp.mean(r_post),
      "posterior_weight": weight,
      **({"learning_rate": hyper.learning_rate} if c.anneal_learning_rate else {}),
      "posterior_accuracy_rollout": jnp.mean(post_acc),
      **({} if novelty is None else {"reward_cell_novelty": jnp.mean(novelty)}),
      "nan_resets": jnp.sum(data.nan),
      **{f"env/{k}": jnp.mean(v) for k, v in data.metrics.items()},
    }
    new_ts = LearnerState(
      params=params,
      posterior_params=post_params,
      opt_state=opt_state,
      posterior_opt_state=post_opt_state,
      obs_stats=stats,
      env_state=env_state,
      iteration=ts.iteration + 1,
    )
    return new_ts, metrics

  def run(self, ts: LearnerState, key: jax.Array, hyper: Hyper, num_iterations: int):
    """`num_iterations` iterations in one `lax.scan`; iteration i uses `fold_in(key, i)` so a
    resumed run continues the same key stream. Metrics come back stacked `[num_iterations]`."""

    def body(ts, _):
      return self.iteration(ts, jax.random.fold_in(key, ts.iteration), hyper)

    return jax.lax.scan(body, ts, None, length=num_iterations)


def cell_novelty(cells: jax.Array) -> jax.Array:
  """-sum_k f_k log p_k - log N for the nearest-goal softmax `cells` `[..., N]` (f, each state's
  share of each goal's cell), p its mean over every state of the batch: 0 where the N cells are
  visited evenly, -log 2 in a cell visited twice as often, at most log N (p floored at 1/N^2),
  so that a cell few states reach pays more than a crowded one. Returns `[...]`."""
  n = cells.shape[-1]
  visits = jnp.mean(cells.reshape(-1, n), axis=0)
  surprise = -jnp.log(jnp.maximum(visits, 1.0 / n**2))
  return jax.lax.stop_gradient(jnp.sum(cells * surprise, axis=-1) - math.log(n))


def _progress(iteration: jax.Array, start: int, length: int) -> jax.Array:
  """0 before iteration `start`, rising linearly to 1 at `start + length` (iterations)."""
  t = (iteration - start).astype(jnp.float32)
  return jnp.clip((t + 1.0) / max(length, 1), 0.0, 1.0)


def make_env(config: Config, worlds: int):
  """`config`'s env on `config.physics`, with Warp room for `worlds` env copies (every copy the
  program that steps it vmaps over)."""
  # Only where they are on: the other envs' constructors do not take them.
  speed_options: dict = {"forward_ramp": True} if config.forward_ramp else {}
  if config.velocity_average_s:
    speed_options["velocity_average_s"] = config.velocity_average_s
  return envs_mjx.make(
    config.env,
    physics=config.physics,
    worlds=worlds,
    contacts_per_world=config.warp_contacts_per_world,
    constraints_per_world=config.warp_constraints_per_world,
    **speed_options,
  )


def make_learner(
  config: Config,
  data_parallel: bool = True,
  full_restart: bool = False,
  worlds: int | None = None,
) -> Learner:
  """Env, prior and networks for `config` (resolved here), and the data-parallel layout over
  `config.num_devices` devices (`data_parallel=False`: none, e.g. to evaluate or load).
  `full_restart`: the wrapper's restart-everything variant, for speed comparisons. `worlds`:
  env copies the program steps at once (default `num_envs`; a sweep's G points x `num_envs`),
  which sizes Warp's contact and constraint buffers."""
  config = config.resolved()
  if config.physics == "warp":
    if full_restart:
      raise ConfigError("full_restart selects every field of the state: JAX physics only")
    if data_parallel and parallel.resolve_num_devices(config.num_devices) > 1:
      raise ConfigError("--physics warp steps on one device: use --num-devices 1")
  env = make_env(config, config.num_envs if worlds is None else worlds)
  prior = make_prior(
    config.latent,
    config.latent_dim,
    config.posterior_logprob_min,
    centered=config.center_posterior_reward,
    nonnegative=config.nonnegative_posterior_reward,
    periodic=config.posterior_periodic,
  )
  tenv = TrainingEnv(env, prior, config.episode_length, full_restart=full_restart)
  outside = [i for i in config.posterior_obs_indices if i >= tenv.obs_size]
  if outside:
    raise ConfigError(
      f"posterior_obs_indices {outside} are outside {config.env}'s observation "
      f"(entries 0..{tenv.obs_size - 1})"
    )
  posterior_obs_size = 0  # Q' reads the observation itself
  if config.posterior_nearest_goal:
    features = getattr(env, "nearest_goal_features", None)
    if features is None:
      raise ConfigError(
        f"{config.env} has no goals: --posterior-nearest-goal is for goal envs "
        f"({', '.join(n for n in envs_mjx.names() if envs_mjx.spec(n).outcome.discrete)})"
      )
    obs = jax.ShapeDtypeStruct((tenv.obs_size,), jnp.float32)
    posterior_obs_size = jax.eval_shape(features, obs).shape[-1]
  networks = nets.make_networks(
    tenv.obs_size,
    tenv.action_size,
    prior.encoded_size,
    prior.posterior_size,
    config.policy_hidden,
    config.value_hidden,
    config.posterior_hidden,
    config.network_dtype,
    config.posterior_obs_indices,
    config.posterior_action,
    config.posterior_monotone,
    posterior_obs_size,
    config.policy_min_std,
  )
  par = (
    parallel.make_parallel(config.num_devices, config.num_envs, config.batch_size)
    if data_parallel
    else None
  )
  return Learner(config, tenv, networks, prior, par)
