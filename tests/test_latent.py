import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from inforl_jax.latent import make_prior


def test_continuous_sample_range_and_shape():
  p = make_prior("continuous", 2)
  c = p.sample(jax.random.PRNGKey(0), (1000,))
  assert c.shape == (1000, 2)
  assert float(c.min()) >= 0 and float(c.max()) <= 1
  assert abs(float(c.mean()) - 0.5) < 0.03
  np.testing.assert_allclose(p.encode(jnp.array([0.0, 0.5, 1.0])), [-1, 0, 1])


def test_categorical_sample_is_one_hot_uniform():
  p = make_prior("categorical", 4)
  c = p.sample(jax.random.PRNGKey(1), (4000,))
  assert c.shape == (4000, 4)
  np.testing.assert_allclose(c.sum(-1), 1.0)
  np.testing.assert_allclose(c.mean(0), 0.25, atol=0.03)


def test_continuous_posterior_reward_sign_and_scale():
  p = make_prior("continuous", 1)
  c = p.sample(jax.random.PRNGKey(2), (20000,))
  assert float(jnp.max(jnp.abs(p.posterior_reward(c, c)))) == 0.0  # exact posterior: 0
  mean_guess = jnp.full_like(c, 0.5)
  r = p.posterior_reward(mean_guess, c)
  assert float(r.max()) <= 0.0
  assert abs(float(r.mean()) + 1 / 12) < 0.003  # chance level is -Var(U(0,1)) = -1/12
  # closer predictions earn more
  assert float(p.posterior_reward(c + 0.1, c).mean()) > float(p.posterior_reward(c + 0.3, c).mean())
  np.testing.assert_allclose(p.posterior_loss(mean_guess, c), -r, rtol=1e-6)


def test_centered_continuous_posterior_reward_is_zero_at_chance():
  p = make_prior("continuous", 2, centered=True)
  c = p.sample(jax.random.PRNGKey(3), (40000,))
  r = p.posterior_reward(jnp.full_like(c, 0.5), c)
  assert abs(float(r.mean())) < 0.003  # dim/12 - E||0.5 - c||^2 = 0
  np.testing.assert_allclose(p.posterior_reward(c, c), 2 / 12, rtol=1e-6)  # exact: +dim/12
  plain = make_prior("continuous", 2)
  np.testing.assert_allclose(
    p.posterior_reward(c + 0.2, c) - plain.posterior_reward(c + 0.2, c), 2 / 12, rtol=1e-5
  )
  k = make_prior("categorical", 3)  # categorical rewards are already 0 at chance: unchanged
  logits = jax.random.normal(jax.random.PRNGKey(4), (8, 3))
  code = k.sample(jax.random.PRNGKey(5), (8,))
  np.testing.assert_array_equal(
    make_prior("categorical", 3, centered=True).posterior_reward(logits, code),
    k.posterior_reward(logits, code),
  )


def test_nonnegative_posterior_reward_clips_only_below_zero():
  p = make_prior("continuous", 1, centered=True, nonnegative=True)
  centered = make_prior("continuous", 1, centered=True)
  code = jnp.array([[0.0], [0.0], [0.5]])
  out = jnp.array([[0.1], [0.6], [0.5]])  # errors 0.01 and 0.36 (worse than chance), exact
  np.testing.assert_allclose(
    centered.posterior_reward(out, code), [1 / 12 - 0.01, 1 / 12 - 0.36, 1 / 12], rtol=1e-5
  )
  np.testing.assert_allclose(p.posterior_reward(out, code), [1 / 12 - 0.01, 0.0, 1 / 12], rtol=1e-5)
  np.testing.assert_array_equal(p.posterior_loss(out, code), centered.posterior_loss(out, code))
  with pytest.raises(ValueError, match="centered continuous"):
    make_prior("continuous", 1, nonnegative=True)
  with pytest.raises(ValueError, match="centered continuous"):
    make_prior("categorical", 3, centered=True, nonnegative=True)


def test_periodic_code_is_one_at_zero_and_one_with_the_line_scale():
  """Q' of a periodic code predicts its point on the circle: codes 0 and 1 (and 0.05 and 0.95)
  are as close as on the circle; centred, exact scores dim/12 and the circle's centre 0."""
  p = make_prior("continuous", 1, centered=True, nonnegative=True, periodic=True)
  assert p.posterior_size == p.encoded_size == 2 and p.size == 1
  np.testing.assert_allclose(p.encode(jnp.array([[0.0], [1.0]])), [[1, 0], [1, 0]], atol=1e-6)
  code = jnp.array([[0.0], [0.25], [0.95]])
  exact = p.posterior_target(code)
  np.testing.assert_allclose(
    exact, [[1, 0], [0, 1], [math.cos(1.9 * math.pi), math.sin(1.9 * math.pi)]], atol=1e-6
  )
  np.testing.assert_allclose(p.posterior_reward(exact, code), 1 / 12, rtol=1e-5)
  np.testing.assert_allclose(p.posterior_accuracy(exact, code), 1.0, atol=1e-5)
  np.testing.assert_allclose(p.posterior_reward(jnp.zeros((3, 2)), code), 0.0, atol=1e-7)
  # Q' reading 0.05 for a code of 0.95 is 0.1 off around the circle, not 0.9 along the line
  near = p.posterior_target(jnp.array([[0.05]]))
  far = p.posterior_target(jnp.array([[0.5]]))
  c = jnp.array([[0.95]])
  assert float(p.posterior_reward(near, c)[0]) > 0.05 and float(p.posterior_reward(far, c)[0]) == 0
  np.testing.assert_allclose(p.posterior_accuracy(near, c), 0.8, rtol=1e-4)
  np.testing.assert_allclose(p.posterior_accuracy(far, c), 0.1, rtol=1e-4)
  # a small error counts as on the line: 1/12 - (2 pi e)^2 / 12 for an angle error e
  e = 1e-2
  off = p.posterior_target(jnp.array([[0.25 + e]]))
  np.testing.assert_allclose(
    p.posterior_reward(off, jnp.array([[0.25]])), 1 / 12 - (2 * math.pi * e) ** 2 / 12, rtol=1e-3
  )
  np.testing.assert_allclose(p.posterior_loss(exact, code), 0.0, atol=1e-7)
  with pytest.raises(ValueError, match="periodic"):
    make_prior("categorical", 3, periodic=True)


@pytest.mark.parametrize("k", [2, 3, 4])
def test_categorical_posterior_reward_chance_zero_perfect_logk(k):
  p = make_prior("categorical", k, logprob_min=-10.0)
  codes = jax.nn.one_hot(jnp.arange(k), k)
  uniform = jnp.zeros((k, k))
  np.testing.assert_allclose(p.posterior_reward(uniform, codes), 0.0, atol=1e-6)
  confident_right = 50.0 * codes
  np.testing.assert_allclose(p.posterior_reward(confident_right, codes), math.log(k), atol=1e-5)
  confident_wrong = 50.0 * jnp.roll(codes, 1, axis=1)
  np.testing.assert_allclose(
    p.posterior_reward(confident_wrong, codes), -10.0 + math.log(k), atol=1e-5
  )
  # the loss is the cross-entropy (log K at chance)
  np.testing.assert_allclose(p.posterior_loss(uniform, codes), math.log(k), atol=1e-6)
  np.testing.assert_allclose(p.posterior_accuracy(confident_right, codes), 1.0)
  np.testing.assert_allclose(p.posterior_accuracy(confident_wrong, codes), 0.0)


def test_grid_covers_prior():
  np.testing.assert_allclose(
    make_prior("continuous", 1).grid(4)[:, 0], [0.125, 0.375, 0.625, 0.875]
  )
  g = make_prior("categorical", 3).grid(6)
  np.testing.assert_allclose(g.argmax(-1), [0, 1, 2, 0, 1, 2])
