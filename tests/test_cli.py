"""The command line: clear one-line errors, nothing written on bad input, a tiny real run."""

import dataclasses
import json
import math
import os
import subprocess
import sys

import pytest

from inforl_jax import Config, cli

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _run_main(argv, capsys):
  rc = cli.train_main(argv)
  out = capsys.readouterr()
  return rc, out.out, out.err


@pytest.mark.parametrize(
  "argv,msg",
  [
    (["--env", "no_such_env"], "unknown env 'no_such_env'; valid names:"),
    (
      ["--env", "toy_point", "--num-envs", "100", "--batch-size", "128", "--num-minibatches", "8"],
      "must be a multiple of num_envs",
    ),
    (["--env", "toy_point", "--posterior-weight", "-1"], "posterior_weight (lambda) must be"),
    (["--env", "toy_point", "--latent-dim", "1", "--latent", "categorical"], "categories K"),
    (
      ["--env", "toy_point", "--posterior-obs-indices", "0", "9"],
      "outside toy_point's observation",
    ),
    (
      ["--env", "toy_point", "--nonnegative-posterior-reward", "true"],
      "needs a continuous code and --center-posterior-reward true",
    ),
    (
      ["--env", "toy_point", "--latent", "categorical", "--posterior-monotone", "true"],
      "posterior_monotone needs a continuous code",
    ),
  ],
)
def test_bad_input_one_line_error_and_nothing_written(argv, msg, capsys, tmp_path):
  rc, out, err = _run_main(argv + ["--out", str(tmp_path)], capsys)
  assert rc == 2
  lines = err.strip().splitlines()
  assert len(lines) == 1 and lines[0].startswith("error: ") and msg in lines[0]
  assert os.listdir(tmp_path) == []


def test_resume_without_checkpoint_is_an_error(capsys, tmp_path):
  (tmp_path / "config.json").write_text(json.dumps({"env": "toy_point"}))
  rc, _, err = _run_main(["--resume", str(tmp_path)], capsys)
  assert rc == 2 and "no checkpoint" in err and len(err.strip().splitlines()) == 1
  rc, _, err = _run_main(["--resume", str(tmp_path / "nothing")], capsys)
  assert rc == 2 and "not a run directory" in err


def test_every_config_field_is_a_flag_with_help():
  text = cli.train_parser().format_help()
  for f in dataclasses.fields(Config):
    flag = "--" + f.name.replace("_", "-")
    assert flag in text, flag
  docs = cli._field_docs()
  assert set(docs) == {f.name for f in dataclasses.fields(Config)}


def test_cli_subprocess_unknown_env_exit_code():
  r = subprocess.run(
    [sys.executable, os.path.join(ROOT, "train.py"), "--env", "bogus"],
    capture_output=True,
    text=True,
    timeout=120,
  )
  assert r.returncode == 2
  assert r.stderr.strip().splitlines()[-1].startswith("error: unknown env 'bogus'")
  assert "warp" not in r.stdout


def test_cli_tiny_run_prints_progress(capsys, tmp_path):
  flags = (
    "--env toy_point --num-envs 8 --batch-size 8 --num-minibatches 2 --unroll-length 4 "
    "--total-steps 128 --log-every 2 --policy-hidden 16 16 --value-hidden 16 "
    "--posterior-hidden 16 --run-name x --eval-episodes 2 --device cpu"
  )
  rc, out, err = _run_main(flags.split() + ["--out", str(tmp_path)], capsys)
  assert rc == 0, err
  lines = out.strip().splitlines()
  assert lines[0].startswith("toy_point (recipe posterior): 8 envs, 128 steps")
  assert any("steps/s" in ln and "ETA" in ln for ln in lines)
  cfg = json.loads((tmp_path / "x" / "config.json").read_text())
  assert cfg["policy_hidden"] == [16, 16] and cfg["num_envs"] == 8
  assert cfg["device"] == "cpu"


def test_eta_is_unknown_until_a_rate_without_compilation():
  from inforl_jax.logger import eta_seconds, format_duration

  assert math.isnan(eta_seconds(100, 10.0, includes_compile=True))
  assert math.isnan(eta_seconds(100, 0.0, includes_compile=False))
  assert eta_seconds(100, 10.0, includes_compile=False) == 10.0
  assert eta_seconds(-5, 10.0, includes_compile=False) == 0.0
  assert [format_duration(s) for s in (125, 3725, float("nan"))] == ["2m05s", "1h02m", "?"]
