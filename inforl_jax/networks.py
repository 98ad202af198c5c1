"""Policy pi(a | s, c), value V(s, c) and posterior Q'(s, a): plain MLPs (paper: 2 x 256).

The policy is a tanh-squashed diagonal Gaussian: it samples a raw action `u`, the env gets
`tanh(u)`; PPO ratios are taken on `u`, where the tanh Jacobian cancels.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
from flax import struct

_MIN_STD = 1e-3


class MLP(nn.Module):
  hidden: Sequence[int]
  out: int
  final_scale: float = 1.0
  dtype: str = "float32"
  """Compute dtype of the matmuls and activations; parameters and the output stay float32."""

  @nn.compact
  def __call__(self, x: jax.Array) -> jax.Array:
    for h in self.hidden:
      x = nn.swish(nn.Dense(h, kernel_init=nn.initializers.lecun_uniform(), dtype=self.dtype)(x))
    # A small last layer keeps the initial policy near zero mean so early episodes are not
    # dominated by saturated (|tanh| ~ 1) actions.
    out = nn.Dense(
      self.out,
      kernel_init=nn.initializers.variance_scaling(self.final_scale, "fan_in", "uniform"),
      dtype=self.dtype,
    )(x)
    return out.astype(jnp.float32)  # log-probs, ratios and losses in float32 whatever the dtype


class _PositiveDense(nn.Module):
  """Dense layer with weights softplus(sqrt(n) theta) / n > 0 (n = fan_in): a positively weighted
  mean of its inputs, so that the pre-activations stay O(1) at any width and the layer is
  increasing. theta ~ N(0, 1/n), the scale of a plain layer's weights, so that an Adam step
  changes the weights as much, relative to their size, as it changes a plain layer's."""

  features: int
  bias_range: float
  dtype: str = "float32"

  @nn.compact
  def __call__(self, x: jax.Array) -> jax.Array:
    n = x.shape[-1]
    theta = self.param("theta", nn.initializers.normal(n**-0.5), (n, self.features))
    r = self.bias_range
    b = self.param(
      "bias", lambda key, shape: jax.random.uniform(key, shape) * (2 * r) - r, (self.features,)
    )
    w = jax.nn.softplus(theta * n**0.5) / n
    return jnp.dot(x.astype(self.dtype), w.astype(self.dtype)) + b.astype(self.dtype)


class MonotoneMLP(nn.Module):
  """An MLP whose output is non-decreasing in every input: positive weights and tanh, which
  increases. (Swish does not, and ReLU would give only convex functions.) Positive sums of
  shifted tanh steps approximate any increasing function of one input; the first layer's
  biases spread those steps over the inputs' range (+-3: a normalized entry, or a velocity in
  m/s)."""

  hidden: Sequence[int]
  out: int
  dtype: str = "float32"

  @nn.compact
  def __call__(self, x: jax.Array) -> jax.Array:
    for i, h in enumerate(self.hidden):
      # a positively weighted mean of tanh outputs is mostly well inside (-1, 1): the factor 2
      # keeps the next tanh out of its linear range, where the layers would add nothing
      x = jnp.tanh(2.0 * _PositiveDense(h, 3.0 if i == 0 else 0.5, self.dtype)(x))
    # + 0.5, the mean of U(0, 1): an untrained Q' guesses near the prior mean
    return _PositiveDense(self.out, 0.5, self.dtype)(x).astype(jnp.float32) + 0.5


@struct.dataclass
class NetworkParams:
  policy: dict
  value: dict


@dataclasses.dataclass(frozen=True)
class Networks:
  """The three MLPs and the input layout they expect."""

  policy: MLP
  value: MLP
  posterior: MLP | MonotoneMLP
  obs_size: int
  code_size: int
  action_size: int
  posterior_obs_indices: tuple[int, ...] = ()
  """Observation entries Q' sees (empty = all)."""
  posterior_action: bool = True
  """Whether Q' sees the action."""
  posterior_obs_size: int = 0
  """Size of the observation Q' is given, when it is not the policy's (features of it);
  0 = `obs_size`."""
  min_std: float = _MIN_STD
  """Floor on the raw-action std."""

  def _posterior_in(self, obs: jax.Array, action: jax.Array) -> jax.Array:
    if self.posterior_obs_indices:
      obs = obs[..., jnp.asarray(self.posterior_obs_indices)]
    return jnp.concatenate([obs, action], -1) if self.posterior_action else obs

  def init(self, key: jax.Array) -> tuple[NetworkParams, dict]:
    key_pi, key_v, key_q = jax.random.split(key, 3)
    sc = jnp.zeros((1, self.obs_size + self.code_size))
    obs_q = jnp.zeros((1, self.posterior_obs_size or self.obs_size))
    sa = self._posterior_in(obs_q, jnp.zeros((1, self.action_size)))
    params = NetworkParams(policy=self.policy.init(key_pi, sc), value=self.value.init(key_v, sc))
    return params, self.posterior.init(key_q, sa)

  def policy_dist(self, params: NetworkParams, obs: jax.Array, code_enc: jax.Array):
    """`(loc, scale)` of the raw-action Gaussian `[..., action_size]` each."""
    out = self.policy.apply(params.policy, jnp.concatenate([obs, code_enc], -1))
    loc, scale = jnp.split(out, 2, axis=-1)
    return loc, jax.nn.softplus(scale) + self.min_std

  def value_fn(self, params: NetworkParams, obs: jax.Array, code_enc: jax.Array) -> jax.Array:
    """V(s, c) `[...]`."""
    return self.value.apply(params.value, jnp.concatenate([obs, code_enc], -1))[..., 0]

  def posterior_fn(self, post_params: dict, obs: jax.Array, action: jax.Array) -> jax.Array:
    """Q'(s, a) `[..., posterior_size]` (a prediction of c, or logits), from the entries of
    `obs` `[..., obs_size]` and `action` that it is configured to see."""
    return self.posterior.apply(post_params, self._posterior_in(obs, action))


def make_networks(
  obs_size: int,
  action_size: int,
  code_size: int,
  posterior_size: int,
  policy_hidden=(256, 256),
  value_hidden=(256, 256),
  posterior_hidden=(256, 256),
  dtype: str = "float32",
  posterior_obs_indices=(),
  posterior_action: bool = True,
  posterior_monotone: bool = False,
  posterior_obs_size: int = 0,
  policy_min_std: float = _MIN_STD,
) -> Networks:
  posterior_net = MonotoneMLP if posterior_monotone else MLP
  return Networks(
    policy=MLP(tuple(policy_hidden), 2 * action_size, final_scale=0.01, dtype=dtype),
    value=MLP(tuple(value_hidden), 1, dtype=dtype),
    posterior=posterior_net(tuple(posterior_hidden), posterior_size, dtype=dtype),
    obs_size=obs_size,
    code_size=code_size,
    action_size=action_size,
    posterior_obs_indices=tuple(posterior_obs_indices),
    posterior_action=posterior_action,
    min_std=policy_min_std,
    posterior_obs_size=posterior_obs_size,
  )


# --- tanh-squashed Gaussian ---------------------------------------------------------------
def sample_raw(key: jax.Array, loc: jax.Array, scale: jax.Array) -> jax.Array:
  return loc + scale * jax.random.normal(key, loc.shape)


def raw_log_prob(raw: jax.Array, loc: jax.Array, scale: jax.Array) -> jax.Array:
  """log N(raw; loc, scale) summed over action dims `[...]`."""
  z = (raw - loc) / scale
  return jnp.sum(-0.5 * z * z - jnp.log(scale) - 0.5 * jnp.log(2 * jnp.pi), axis=-1)


def tanh_log_det_jacobian(raw: jax.Array) -> jax.Array:
  """log |d tanh(u)/du| summed `[...]`, in the overflow-free form 2(log 2 - u - softplus(-2u))."""
  return jnp.sum(2.0 * (jnp.log(2.0) - raw - jax.nn.softplus(-2.0 * raw)), axis=-1)


def entropy(key: jax.Array, loc: jax.Array, scale: jax.Array) -> jax.Array:
  """One-sample estimate of the squashed distribution's entropy `[...]`."""
  gauss = jnp.sum(0.5 + 0.5 * jnp.log(2 * jnp.pi) + jnp.log(scale), axis=-1)
  return gauss + tanh_log_det_jacobian(sample_raw(key, loc, scale))
