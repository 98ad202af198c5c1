import jax.numpy as jnp
import numpy as np

from inforl_jax.normalization import init_stats, normalize, update_stats


def test_running_stats_match_numpy_over_batches():
  rng = np.random.default_rng(0)
  batches = [rng.normal(3.0, 2.0, size=(n, 4)) for n in (5, 50, 17)]
  s = init_stats(4)
  for b in batches:
    s = update_stats(s, jnp.asarray(b, jnp.float32))
  allx = np.concatenate(batches)
  np.testing.assert_allclose(s.mean, allx.mean(0), rtol=1e-4)
  np.testing.assert_allclose(s.std, allx.std(0), rtol=1e-3)
  z = normalize(s, jnp.asarray(allx, jnp.float32))
  np.testing.assert_allclose(np.asarray(z).mean(0), 0, atol=1e-3)
  np.testing.assert_allclose(normalize(s, jnp.ones((2, 4)), enabled=False), 1.0)


def test_masked_entries_are_ignored():
  x = jnp.array([[1.0], [3.0], [1000.0]])
  s = update_stats(init_stats(1), x, mask=jnp.array([1.0, 1.0, 0.0]))
  np.testing.assert_allclose(s.mean, [2.0])
  np.testing.assert_allclose(s.count, 2.0)
