"""Latent code priors p(c) and what the posterior Q'(s, a) does with them.

A code is always stored as a float vector of `size` entries (`state.info['code']`): the value
itself for continuous codes, the one-hot vector for categorical ones, so every env slot carries a
fixed-shape code whatever the prior.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp


@dataclasses.dataclass(frozen=True)
class LatentPrior:
  """p(c): `continuous` = Uniform(0, 1)^dim, `categorical` = Cat(dim) with uniform p."""

  kind: str
  dim: int
  logprob_min: float = -10.0
  """Categorical: lower clip of log Q'(c | s, a) in the reward (see Config)."""
  centered: bool = False
  """Continuous: add dim/12 to the reward, so that predicting the prior mean (circular: the
  circle's centre) scores 0."""
  nonnegative: bool = False
  """Continuous, centered: the reward is clipped below at 0 (see
  `Config.nonnegative_posterior_reward`)."""
  circular: bool = False
  """Continuous: every entry of c is an angle 2 pi c, so c and c + 1 are the same code (see
  `Config.circular_code`)."""

  @property
  def size(self) -> int:
    """Length of a stored code vector."""
    return self.dim

  @property
  def encoded_size(self) -> int:
    """Length of the code as the policy and value read it (`encode`)."""
    return 2 * self.dim if self.circular else self.dim

  @property
  def posterior_size(self) -> int:
    """Outputs of Q': a prediction of c (continuous), of (cos, sin) 2 pi c per entry
    (circular), or K logits (categorical)."""
    return 2 * self.dim if self.circular else self.dim

  def _circle(self, code: jax.Array) -> jax.Array:
    """`[..., 2 dim]`: (cos 2 pi c, sin 2 pi c) of every entry, cosines first."""
    angle = 2.0 * math.pi * code
    return jnp.concatenate([jnp.cos(angle), jnp.sin(angle)], -1)

  def _sq_error(self, out: jax.Array, code: jax.Array) -> jax.Array:
    """Continuous codes' squared error `[...]`. Circular: the squared chord between Q''s point
    and the code's on the unit circle, over 12, so that a Q' that predicts the circle's centre
    (chance) errs by dim/12 as a linear code's prior mean does: the reward spans the same range
    and lambda keeps its meaning. (Scaled instead to match small errors in code units, over
    (2 pi)^2, a weak code signal earned 3.3x less, and a CPU ant at lambda 20 never left chance.)"""
    if self.circular:
      return jnp.sum(jnp.square(out - self._circle(code)), axis=-1) / 12.0
    return jnp.sum(jnp.square(out - code), axis=-1)

  def sample(self, key: jax.Array, shape: tuple[int, ...] = ()) -> jax.Array:
    """Draws codes of shape `[*shape, size]`."""
    if self.kind == "continuous":
      return jax.random.uniform(key, (*shape, self.dim))
    idx = jax.random.randint(key, shape, 0, self.dim)
    return jax.nn.one_hot(idx, self.dim)

  def encode(self, code: jax.Array) -> jax.Array:
    """Network input for a code `[..., size]`: continuous codes are centred to [-1, 1] so the
    code has the same scale as normalized observations, circular ones become their point
    (cos, sin) on the unit circle `[..., 2 size]`; one-hot codes are used as they are."""
    if self.circular:
      return self._circle(code)
    if self.kind == "continuous":
      return 2.0 * code - 1.0
    return code

  def posterior_loss(self, out: jax.Array, code: jax.Array) -> jax.Array:
    """Per-sample training loss of Q' `[...]`: squared error (continuous; circular: see
    `_sq_error`), cross-entropy (categorical)."""
    if self.kind == "continuous":
      return self._sq_error(out, code)
    return -jnp.sum(code * jax.nn.log_softmax(out), axis=-1)

  def posterior_reward(self, out: jax.Array, code: jax.Array) -> jax.Array:
    """r_post `[...]`, higher when Q' recovers the code.

    Continuous: -||Q'(s,a) - c||^2 (0 when exact; -dim/12 on average for a posterior that
    always predicts the prior mean), plus dim/12 when `centered` (circular: see `_sq_error`),
    then clipped below at 0 when `nonnegative`.
    Categorical: log Q'(c|s,a) + log K, i.e. the variational mutual-information term with the
    code entropy added, so a uniform (chance) posterior gives 0, a perfect one log K, and a
    confident wrong one at least `logprob_min + log K`.
    """
    if self.kind == "continuous":
      r = -self._sq_error(out, code)
      if not self.centered:
        return r
      r = r + self.dim / 12.0
      return jnp.maximum(r, 0.0) if self.nonnegative else r
    logp = jnp.sum(code * jax.nn.log_softmax(out), axis=-1)
    return jnp.maximum(logp, self.logprob_min) + math.log(self.dim)

  def posterior_accuracy(self, out: jax.Array, code: jax.Array) -> jax.Array:
    """Per-sample quality for logging `[...]`: 1 if the argmax is right (categorical); for
    continuous codes 1 - ||error|| / sqrt(dim) clipped at 0 (1 = exact); for circular ones the
    error is each entry's distance around the circle, at most 1/2, doubled."""
    if self.circular:
      n = self.dim
      guess = jnp.arctan2(out[..., n:], out[..., :n]) / (2.0 * math.pi)
      dist = jnp.abs((guess - code + 0.5) % 1.0 - 0.5)
      err = 2.0 * jnp.sqrt(jnp.sum(jnp.square(dist), axis=-1) / n)
      return jnp.clip(1.0 - err, 0.0, 1.0)
    if self.kind == "continuous":
      err = jnp.sqrt(jnp.sum(jnp.square(out - code), axis=-1) / self.dim)
      return jnp.clip(1.0 - err, 0.0, 1.0)
    return (jnp.argmax(out, -1) == jnp.argmax(code, -1)).astype(jnp.float32)

  def grid(self, n: int) -> jax.Array:
    """`n` codes covering the prior evenly `[n, size]`: midpoints of n equal bins on every axis
    of [0, 1] (continuous) or the categories in turn (categorical)."""
    if self.kind == "continuous":
      c = (jnp.arange(n) + 0.5) / n
      return jnp.repeat(c[:, None], self.dim, axis=1)
    return jax.nn.one_hot(jnp.arange(n) % self.dim, self.dim)


def make_prior(kind: str, dim: int, logprob_min: float = -10.0,
               centered: bool = False, circular: bool = False,
               nonnegative: bool = False) -> LatentPrior:
  if kind not in ("continuous", "categorical"):
    raise ValueError(f"unknown latent type {kind!r}; use continuous or categorical")
  if circular and kind != "continuous":
    raise ValueError("a circular code must be continuous; categorical codes have no order")
  if nonnegative and not (centered and kind == "continuous"):
    raise ValueError("a nonnegative posterior reward needs a centered continuous code")
  return LatentPrior(kind, dim, logprob_min, centered=centered, nonnegative=nonnegative,
                     circular=circular)
