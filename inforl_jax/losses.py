"""Loss functions: PPO (clipped surrogate + value + entropy) and the posterior's."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from inforl_jax import networks as nets
from inforl_jax.gae import compute_gae
from inforl_jax.latent import LatentPrior
from inforl_jax.rollout import Transition


def ppo_loss(
  params: nets.NetworkParams,
  networks: nets.Networks,
  prior: LatentPrior,
  obs: jax.Array,
  next_obs: jax.Array,
  data: Transition,
  rewards: jax.Array,
  key: jax.Array,
  *,
  discount: float,
  gae_lambda: float,
  clipping_epsilon: float,
  entropy_cost: jax.Array,
  value_loss_coef: float,
  normalize_advantage: bool,
) -> tuple[jax.Array, dict]:
  """PPO loss on one minibatch of segments, laid out time-major `[T, B, ...]`.

  `obs`/`next_obs` are already normalized; `rewards` is the scaled total reward
  `(r_env + lambda r_post) * reward_scaling`. Advantages are computed here with the current
  value network (as Brax does), so every epoch sees fresh estimates.
  """
  code = prior.encode(data.code)
  loc, scale = networks.policy_dist(params, obs, code)
  values = networks.value_fn(params, obs, code)
  next_values = networks.value_fn(params, next_obs, code)
  adv, targets = compute_gae(
    rewards, values, next_values, data.termination, data.truncation, discount, gae_lambda
  )
  if normalize_advantage:
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)

  log_prob = nets.raw_log_prob(data.raw_action, loc, scale)
  ratio = jnp.exp(log_prob - data.log_prob)
  surrogate = jnp.minimum(
    ratio * adv, jnp.clip(ratio, 1 - clipping_epsilon, 1 + clipping_epsilon) * adv
  )
  policy_loss = -jnp.mean(surrogate)
  value_loss = 0.5 * jnp.mean(jnp.square(targets - values))
  ent = jnp.mean(nets.entropy(key, loc, scale))
  total = policy_loss + value_loss_coef * value_loss - entropy_cost * ent
  return total, {
    "policy_loss": policy_loss,
    "value_loss": value_loss,
    "entropy": ent,
    "approx_kl": jnp.mean(data.log_prob - log_prob),
    "clip_fraction": jnp.mean(jnp.abs(ratio - 1) > clipping_epsilon),
  }


def posterior_loss(
  post_params: dict,
  networks: nets.Networks,
  prior: LatentPrior,
  obs: jax.Array,
  action: jax.Array,
  code: jax.Array,
) -> tuple[jax.Array, dict]:
  """Q' regression / classification loss on `[..., ]` samples; the mean is minimized."""
  out = networks.posterior_fn(post_params, obs, action)
  loss = jnp.mean(prior.posterior_loss(out, code))
  return loss, {
    "posterior_loss": loss,
    "posterior_accuracy": jnp.mean(prior.posterior_accuracy(out, code)),
  }
