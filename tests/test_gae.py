import numpy as np
import pytest

from inforl_jax.gae import compute_gae


def reference_gae(r, v, nv, term, trunc, gamma, lam):
  """Plain-Python GAE: episode boundaries cut the recursion; only termination drops the
  bootstrap."""
  T, B = r.shape
  adv = np.zeros((T, B))
  for b in range(B):
    acc = 0.0
    for t in reversed(range(T)):
      delta = r[t, b] + gamma * (1 - term[t, b]) * nv[t, b] - v[t, b]
      done = max(term[t, b], trunc[t, b])
      acc = delta + gamma * lam * (1 - done) * acc
      adv[t, b] = acc
  return adv, adv + v


@pytest.mark.parametrize("gamma,lam", [(0.97, 0.95), (0.99, 1.0), (0.9, 0.0)])
def test_gae_matches_python_reference(gamma, lam):
  rng = np.random.default_rng(0)
  T, B = 7, 5
  r, v, nv = (rng.normal(size=(T, B)) for _ in range(3))
  term = (rng.random((T, B)) < 0.15).astype(np.float32)
  trunc = ((rng.random((T, B)) < 0.15) & (term == 0)).astype(np.float32)
  adv, tgt = compute_gae(r, v, nv, term, trunc, gamma, lam)
  ref_adv, ref_tgt = reference_gae(r, v, nv, term, trunc, gamma, lam)
  np.testing.assert_allclose(adv, ref_adv, rtol=1e-5, atol=1e-5)
  np.testing.assert_allclose(tgt, ref_tgt, rtol=1e-5, atol=1e-5)


def test_truncation_bootstraps_and_termination_does_not():
  r, v, nv = np.zeros((1, 2)), np.zeros((1, 2)), np.full((1, 2), 10.0)
  adv, _ = compute_gae(r, v, nv, np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]]), 0.5, 0.9)
  np.testing.assert_allclose(adv, [[0.0, 5.0]])
