"""MJX environments of the InfoRL paper, behind a small registry.

    import envs_mjx
    envs_mjx.names()                      # every registered env
    env = envs_mjx.make("ant_direction")  # a Brax PipelineEnv on the MJX backend
    envs_mjx.spec("fetch_reach_3goal")    # its code and the outcome the code should control

Each entry maps a name to a class, constructor defaults, the latent code the paper trains it
with, and the outcome of an episode that the code should control (what the evaluation
measures). Classes are imported lazily so `names()` costs nothing.
"""

from envs_mjx._xla_flags import enable_cpu_fast_math

enable_cpu_fast_math()

import contextlib  # noqa: E402
import dataclasses  # noqa: E402
import importlib  # noqa: E402
import inspect  # noqa: E402
import io  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402
from typing import Any  # noqa: E402


def _quiet_mjx_import() -> None:
  # mujoco.mjx prints "Failed to import warp" to stdout when the optional Warp implementation
  # is absent (`physics="warp"` then says how to install it); the line would open every run.
  buf = io.StringIO()
  with contextlib.redirect_stdout(buf):
    import mujoco.mjx  # noqa: F401
  for line in buf.getvalue().splitlines():
    if "warp" not in line:
      print(line, file=sys.stdout)


_quiet_mjx_import()

from envs_mjx.physics import IMPLEMENTATIONS, Physics  # noqa: E402

# We use Brax for its env API and MJX pipeline only; its "not actively maintained" notice would
# otherwise print on every env construction.
warnings.filterwarnings("ignore", message="Brax System, piplines and environments")
warnings.filterwarnings("ignore", message="JAXopt is no longer maintained")


@dataclasses.dataclass(frozen=True)
class Outcome:
  """What a code should control in an env's episodes; `inforl_jax.evaluation` measures it.

  `kind` says how an episode's outcome is computed from its metrics: `direction` (heading from
  the `x_velocity`/`y_velocity` metrics, degrees, circular), `speed` (mean `x_velocity` over the
  alive steps, m/s), `goal` (final `nearest_goal`, with `success` and `distance`), `metric`
  (the final value of the metric `metric`)."""

  kind: str
  name: str
  unit: str
  definition: str
  metric: str = ""

  @property
  def circular(self) -> bool:
    return self.kind == "direction"

  @property
  def discrete(self) -> bool:
    return self.kind == "goal"


DIRECTION = Outcome(
  "direction", "direction", "deg", "movement direction from start to end position, degrees from +x"
)
SPEED = Outcome(
  "speed",
  "forward speed",
  "m/s",
  "mean x velocity over the alive steps = (x_end - x_start) / (alive steps * dt)",
)
GOAL = Outcome(
  "goal",
  "nearest goal",
  "index",
  "index of the goal nearest the gripper at the episode's last step",
)


def final_metric(metric: str) -> Outcome:
  """The outcome "final value of the env metric `metric`" (for envs without a behaviour of
  their own to measure)."""
  return Outcome("metric", metric, "", f"final value of the env metric {metric!r}", metric)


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
  outcome: Outcome = dataclasses.field(default_factory=lambda: final_metric("x_position"))
  """What the code should control in an episode (the evaluation's outcome)."""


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


def _class(name: str):
  s = spec(name)
  return getattr(importlib.import_module(s.module), s.cls)


def implementations(name: str) -> tuple[str, ...]:
  """The physics implementations env `name` runs on (`envs_mjx.physics`)."""
  return IMPLEMENTATIONS if accepts(name, "physics") else ("jax",)


def accepts(name: str, kwarg: str) -> bool:
  """Whether env `name`'s constructor takes `kwarg` (e.g. `forward_ramp`)."""
  return kwarg in inspect.signature(_class(name)).parameters


def make(
  name: str,
  *,
  physics: str = "jax",
  worlds: int = 1,
  contacts_per_world: int = 0,
  constraints_per_world: int = 0,
  **kwargs: Any,
):
  """Builds env `name` with its registered defaults, overridden by `kwargs`.

  `physics="warp"` steps it with MuJoCo Warp instead of MJX's JAX implementation, with room
  for `worlds` (every env copy the stepping program vmaps over) x the per-world contacts and
  constraints (0 = MuJoCo Warp's default for the model); see `envs_mjx.physics`."""
  if physics != "jax":
    if physics in IMPLEMENTATIONS and physics not in implementations(name):
      raise ValueError(f"env {name!r} runs on {' and '.join(implementations(name))} physics only")
    kwargs["physics"] = Physics(physics, worlds, contacts_per_world, constraints_per_world)
  return _class(name)(**{**spec(name).kwargs, **kwargs})


register("ant_direction", EnvSpec("envs_mjx.locomotion", "AntDirection", outcome=DIRECTION))
register("walker2d_speed", EnvSpec("envs_mjx.locomotion", "Walker2dSpeed", outcome=SPEED))
register("humanoid_speed", EnvSpec("envs_mjx.locomotion", "HumanoidSpeed", outcome=SPEED))
for _n in (2, 3, 4):
  register(
    f"fetch_reach_{_n}goal",
    EnvSpec(
      "envs_mjx.fetch",
      "FetchMultiGoalReach",
      {"n_goals": _n},
      latent="categorical",
      latent_dim=_n,
      outcome=GOAL,
    ),
  )
