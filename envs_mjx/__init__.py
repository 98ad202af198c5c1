"""MJX environments of the InfoRL paper, behind a small registry.

    import envs_mjx
    envs_mjx.names()                      # every registered env
    env = envs_mjx.make("ant_direction")  # a Brax PipelineEnv on the MJX backend
    envs_mjx.spec("fetch_reach_3goal")    # default latent code for training

Each entry maps a name to a class, constructor defaults and the latent code the paper trains it
with. Classes are imported lazily so `names()` costs nothing.
"""

from envs_mjx._xla_flags import enable_cpu_fast_math

enable_cpu_fast_math()

import contextlib  # noqa: E402
import dataclasses  # noqa: E402
import importlib  # noqa: E402
import io  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402
from typing import Any  # noqa: E402


def _quiet_mjx_import() -> None:
  # mujoco.mjx prints "Failed to import warp" to stdout when the optional Warp backend is
  # absent; we never use Warp, and the line would otherwise open every CLI run.
  buf = io.StringIO()
  with contextlib.redirect_stdout(buf):
    import mujoco.mjx  # noqa: F401
  for line in buf.getvalue().splitlines():
    if "warp" not in line:
      print(line, file=sys.stdout)


_quiet_mjx_import()
# We use Brax for its env API and MJX pipeline only; its "not actively maintained" notice would
# otherwise print on every env construction.
warnings.filterwarnings("ignore", message="Brax System, piplines and environments")
warnings.filterwarnings("ignore", message="JAXopt is no longer maintained")


@dataclasses.dataclass(frozen=True)
class EnvSpec:
  """What the registry knows about one env."""

  module: str
  """Importable module that defines the class (e.g. `envs_mjx.locomotion`)."""
  cls: str
  """Class name; a Brax `PipelineEnv` subclass."""
  kwargs: dict[str, Any] = dataclasses.field(default_factory=dict)
  """Constructor defaults; `make(name, **kw)` overrides them."""
  latent: str = "continuous"
  """Latent code the paper trains this env with: `continuous` or `categorical`."""
  latent_dim: int = 1
  """Code dimension (continuous) or number of categories (categorical)."""


_REGISTRY: dict[str, EnvSpec] = {}


def register(name: str, spec: EnvSpec) -> None:
  """Adds (or replaces) an env under `name`."""
  _REGISTRY[name] = spec


def names() -> list[str]:
  """Every registered env name, sorted."""
  return sorted(_REGISTRY)


def spec(name: str) -> EnvSpec:
  """The registry entry of `name`; raises `ValueError` listing valid names if unknown."""
  if name not in _REGISTRY:
    raise ValueError(f"unknown env {name!r}; valid names: {', '.join(names())}")
  return _REGISTRY[name]


def make(name: str, **kwargs: Any):
  """Builds env `name` with its registered defaults, overridden by `kwargs`."""
  s = spec(name)
  cls = getattr(importlib.import_module(s.module), s.cls)
  return cls(**{**s.kwargs, **kwargs})


register("ant_direction", EnvSpec("envs_mjx.locomotion", "AntDirection"))
register("walker2d_speed", EnvSpec("envs_mjx.locomotion", "Walker2dSpeed"))
register("humanoid_speed", EnvSpec("envs_mjx.locomotion", "HumanoidSpeed"))
for _n in (2, 3, 4):
  register(
      f"fetch_reach_{_n}goal",
      EnvSpec("envs_mjx.fetch", "FetchMultiGoalReach", {"n_goals": _n}, latent="categorical", latent_dim=_n),
  )
