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
  """Continuous: add dim/12 to the reward, so that predicting the prior mean scores 0."""
  nonnegative: bool = False
  """Continuous, centered: the reward is clipped below at 0."""
  periodic: bool = False
  """Continuous: the networks read, and Q' predicts, each entry's point (cos 2 pi c, sin 2 pi c)
  on the unit circle, not c, so that codes 0 and 1 are one; Q''s error counts 1/12 as much, so
  that r_post has the line's scale (1/12 a dim for an exact Q', 0 for one that predicts the
  circle's centre)."""

  @property
  def size(self) -> int:
    """Length of a stored code vector, of the code as the networks read it (`encode`), and of
    Q''s output (a prediction of c, or K logits)."""
    return self.dim

  @property
  def encoded_size(self) -> int:
    """Length of the code as the policy and value read it (`encode`)."""
    return 2 * self.dim if self.periodic else self.size

  @property
  def posterior_size(self) -> int:
    """Length of Q''s output (a prediction of `posterior_target`, or K logits): always the
    encoded code's, two entries a dim on the circle when `periodic`."""
    return self.encoded_size

  def posterior_target(self, code: jax.Array) -> jax.Array:
    """What Q' regresses on for a continuous code `[..., size]`: the code, or its points on
    the circle `[..., 2 * dim]` (`periodic`)."""
    if not self.periodic:
      return code
    angle = 2.0 * math.pi * code
    return jnp.concatenate([jnp.cos(angle), jnp.sin(angle)], axis=-1)

  def _sq_error(self, out: jax.Array, code: jax.Array) -> jax.Array:
    """Q''s squared error in the line's units (a periodic code's counts 1/12: see `periodic`)."""
    err = jnp.sum(jnp.square(out - self.posterior_target(code)), axis=-1)
    return err / 12.0 if self.periodic else err

  def sample(self, key: jax.Array, shape: tuple[int, ...] = ()) -> jax.Array:
    """Draws codes of shape `[*shape, size]`."""
    if self.kind == "continuous":
      return jax.random.uniform(key, (*shape, self.dim))
    idx = jax.random.randint(key, shape, 0, self.dim)
    return jax.nn.one_hot(idx, self.dim)

  def encode(self, code: jax.Array) -> jax.Array:
    """Network input for a code `[..., size]` -> `[..., encoded_size]`: continuous codes are
    centred to [-1, 1] so the code has the same scale as normalized observations; periodic ones
    are their points on the circle, so that the policy's first, smooth dependence on the code
    already goes round a circle that Q' can read; one-hot codes are used as they are."""
    if self.periodic:
      return self.posterior_target(code)
    if self.kind == "continuous":
      return 2.0 * code - 1.0
    return code

  def posterior_loss(self, out: jax.Array, code: jax.Array) -> jax.Array:
    """Per-sample training loss of Q' `[...]`: squared error (continuous), cross-entropy
    (categorical)."""
    if self.kind == "continuous":
      return self._sq_error(out, code)
    return -jnp.sum(code * jax.nn.log_softmax(out), axis=-1)

  def posterior_reward(self, out: jax.Array, code: jax.Array) -> jax.Array:
    """r_post `[...]`, higher when Q' recovers the code.

    Continuous: -||Q'(s,a) - c||^2 (0 when exact; -dim/12 on average for a posterior that
    always predicts the prior mean; `periodic`: the same, with the circle's points and centre),
    plus dim/12 when `centered`, then clipped below at 0 when `nonnegative`.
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
    continuous codes 1 - ||error|| / sqrt(dim) clipped at 0 (1 = exact); for periodic ones
    1 - 2 * the RMS distance around the circle of the decoded code (0 = opposite)."""
    if self.kind == "continuous":
      if self.periodic:  # the decoded code's distance around the circle, at most 1/2
        dec = jnp.arctan2(out[..., self.dim :], out[..., : self.dim]) / (2.0 * math.pi)
        d = jnp.abs(jnp.mod(dec - code + 0.5, 1.0) - 0.5)
        return jnp.clip(1.0 - 2.0 * jnp.sqrt(jnp.mean(jnp.square(d), axis=-1)), 0.0, 1.0)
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


def make_prior(
  kind: str,
  dim: int,
  logprob_min: float = -10.0,
  centered: bool = False,
  nonnegative: bool = False,
  periodic: bool = False,
) -> LatentPrior:
  if kind not in ("continuous", "categorical"):
    raise ValueError(f"unknown latent type {kind!r}; use continuous or categorical")
  if nonnegative and not (centered and kind == "continuous"):
    raise ValueError("a nonnegative posterior reward needs a centered continuous code")
  if periodic and kind != "continuous":
    raise ValueError("a periodic code needs a continuous code")
  return LatentPrior(
    kind, dim, logprob_min, centered=centered, nonnegative=nonnegative, periodic=periodic
  )
