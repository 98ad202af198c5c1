"""Running a trained policy with chosen codes: deterministic evaluation episodes."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from inforl_jax.normalization import normalize
from inforl_jax.update import Learner, TrainState


def run_episodes(learner: Learner, ts: TrainState, codes: jax.Array, key: jax.Array,
                 deterministic: bool = True, length: int | None = None) -> dict:
  """One episode per row of `codes [E, code_size]`, the code held fixed, no auto-reset.

  Returns per-step arrays `[steps, E]` (reward, alive mask, posterior output, env metrics) and
  per-episode `return [E]`; steps after an episode ends are masked out by `alive`.
  """
  env = learner.env.env
  length = length or learner.config.episode_length
  act = learner.act_fn(ts.params, ts.obs_stats, deterministic)
  key_reset, key_steps = jax.random.split(key)
  state = jax.vmap(env.reset)(jax.random.split(key_reset, codes.shape[0]))

  def step(carry, key_t):
    state, alive = carry
    _, action, _ = act(key_t, state.obs, codes)
    obs_n = normalize(ts.obs_stats, state.obs, learner.config.normalize_observations)
    post = learner.networks.posterior_fn(ts.posterior_params, obs_n, action)
    nxt = jax.vmap(env.step)(state, action)
    out = {"reward": jnp.where(alive, nxt.reward, 0.0), "alive": alive, "posterior": post,
           "metrics": nxt.metrics}
    return (nxt, alive * (1.0 - nxt.done)), out

  alive0 = jnp.ones((codes.shape[0],), jnp.float32)
  _, traj = jax.lax.scan(step, (state, alive0), jax.random.split(key_steps, length))
  traj["return"] = jnp.sum(traj["reward"], axis=0)
  return traj


def evaluate_codes(learner: Learner, ts: TrainState, key: jax.Array, num_episodes: int) -> dict:
  """Deterministic episodes with codes on an even grid over the prior; summary numbers."""
  prior = learner.prior
  codes = prior.grid(num_episodes)
  traj = jax.jit(lambda ts, k: run_episodes(learner, ts, codes, k))(ts, key)
  traj = jax.device_get(traj)
  alive = np.asarray(traj["alive"])
  acc = np.asarray(prior.posterior_accuracy(jnp.asarray(traj["posterior"]),
                                            jnp.asarray(codes)[None]))
  ret = np.asarray(traj["return"])
  return {
      "codes": np.asarray(codes).tolist(),
      "returns": ret.tolist(),
      "episode_lengths": alive.sum(0).tolist(),
      "mean_return": float(ret.mean()),
      "posterior_accuracy": float((acc * alive).sum() / max(alive.sum(), 1.0)),
  }
