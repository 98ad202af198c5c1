"""Exported run directories: small params-only checkpoints that load and evaluate but refuse
to resume."""

import jax
import numpy as np
import pytest

import inforl_jax
from inforl_jax import checkpoint
from inforl_jax.config import ConfigError
from inforl_jax.export import export_run

from test_training import toy_config


def test_export_keeps_the_networks_and_refuses_resume(tmp_path):
  src = inforl_jax.train(toy_config(out=str(tmp_path), run_name="src"), quiet=True,
                         evaluate=False)["run_dir"]
  dst = export_run(src, str(tmp_path / "dst"))
  _, full = inforl_jax.load(src)
  _, lean = inforl_jax.load(dst)
  for a, b in ((full.params, lean.params), (full.posterior_params, lean.posterior_params),
               (full.obs_stats, lean.obs_stats)):
    assert all(np.array_equal(x, y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b),
                                                    strict=True))
  assert int(lean.iteration) == int(full.iteration)
  assert checkpoint.is_params_only(f"{dst}/checkpoints")
  with pytest.raises(checkpoint.CheckpointError, match="resume the original run"):
    inforl_jax.train(resume=dst, quiet=True)
  with pytest.raises(ConfigError, match="already holds a run"):
    export_run(src, dst)
  with pytest.raises(ConfigError, match="not a run directory"):
    export_run(str(tmp_path / "nothing"), str(tmp_path / "x"))
