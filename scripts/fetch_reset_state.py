"""Recomputes the Fetch reset constants of envs_mjx/fetch.py and checks them against FetchReach.

    python scripts/fetch_reset_state.py           # print constants + comparison
    python scripts/fetch_reset_state.py --check   # exit 1 if fetch.py is stale

Runs FetchReach's `_env_setup` with native MuJoCo on envs_mjx/assets/fetch_reach.xml (see
`envs_mjx.fetch.compute_reset_state`), prints the result as Python literals to paste into
fetch.py, and compares it with gymnasium-robotics' own FetchReachDense-v4 after its setup
(needs gymnasium-robotics, a dev dependency).
"""

import argparse
import sys
import textwrap

import numpy as np

from envs_mjx import fetch

# fetch.py qpos order -> FetchReach joint names.
ARM_JOINTS = [
  "robot0:torso_lift_joint",
  "robot0:shoulder_pan_joint",
  "robot0:shoulder_lift_joint",
  "robot0:upperarm_roll_joint",
  "robot0:elbow_flex_joint",
  "robot0:forearm_roll_joint",
  "robot0:wrist_flex_joint",
  "robot0:wrist_roll_joint",
]


def make_fetch_reach():
  """gymnasium-robotics' FetchReachDense-v4, unwrapped (native MuJoCo).

  gymnasium-robotics 1.4.2's joint helpers assert `jnt_type in (mjJNT_HINGE, mjJNT_SLIDE)`,
  which fails with MuJoCo 4's enums (the enum's == does not accept numpy ints); FetchReach only
  has hinge and slide joints, so swap in equivalent helpers.
  """
  import gymnasium
  import gymnasium_robotics
  from gymnasium_robotics.utils import mujoco_utils

  def set_joint_qpos(model, data, name, value):
    data.joint(name).qpos[:] = value

  def get_joint_qpos(model, data, name):
    return data.joint(name).qpos.copy()

  def get_joint_qvel(model, data, name):
    return data.joint(name).qvel.copy()

  mujoco_utils.set_joint_qpos = set_joint_qpos
  mujoco_utils.get_joint_qpos = get_joint_qpos
  mujoco_utils.get_joint_qvel = get_joint_qvel
  gymnasium.register_envs(gymnasium_robotics)
  return gymnasium.make("FetchReachDense-v4").unwrapped


def _literal(name: str, a: np.ndarray) -> str:
  """`NAME = np.array([...])`, wrapped to fetch.py's 100 columns."""
  body = textwrap.fill(
    ", ".join(repr(float(x)) for x in a) + ",",
    width=96,
    initial_indent="    ",
    subsequent_indent="    ",
  )
  return f"{name} = np.array([\n{body}\n])"


def main() -> int:
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument("--check", action="store_true", help="exit 1 if fetch.py's constants differ")
  args = parser.parse_args()

  r = fetch.compute_reset_state()
  print("# computed on", fetch.XML_PATH)
  for key in ("qpos", "qvel", "mocap_pos", "mocap_quat", "grip_pos"):
    print(_literal(f"RESET_{key.upper()}", r[key]))

  stale = {
    key: float(np.abs(r[key] - getattr(fetch, f"RESET_{key.upper()}")).max())
    for key in ("qpos", "qvel", "mocap_pos", "mocap_quat", "grip_pos")
  }
  print("max |recomputed - fetch.py|:", stale)

  try:
    env = make_fetch_reach()
  except ImportError as e:
    print("gymnasium-robotics not available, skipping the comparison:", e)
  else:
    env.reset(seed=0)
    d = env.data
    g_qpos = np.array([d.joint(n).qpos[0] for n in ARM_JOINTS])
    g_qvel = np.array([d.joint(n).qvel[0] for n in ARM_JOINTS])
    g_grip = d.site("robot0:grip").xpos
    np.set_printoptions(precision=5, suppress=True)
    print(
      "FetchReach grip",
      g_grip,
      " this model",
      r["grip_pos"],
      " |diff| %.2f mm" % (1e3 * np.linalg.norm(g_grip - r["grip_pos"])),
    )
    print("FetchReach arm qpos", g_qpos, "\n   this model qpos", r["qpos"])
    print("FetchReach arm qvel", g_qvel, "\n   this model qvel", r["qvel"])
  if args.check and max(stale.values()) > 1e-9:
    print("fetch.py reset constants are stale: paste the literals above into it")
    return 1
  return 0


if __name__ == "__main__":
  sys.exit(main())
