"""End-to-end trainer tests: fast ones on the physics-free toy env, one tiny MJX run per env."""

import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs_mjx
import inforl_jax
from inforl_jax import checkpoint, presets

from conftest import MJX_ENVS, TINY_NETS, tiny_config, toy_config, toy_cost_config


def _leaves_equal(a, b):
  return all(
    np.array_equal(x, y, equal_nan=True)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)
  )


def test_same_seed_same_metrics_different_seed_different():
  train = jax.jit(inforl_jax.make_train(toy_config()))
  _, m1 = train(jax.random.PRNGKey(3))
  _, m2 = train(jax.random.PRNGKey(3))
  _, m3 = train(jax.random.PRNGKey(4))
  assert _leaves_equal(m1, m2)
  assert not np.array_equal(m1["policy_loss"], m3["policy_loss"])


def test_lambda_zero_is_plain_ppo():
  """With lambda = 0 the posterior cannot influence the policy: changing how the posterior
  learns leaves the policy/value trajectory bit-identical."""
  key = jax.random.PRNGKey(0)
  ts_a, _ = jax.jit(inforl_jax.make_train(toy_config(posterior_weight=0.0)))(key)
  ts_b, _ = jax.jit(
    inforl_jax.make_train(toy_config(posterior_weight=0.0, posterior_learning_rate=3e-2))
  )(key)
  assert _leaves_equal(ts_a.params, ts_b.params)
  assert not _leaves_equal(ts_a.posterior_params, ts_b.posterior_params)
  ts_c, _ = jax.jit(
    inforl_jax.make_train(toy_config(posterior_weight=1.0, posterior_learning_rate=3e-2))
  )(key)
  assert not _leaves_equal(ts_a.params, ts_c.params)


def test_posterior_reward_makes_the_policy_encode_the_code():
  """Toy task where every action costs reward: plain PPO learns to spend less, InfoRL spends
  reward to make the code recoverable from (s, a)."""
  cfg = toy_cost_config(latent="categorical", latent_dim=2)
  out = {}
  for lam in (0.0, 1.0):
    _, m = jax.jit(inforl_jax.make_train(cfg.replace(posterior_weight=lam)))(jax.random.PRNGKey(0))
    out[lam] = jax.device_get(m)
  plain, info = out[0.0], out[1.0]
  assert plain["episode_return"][-1] > plain["episode_return"][0] + 3.0  # PPO learns the task
  assert info["posterior_accuracy_rollout"][-3:].min() > 0.98
  # Plain PPO's policy also ends up leaking the code here (any small action is optimal, so
  # nothing removes the code-dependence of its random init once the noise shrinks), so compare
  # the whole curve: InfoRL makes the code readable much sooner.
  assert info["reward_posterior"].mean() > plain["reward_posterior"].mean() + 0.1
  assert info["episode_return"][-1] < plain["episode_return"][-1]  # it paid for the signal


def test_host_train_writes_run_dir_and_resumes(tmp_path):
  cfg = toy_config(out=str(tmp_path), run_name="r")
  s = inforl_jax.train(cfg, quiet=True)
  run = tmp_path / "r"
  assert s["run_dir"] == str(run)
  assert json.loads((run / "config.json").read_text())["env"] == "toy_point"
  rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
  assert [r["iteration"] for r in rows] == [1, 2, 3]
  assert all(np.isfinite(r["policy_loss"]) for r in rows)
  assert os.listdir(run / "tb")
  assert checkpoint.latest_step(str(run / "checkpoints")) == 3
  ev = json.loads((run / "eval" / "evaluation.json").read_text())
  assert ev["settings"]["episodes_per_code"] == 4 and ev["run"]["iteration"] == 3
  assert s["evaluation"]["summary"] == ev["summary"]

  # interrupted after iteration 3's row but before its checkpoint: resume redoes iteration 3,
  # and its row is there once
  shutil.rmtree(run / "checkpoints" / "3")
  inforl_jax.train(resume=str(run), quiet=True, evaluate=False)
  rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
  assert [r["iteration"] for r in rows] == [1, 2, 3]
  assert checkpoint.latest_step(str(run / "checkpoints")) == 3

  learner, ts = inforl_jax.load(str(run))
  assert int(ts.iteration) == 3

  # a finished run trained on to a larger budget; a budget below what it has done is refused
  inforl_jax.train(
    resume=str(run), quiet=True, evaluate=False, total_steps=cfg.total_steps * 5 // 3
  )
  rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
  assert [r["iteration"] for r in rows] == [1, 2, 3, 4, 5]
  assert json.loads((run / "config.json").read_text())["total_steps"] == cfg.total_steps * 5 // 3
  with pytest.raises(inforl_jax.ConfigError, match="already trained"):
    inforl_jax.train(resume=str(run), quiet=True, evaluate=False, total_steps=cfg.total_steps)

  with pytest.raises(inforl_jax.ConfigError, match="already holds a run"):
    inforl_jax.train(cfg, quiet=True)


def _tensorboard_steps(tb_dir, tag):
  """The steps at which `tag` was logged, over every TensorBoard event file in `tb_dir`."""
  from tensorboardX.proto.event_pb2 import Event

  steps = []
  for name in sorted(os.listdir(tb_dir)):
    data = open(os.path.join(tb_dir, name), "rb").read()
    i = 0
    while i < len(data):  # TFRecord: length (8), its crc (4), the record, its crc (4)
      (n,) = struct.unpack("<Q", data[i : i + 8])
      event = Event.FromString(data[i + 12 : i + 12 + n])
      i += 12 + n + 4
      steps += [event.step for v in event.summary.value if v.tag == tag]
  return steps


KILL_SCRIPT = """
import envs_mjx, inforl_jax, conftest
envs_mjx.register("toy_hang", envs_mjx.EnvSpec("toy_env", "PointEnv", {{"hang_after_steps": {hang}}},
                                               outcome=envs_mjx.final_metric("position")))
inforl_jax.train(conftest.toy_config(env="toy_hang", out={out!r}, run_name="r", log_every=2,
                                     checkpoint_every=4, total_steps={steps}, eval_episodes=-1),
                 quiet=True)
"""


def test_run_killed_between_a_log_row_and_its_checkpoint_resumes_exactly(tmp_path):
  """SIGKILL after iteration 6's metrics row but before checkpoint 8 (checkpoints every 4
  iterations): the resumed run restarts at checkpoint 4 and metrics.jsonl and TensorBoard hold
  every iteration once."""
  cfg = toy_config(log_every=2, checkpoint_every=4)
  per_iteration = cfg.steps_per_iteration
  script = tmp_path / "run.py"
  script.write_text(
    KILL_SCRIPT.format(hang=6 * per_iteration, out=str(tmp_path), steps=10 * per_iteration)
  )
  tests_dir = os.path.dirname(os.path.abspath(__file__))
  proc = subprocess.Popen(
    [sys.executable, str(script)], cwd=str(tmp_path), env={**os.environ, "PYTHONPATH": tests_dir}
  )
  run = tmp_path / "r"
  try:
    deadline = time.time() + 600
    while not any(r["iteration"] == 6 for r in _rows(run)):
      assert proc.poll() is None and time.time() < deadline, "the run ended before iteration 6"
      time.sleep(0.05)
    time.sleep(1.0)  # it now hangs in iteration 7
    assert proc.poll() is None
    assert checkpoint.latest_step(str(run / "checkpoints")) == 4
    assert [r["iteration"] for r in _rows(run)] == [2, 4, 6]
  finally:
    proc.kill()
    proc.wait()

  envs_mjx.register(
    "toy_hang", envs_mjx.EnvSpec("toy_env", "PointEnv", outcome=envs_mjx.final_metric("position"))
  )
  inforl_jax.train(resume=str(run), quiet=True, evaluate=False)
  rows = _rows(run)
  assert [r["iteration"] for r in rows] == [2, 4, 6, 8, 10]
  assert _tensorboard_steps(run / "tb", "policy_loss") == [r["env_steps"] for r in rows]


def _rows(run):
  """metrics.jsonl's complete rows (a row being written has no newline yet)."""
  path = run / "metrics.jsonl"
  lines = path.read_text().splitlines(keepends=True) if path.exists() else []
  return [json.loads(line) for line in lines if line.endswith("\n")]


def test_warm_start_takes_policy_value_and_stats_and_starts_q_fresh(tmp_path):
  src = toy_config(out=str(tmp_path), run_name="src", total_steps=16 * 2 * 4, eval_episodes=-1)
  inforl_jax.train(src, quiet=True)
  _, ts_src = inforl_jax.load(str(tmp_path / "src"))
  # A step size of 1e-30 leaves float32 weights exactly as they start, so the warm run's policy
  # and value must still be the source's after its iteration; Q' trains at its own rate.
  warm = src.replace(
    run_name="warm",
    init_from=str(tmp_path / "src"),
    posterior_weight=3.0,
    learning_rate=1e-30,
    seed=1,
  )
  inforl_jax.train(warm, quiet=True)
  _, ts = inforl_jax.load(str(tmp_path / "warm"))
  assert _leaves_equal(ts.params, ts_src.params)
  assert int(ts.iteration) == 1
  assert float(ts.obs_stats.count) > float(ts_src.obs_stats.count)
  assert not _leaves_equal(ts.posterior_params, ts_src.posterior_params)
  assert json.loads((tmp_path / "warm" / "config.json").read_text())["init_from"] == str(
    tmp_path / "src"
  )
  record = json.loads((tmp_path / "warm" / "warm_start.json").read_text())
  assert (record["iteration"], record["env_steps"]) == (1, src.steps_per_iteration)
  assert record["sessions"][0]["backend"] == "cpu" and record["config"]["posterior_weight"] == 1.0

  with pytest.raises(inforl_jax.ConfigError, match="its policy_hidden is"):
    inforl_jax.train(warm.replace(run_name="bad", policy_hidden=(16, 16)), quiet=True)
  with pytest.raises(inforl_jax.ConfigError, match="no config.json"):
    inforl_jax.train(warm.replace(run_name="bad", init_from=str(tmp_path / "nowhere")), quiet=True)
  assert not (tmp_path / "bad").exists()  # refused before anything was written
  with pytest.raises(inforl_jax.ConfigError, match="not by make_train"):
    inforl_jax.make_train(warm)


def test_corrupt_checkpoint_gives_clear_error(tmp_path):
  cfg = toy_config(out=str(tmp_path), run_name="r", total_steps=16 * 2 * 4, eval_episodes=-1)
  inforl_jax.train(cfg, quiet=True)
  ckpt = tmp_path / "r" / "checkpoints" / "1"
  for root, _, files in os.walk(ckpt):
    for f in files:
      p = os.path.join(root, f)
      with open(p, "r+b") as fh:
        fh.truncate(max(os.path.getsize(p) // 3, 0))
  with pytest.raises(checkpoint.CheckpointError, match="unreadable"):
    inforl_jax.load(str(tmp_path / "r"))


@pytest.mark.parametrize("name", MJX_ENVS)
def test_tiny_training_run_on_every_env(name):
  """Two iterations of the full jitted update on each real env with its recipe's posterior,
  with episodes cut at 3 steps so the auto-reset runs: finite metrics, codes of the env's prior,
  no NaN resets."""
  recipe = presets.preset(name)
  posterior = {k: recipe[k] for k in presets.PAPER_POSTERIOR if k in recipe}
  cfg = tiny_config(
    name, 4, 2, 4, epochs=1, iterations=2, episode_length=3, **TINY_NETS, **posterior
  )
  ts, m = jax.jit(inforl_jax.make_train(cfg))(jax.random.PRNGKey(0))
  m = jax.device_get(m)
  for k in ("policy_loss", "value_loss", "posterior_loss", "reward_env", "reward_posterior"):
    assert np.all(np.isfinite(m[k])), k
  assert ("reward_cell_novelty" in m) == bool(posterior.get("posterior_cell_novelty"))
  if "reward_cell_novelty" in m:
    assert np.all(np.isfinite(m["reward_cell_novelty"]))
  assert int(ts.iteration) == 2
  assert m["nan_resets"].sum() == 0
  assert m["episodes"].sum() >= 4 * 16 // 3 - 4  # every slot was truncated (or terminated)
  code = np.asarray(ts.env_state.info["code"])
  assert code.shape == (4, envs_mjx.spec(name).latent_dim)


def test_chunk_output_state_has_init_types_so_the_host_loop_compiles_once():
  """A weak-typed leaf in the carried state makes the second chunk recompile (~1 min on CPU)."""
  learner = inforl_jax.make_learner(toy_config())
  ts0 = jax.jit(learner.init)(jax.random.PRNGKey(0))
  run = jax.jit(lambda ts, k: learner.run(ts, k, inforl_jax.Hyper.from_config(learner.config), 1))
  ts1, _ = run(ts0, jax.random.PRNGKey(1))
  sig = lambda t: jax.tree.map(lambda x: (x.shape, x.dtype, x.weak_type), t)  # noqa: E731
  assert sig(ts0) == sig(ts1)
  if hasattr(run, "_cache_size"):
    run(ts1, jax.random.PRNGKey(2))
    assert run._cache_size() == 1


def test_annealed_learning_rate_is_the_step_scaled_by_the_iterations_left():
  """With `anneal_learning_rate` iteration k updates as a constant-rate run would at
  learning_rate * (1 - k / N): the same parameters from the same state, batch and keys."""
  cfg = toy_config(anneal_learning_rate=True)
  n = cfg.num_iterations
  annealed, plain = (
    inforl_jax.make_learner(cfg),
    inforl_jax.make_learner(cfg.replace(anneal_learning_rate=False)),
  )
  hyper = inforl_jax.Hyper.from_config(cfg)
  ts = jax.jit(annealed.init)(jax.random.PRNGKey(0)).replace(iteration=jnp.asarray(2, jnp.int32))
  key_roll, keys = annealed.iteration_keys(jax.random.PRNGKey(1))
  env_state, data = jax.jit(annealed.rollout)(ts, key_roll)
  out, m = jax.jit(annealed.learn)(ts, env_state, data, keys, hyper)
  scaled = hyper.replace(learning_rate=hyper.learning_rate * (1.0 - 2 / n))
  ref, _ = jax.jit(plain.learn)(ts, env_state, data, keys, scaled)
  unscaled, _ = jax.jit(plain.learn)(ts, env_state, data, keys, hyper)
  assert np.allclose(float(m["learning_rate"]), cfg.learning_rate * (1.0 - 2 / n))
  assert jax.tree.all(
    jax.tree.map(lambda a, b: np.allclose(a, b, atol=1e-7), out.params, ref.params)
  )
  assert not _leaves_equal(out.params, unscaled.params)
  assert _leaves_equal(out.posterior_params, unscaled.posterior_params)  # Q''s step stays


def test_periodic_code_trains_with_its_circle_in_and_out():
  """`posterior_periodic`: the policy and value read the code's point on the circle (two
  inputs), Q' predicts it (two outputs); a short run trains with finite losses. A monotone Q'
  cannot predict a circle: refused."""
  cfg = toy_config(posterior_periodic=True)
  learner = inforl_jax.make_learner(cfg)
  assert learner.networks.code_size == 2
  _, post = learner.networks.init(jax.random.PRNGKey(0))
  out = learner.networks.posterior_fn(
    post, jnp.zeros((5, learner.networks.obs_size)), jnp.zeros((5, learner.networks.action_size))
  )
  assert out.shape == (5, 2)
  _, m = jax.jit(inforl_jax.make_train(cfg))(jax.random.PRNGKey(0))
  assert np.all(np.isfinite(jax.device_get(m["posterior_loss"])))
  assert np.all(np.isfinite(jax.device_get(m["policy_loss"])))
  with pytest.raises(inforl_jax.ConfigError, match="posterior_periodic"):
    toy_config(posterior_periodic=True, posterior_monotone=True).resolved()


def test_sigterm_stops_after_the_chunk_with_a_checkpoint_and_resumes(tmp_path, sigterm_at_row):
  """`timeout` or a cluster preemption sends SIGTERM: the run finishes its chunk, checkpoints,
  records that it stopped early, and `--resume` then completes it."""
  disarm = sigterm_at_row(2)
  cfg = toy_config(
    out=str(tmp_path), run_name="r", total_steps=16 * 2 * 4 * 5, checkpoint_every=100
  )
  s = inforl_jax.train(cfg, quiet=True)
  run = tmp_path / "r"
  assert s["final"]["iteration"] == 2 and s["final"]["stopped_early"]
  assert "evaluation" not in s  # a stopped run is not evaluated
  assert checkpoint.latest_step(str(run / "checkpoints")) == 2
  info = json.loads((run / "run_info.json").read_text())["sessions"][-1]
  assert info["stopped_early"] and info["iteration"] == 2
  assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the handler was put back

  disarm()
  s = inforl_jax.train(resume=str(run), quiet=True, evaluate=False)
  assert s["final"]["iteration"] == 5 and not s["final"].get("stopped_early")
  assert checkpoint.latest_step(str(run / "checkpoints")) == 5


def test_posterior_input_noise_hides_the_code_from_the_posterior():
  """Noise far larger than (s, a) reaches Q' both when it is trained and when it scores: on the
  task where a noiseless Q' reads the code perfectly (test above), it stays at chance."""
  cfg = toy_cost_config(
    latent="categorical", latent_dim=2, total_steps=64 * 4 * 8 * 20, posterior_input_noise=100.0
  )
  _, m = jax.jit(inforl_jax.make_train(cfg))(jax.random.PRNGKey(0))
  m = jax.device_get(m)
  assert np.all(np.isfinite(m["posterior_loss"]))
  assert abs(m["posterior_accuracy_rollout"][-5:].mean() - 0.5) < 0.1
  assert abs(m["posterior_accuracy"][-5:].mean() - 0.5) < 0.1
  # log Q' + log 2: 0 at chance, log 2 = 0.69 for a Q' that reads the code; a noisy Q' is
  # confidently wrong as often as right, so it scores below chance
  assert m["reward_posterior"][-5:].mean() < 0.1


def test_posterior_score_noise_off_scores_the_clean_inputs():
  """`posterior_score_noise=False`: Q' is trained on noisy inputs but r_post reads the clean
  ones, so the first iteration's r_post (before Q' has learnt anything from the noise) is the
  noise-free run's, and the one scored with noise is not."""

  def first_rewards(**kw):
    cfg = toy_config(total_steps=64 * 4 * 8 * 2, **kw)
    _, m = jax.jit(inforl_jax.make_train(cfg))(jax.random.PRNGKey(0))
    m = jax.device_get(m)
    return m["reward_posterior"][0], m["posterior_accuracy_rollout"][0]

  clean = first_rewards()
  scored_clean = first_rewards(posterior_input_noise=0.5, posterior_score_noise=False)
  scored_noisy = first_rewards(posterior_input_noise=0.5)
  np.testing.assert_allclose(scored_clean, clean, rtol=1e-6)
  assert abs(scored_noisy[0] - clean[0]) > 0.05


def test_negative_posterior_input_noise_is_rejected():
  with pytest.raises(inforl_jax.ConfigError, match="posterior_input_noise"):
    toy_config(posterior_input_noise=-1.0).resolved()


def test_posterior_sees_only_the_chosen_observation_entries():
  """`posterior_obs_indices` + `posterior_action=False`: Q' is built for, and reads, only those
  entries; the rest of the observation and the action cannot change its prediction."""
  cfg = toy_config(posterior_obs_indices=(1,), posterior_action=False)
  train = inforl_jax.make_train(cfg)
  nets = train.learner.networks
  _, post = nets.init(jax.random.PRNGKey(0))
  assert (1, 32) in {x.shape for x in jax.tree.leaves(post)}  # the first layer reads 1 input
  obs = jax.random.normal(jax.random.PRNGKey(1), (5, nets.obs_size))
  act = jax.random.normal(jax.random.PRNGKey(2), (5, nets.action_size))
  q = nets.posterior_fn(post, obs, act)
  others = obs.at[:, 0].add(3.0)
  assert np.array_equal(q, nets.posterior_fn(post, others, -act))
  assert not np.allclose(q, nets.posterior_fn(post, obs.at[:, 1].add(3.0), act))
  _, m = jax.jit(train)(jax.random.PRNGKey(0))
  assert np.all(np.isfinite(jax.device_get(m["posterior_loss"])))


def test_posterior_input_noise_lands_only_on_the_entries_q_sees():
  """With `posterior_obs_indices` and no action, noise is drawn for those entries alone: the
  rest of the observation and the action pass through untouched."""
  learner = inforl_jax.make_train(
    toy_config(posterior_obs_indices=(1,), posterior_action=False, posterior_input_noise=0.5)
  ).learner
  obs = jnp.zeros((7, learner.networks.obs_size))
  act = jnp.ones((7, learner.networks.action_size))
  obs_q, act_q = learner.posterior_inputs(jax.random.PRNGKey(3), obs, act)
  moved = np.asarray(obs_q != obs)
  assert moved[:, 1].all() and not np.delete(moved, 1, axis=1).any()
  assert np.array_equal(act_q, act)
  # and with the whole (s, a), both get noise everywhere
  full = inforl_jax.make_train(toy_config(posterior_input_noise=0.5)).learner
  obs_q, act_q = full.posterior_inputs(jax.random.PRNGKey(3), obs, act)
  assert np.all(obs_q != obs) and np.all(act_q != act)


@pytest.mark.parametrize(
  "kw,msg",
  [
    (dict(posterior_obs_indices=(0, 0)), "distinct"),
    (dict(posterior_obs_indices=(-1,)), "distinct"),
    (dict(posterior_obs_indices=(0, 99)), "outside toy_point's observation"),
  ],
)
def test_bad_posterior_obs_indices_are_rejected(kw, msg):
  with pytest.raises(inforl_jax.ConfigError, match=msg):
    inforl_jax.make_train(toy_config(**kw))


def test_bfloat16_networks_train_with_float32_parameters():
  """`network_dtype=bfloat16` computes the MLPs in bfloat16 but keeps parameters, optimizer
  state and network outputs float32; the run trains (finite losses) and is not the float32 run."""
  key = jax.random.PRNGKey(0)
  ts32, m32 = jax.jit(inforl_jax.make_train(toy_config()))(key)
  train16 = inforl_jax.make_train(toy_config(network_dtype="bfloat16"))
  ts16, m16 = jax.jit(train16)(key)
  floats = [
    x
    for x in jax.tree.leaves((ts16.params, ts16.posterior_params, ts16.opt_state))
    if jnp.issubdtype(x.dtype, jnp.floating)
  ]  # (Adam's step count is an int)
  assert floats and all(x.dtype == jnp.float32 for x in floats)
  assert all(np.all(np.isfinite(m16[k])) for k in ("policy_loss", "value_loss", "posterior_loss"))
  assert not _leaves_equal(ts32.params, ts16.params)
  nets = train16.learner.networks
  obs = jnp.ones((3, nets.obs_size))
  loc, scale = nets.policy_dist(ts16.params, obs, jnp.ones((3, nets.code_size)))
  assert loc.dtype == scale.dtype == jnp.float32


def test_policy_min_std_floors_the_action_std_and_is_checked():
  """`policy_min_std` is the std's floor: the same parameters give std + (floor - 1e-3)."""
  key = jax.random.PRNGKey(0)
  base, floored = (
    inforl_jax.make_learner(toy_config(policy_min_std=s)).networks for s in (1e-3, 0.3)
  )
  params, _ = base.init(key)
  obs, code = jnp.ones((3, base.obs_size)), jnp.ones((3, base.code_size))
  loc0, scale0 = base.policy_dist(params, obs, code)
  loc1, scale1 = floored.policy_dist(params, obs, code)
  np.testing.assert_array_equal(loc0, loc1)
  np.testing.assert_allclose(scale1, scale0 + 0.299, rtol=1e-6)
  assert np.all(np.asarray(scale1) >= 0.3)
  with pytest.raises(inforl_jax.ConfigError, match="policy_min_std must be > 0"):
    toy_config(policy_min_std=0.0).resolved()


def test_unknown_network_dtype_is_rejected():
  with pytest.raises(inforl_jax.ConfigError, match="network_dtype"):
    toy_config(network_dtype="float16").resolved()


def test_posterior_raw_obs_trains_q_on_the_raw_observation():
  """With `posterior_raw_obs`, Q' and its reward never see the observation statistics: other
  statistics leave Q''s update unchanged, while the normalized default's Q' moves with them."""

  def q_after_learn(cfg, scale):
    learner = inforl_jax.make_train(cfg).learner
    ts = learner.init(jax.random.PRNGKey(0))
    key_roll, keys_learn = learner.iteration_keys(jax.random.PRNGKey(1))
    env_state, data = learner.rollout(ts, key_roll)
    s = ts.obs_stats
    ts = ts.replace(
      obs_stats=s.replace(count=s.count + 50.0, mean=s.mean + scale, m2=s.m2 + 50.0 * scale**2)
    )
    new, m = learner.learn(ts, env_state, data, keys_learn, inforl_jax.Hyper.from_config(cfg))
    return new.posterior_params, m["reward_posterior"]  # Q' trained, and the reward it gave

  raw = toy_config(posterior_raw_obs=True)
  assert _leaves_equal(q_after_learn(raw, 0.0), q_after_learn(raw, 3.0))
  normalized = toy_config()
  (q_a, r_a), (q_b, r_b) = q_after_learn(normalized, 0.0), q_after_learn(normalized, 3.0)
  assert not _leaves_equal(q_a, q_b) and r_a != r_b


def test_monotone_posterior_is_nondecreasing_in_every_input():
  from inforl_jax.networks import MonotoneMLP

  net = MonotoneMLP((32, 32), 1)
  params = net.init(jax.random.PRNGKey(0), jnp.zeros((1, 3)))
  x = jax.random.normal(jax.random.PRNGKey(1), (50, 3)) * 3.0
  for i in range(3):
    up = x.at[:, i].add(jnp.linspace(0.01, 4.0, 50))
    assert np.all(np.asarray(net.apply(params, up) - net.apply(params, x)) >= 0.0)
  assert float(jnp.std(net.apply(params, x))) > 0.01  # not a constant
  with pytest.raises(inforl_jax.ConfigError, match="posterior_monotone needs a continuous"):
    toy_config(latent="categorical", latent_dim=2, posterior_monotone=True).resolved()


def test_monotone_posterior_makes_a_larger_code_push_faster():
  """Q' on the velocity alone: with a plain Q' the sign of the code-velocity relation is chance
  (here two of four seeds push slower for larger codes); with a monotone Q' every seed pushes
  faster, since a falling velocity can be read no better than chance."""
  cfg = toy_cost_config(
    latent="continuous",
    latent_dim=1,
    center_posterior_reward=True,
    posterior_obs_indices=(1,),
    posterior_action=False,
    posterior_weight=20.0,
  )
  codes = jnp.linspace(0.05, 0.95, 10)[:, None]
  rising = {}
  for mono in (False, True):
    train = inforl_jax.make_train(cfg.replace(posterior_monotone=mono))
    ts, _ = jax.jit(jax.vmap(train))(jax.random.split(jax.random.PRNGKey(0), 4))
    rising[mono] = []
    for s in range(4):
      ts_s = jax.tree.map(lambda x, s=s: x[s], ts)
      act = train.learner.act_fn(ts_s.params, ts_s.obs_stats, deterministic=True)
      push = np.asarray(act(jax.random.PRNGKey(0), jnp.zeros((10, 2)), codes)[1][:, 0])
      rising[mono].append(np.corrcoef(codes[:, 0], push)[0, 1])
  assert min(rising[True]) > 0.9, rising
  assert min(rising[False]) < -0.5, rising  # the plain Q' left the sign to chance


def test_lambda_delayed_past_the_run_trains_the_lambda_zero_policy():
  """`posterior_delay_steps` pays lambda = 0 until then: delayed past the end of the run, the
  policy is the lambda = 0 run's, bit for bit, while Q' trains the same as with lambda > 0."""
  key = jax.random.PRNGKey(0)
  ts0, _ = jax.jit(inforl_jax.make_train(toy_config(posterior_weight=0.0)))(key)
  cfg = toy_config(posterior_weight=5.0, posterior_delay_steps=10**9)
  ts_d, m_d = jax.jit(inforl_jax.make_train(cfg))(key)
  assert _leaves_equal(ts0.params, ts_d.params)
  assert np.all(np.asarray(m_d["posterior_weight"]) == 0.0)
  ts5, _ = jax.jit(inforl_jax.make_train(toy_config(posterior_weight=5.0)))(key)
  assert not _leaves_equal(ts0.params, ts5.params)


def test_posterior_held_during_the_delay_trains_after_it():
  """`posterior_hold_during_delay`: Q' and its optimizer keep their initial state while lambda
  is delayed, and Q' trains from the delay's end; the policy is unchanged by the hold."""
  key = jax.random.PRNGKey(0)
  delay = 16 * 2 * 4 * 2  # 2 of the 3 iterations
  init = inforl_jax.make_train(toy_config()).learner.init(jax.random.split(key)[0])
  runs = {}
  for hold, steps in ((True, 10**9), (True, delay), (False, delay)):
    cfg = toy_config(posterior_weight=0.0, posterior_delay_steps=steps)
    runs[hold, steps] = jax.jit(
      inforl_jax.make_train(cfg.replace(posterior_hold_during_delay=hold))
    )(key)[0]
  held, after, trained = runs[True, 10**9], runs[True, delay], runs[False, delay]
  assert _leaves_equal(held.posterior_params, init.posterior_params)
  assert _leaves_equal(held.posterior_opt_state, init.posterior_opt_state)
  assert not _leaves_equal(after.posterior_params, init.posterior_params)
  assert not _leaves_equal(after.posterior_params, trained.posterior_params)
  assert _leaves_equal(held.params, trained.params) and _leaves_equal(after.params, trained.params)


def test_lambda_rises_over_the_ramp_after_the_delay():
  cfg = toy_config(
    posterior_weight=4.0,
    total_steps=16 * 2 * 4 * 6,
    posterior_delay_steps=16 * 2 * 4 * 2,
    posterior_ramp_steps=16 * 2 * 4 * 2,
  )
  assert cfg.posterior_schedule == (2, 2)
  _, m = jax.jit(inforl_jax.make_train(cfg))(jax.random.PRNGKey(0))
  np.testing.assert_allclose(m["posterior_weight"], [0, 0, 2, 4, 4, 4])
  with pytest.raises(inforl_jax.ConfigError, match="posterior_ramp_steps"):
    toy_config(posterior_ramp_steps=-1).resolved()


def test_lambda_falls_to_its_final_share():
  """`posterior_final_share`: lambda holds until the fall starts, then falls linearly to that
  share of itself and stays there."""
  it = 16 * 2 * 4
  cfg = toy_config(
    posterior_weight=4.0,
    total_steps=it * 6,
    posterior_final_share=0.25,
    posterior_fall_start_steps=it * 2,
    posterior_fall_steps=it * 2,
  )
  assert cfg.posterior_fall == (2, 2)
  _, m = jax.jit(inforl_jax.make_train(cfg))(jax.random.PRNGKey(0))
  np.testing.assert_allclose(m["posterior_weight"], [4, 4, 2.5, 1, 1, 1])
  for share in (-0.1, 1.5):
    with pytest.raises(inforl_jax.ConfigError, match="posterior_final_share"):
      toy_config(posterior_final_share=share).resolved()
