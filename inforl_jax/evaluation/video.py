"""Videos of evaluation episodes: recorded joint positions replayed through MuJoCo's renderer,
in a subprocess per OpenGL backend (MUJOCO_GL is read at import, and a broken GL stack may
crash the process)."""

from __future__ import annotations

import inspect
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

import mujoco
import numpy as np

VIDEO_CODES_CONTINUOUS = (0.0, 0.25, 0.5, 0.75, 1.0)
GL_BACKENDS = ("egl", "osmesa", "glfw")


def _render_worker(job_dir: str) -> None:
  """Renders the GIFs described in `job_dir/job.json` (runs in a subprocess: MUJOCO_GL is read
  when mujoco is imported, and a broken GL stack may crash the process). Self-contained: its
  source is executed on its own by `python -c`."""
  import json
  import os

  import mujoco
  import numpy as np
  from PIL import Image, ImageDraw

  with open(os.path.join(job_dir, "job.json")) as f:
    job = json.load(f)
  model = mujoco.MjModel.from_binary_path(os.path.join(job_dir, "model.mjb"))
  w, h = job["width"], job["height"]
  model.vis.global_.offwidth = max(model.vis.global_.offwidth, w)
  model.vis.global_.offheight = max(model.vis.global_.offheight, h)
  data = mujoco.MjData(model)
  renderer = mujoco.Renderer(model, h, w)
  cam = mujoco.MjvCamera()
  mujoco.mjv_defaultFreeCamera(model, cam)
  cam.distance, cam.elevation, cam.azimuth = job["distance"], job["elevation"], job["azimuth"]
  if job["track_body"] > 0:
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = job["track_body"]
  else:
    cam.lookat[:] = job["lookat"]
  for v in job["videos"]:
    qpos = np.load(os.path.join(job_dir, v["qpos"]))
    frames = []
    for q in qpos:
      data.qpos[:] = q
      mujoco.mj_forward(model, data)
      renderer.update_scene(data, cam)
      scn = renderer.scene
      for pos, rgba in zip(job["markers"], job["marker_rgba"], strict=True):
        if scn.ngeom < scn.maxgeom:
          mujoco.mjv_initGeom(
            scn.geoms[scn.ngeom],
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.array([0.02, 0, 0]),
            np.asarray(pos, np.float64),
            np.eye(3).ravel(),
            np.asarray(rgba, np.float32),
          )
          scn.ngeom += 1
      img = Image.fromarray(renderer.render())
      ImageDraw.Draw(img).text((6, 4), v["label"], fill=(255, 255, 255))
      frames.append(img)
    frames[0].save(
      v["out"], save_all=True, append_images=frames[1:], duration=job["frame_ms"], loop=0
    )
    print("rendered", v["out"], len(frames), flush=True)


def render_videos(
  env,
  q0: np.ndarray,
  q: np.ndarray,
  lengths: np.ndarray,
  labels: list[str],
  out_dir: str,
  dt: float,
  kind: str,
  width: int = 320,
  height: int = 240,
  max_frames: int = 300,
  quiet: bool = False,
) -> dict:
  """Replays recorded qpos (`q0 [R, nq]`, `q [T, R, nq]`) through MuJoCo's renderer into one
  GIF per episode; tries MUJOCO_GL (if set), then egl, osmesa, glfw in a subprocess each.

  Returns {"status": "ok" | "skipped: why", "files": [...], "backend": ...}; never raises for a
  missing GL stack.
  """
  mj_model = getattr(getattr(env, "sys", None), "mj_model", None)
  if mj_model is None:
    msg = "skipped: this env has no MuJoCo model (env.sys.mj_model)"
    print(f"video {msg}", flush=True)
    return {"status": msg, "files": []}
  stride = max(math.ceil(1.0 / (30.0 * dt)), math.ceil((q.shape[0] + 1) / max_frames), 1)
  job_dir = tempfile.mkdtemp(prefix="render-", dir=out_dir)
  mujoco.mj_saveModel(mj_model, os.path.join(job_dir, "model.mjb"), None)
  videos = []
  for r, label in enumerate(labels):
    traj = np.concatenate([q0[None, r], q[: int(lengths[r]), r]])[::stride]
    name = f"qpos_{r}.npy"
    np.save(os.path.join(job_dir, name), np.asarray(traj, np.float64))
    fname = "video_" + label.replace(" ", "").replace("=", "_").replace(".", "p") + ".gif"
    videos.append(
      {"qpos": name, "label": label, "out": os.path.join(out_dir, fname), "file": fname}
    )
  markers, rgba = [], []
  if kind == "goal" and hasattr(env, "goals"):
    palette = [(0.9, 0.2, 0.2, 1), (0.2, 0.4, 0.9, 1), (0.2, 0.8, 0.3, 1), (0.9, 0.7, 0.1, 1)]
    markers = np.asarray(env.goals, np.float64).tolist()
    rgba = [palette[i % len(palette)] for i in range(len(markers))]
  if kind == "goal":
    lookat = np.mean(markers, 0).tolist() if markers else [1.3, 0.75, 0.5]
    cam = dict(track_body=0, lookat=lookat, distance=1.6, elevation=-35.0, azimuth=180.0)
  else:
    # A tracking camera on the root body; distances fit the Brax robots (the floor plane makes
    # stat.extent useless as a scale).
    cam = dict(
      track_body=1,
      lookat=[0, 0, 0],
      distance=5.0 if kind == "direction" else 4.0,
      elevation=-25.0,
      azimuth=90.0,
    )
  job = dict(
    width=width,
    height=height,
    frame_ms=max(int(round(1000 * dt * stride)), 20),
    videos=videos,
    markers=markers,
    marker_rgba=rgba,
    **cam,
  )
  with open(os.path.join(job_dir, "job.json"), "w") as f:
    json.dump(job, f)
  src = "import sys\n" + inspect.getsource(_render_worker) + "\n_render_worker(sys.argv[1])\n"
  tried = []
  user = os.environ.get("MUJOCO_GL")
  backends = [user] + [b for b in GL_BACKENDS if b != user] if user else list(GL_BACKENDS)
  result = None
  for backend in backends:
    envvars = {**os.environ, "MUJOCO_GL": backend}
    envvars.pop("PYOPENGL_PLATFORM", None)
    if backend in ("egl", "osmesa"):
      envvars["PYOPENGL_PLATFORM"] = backend
    try:
      p = subprocess.run(
        [sys.executable, "-c", src, job_dir],
        env=envvars,
        capture_output=True,
        text=True,
        timeout=1800,
      )
      ok = p.returncode == 0
      err = (p.stderr.strip().splitlines() or [f"exit {p.returncode}"])[-1]
    except subprocess.TimeoutExpired:
      ok, err = False, "timed out"
    if ok:
      result = {"status": "ok", "backend": backend, "files": [v["file"] for v in videos]}
      break
    tried.append(f"{backend}: {err[:160]}")
  shutil.rmtree(job_dir, ignore_errors=True)
  if result is None:
    result = {
      "status": "skipped: no working OpenGL backend for MuJoCo (" + "; ".join(tried) + ")",
      "files": [],
    }
    print(
      "video skipped: no OpenGL backend could render (tried "
      + ", ".join(backends)
      + "). On a GPU machine install the NVIDIA EGL libraries, on CPU install OSMesa "
      "(apt-get install libosmesa6) and rerun with --video; details in evaluation.json.",
      flush=True,
    )
  elif not quiet:
    print(f"videos ({result['backend']}): " + ", ".join(result["files"]), flush=True)
  return result
