"""Off-screen video of a controlled trajectory: MuJoCo's renderer, mediapy, packaged ffmpeg."""

from collections.abc import Callable
import os
import pathlib

import imageio_ffmpeg
import mediapy
import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from fqi_mujoco.atomic import atomic_path
from fqi_mujoco.evaluation import Trajectory

__all__ = ["render_trajectory", "frame_times", "use_packaged_ffmpeg"]


def use_packaged_ffmpeg() -> str:
  """Points mediapy at the ffmpeg binary of the imageio-ffmpeg package (no system ffmpeg)."""
  path = imageio_ffmpeg.get_ffmpeg_exe()
  mediapy.set_ffmpeg(path)
  return path


def frame_times(trajectory: Trajectory, fps: float, physics_timestep: float) -> np.ndarray:
  """(F,) frame times from 0 to the end, every 1/fps s (a multiple of the physics step)."""
  per_frame = 1.0 / (fps * physics_timestep)
  if not (fps > 0 and abs(per_frame - round(per_frame)) < 1e-9 and round(per_frame) >= 1):
    raise ValueError(f"fps must divide the physics rate {1 / physics_timestep:g} Hz, got {fps}")
  n_frames = int(round(trajectory.times[-1] * fps)) + 1
  return np.arange(n_frames) / fps


def render_trajectory(env, trajectory: Trajectory, path: str | os.PathLike, *,
                      camera: str = "top", width: int = 640, height: int = 480,
                      fps: float = 50.0,
                      progress: Callable[[int, int], None] | None = None) -> pathlib.Path:
  """Renders the trajectory to a video file (.mp4 or .gif), written atomically.

  Between control steps the motion is re-simulated at the physics rate from the recorded
  state under the recorded action, so the video is smooth at `fps` (> the 20 Hz control).
  The elapsed time, and whether the state is in the goal, are drawn on each frame.

  Args:
    env: the environment the trajectory came from (its model is rendered).
    trajectory: from `evaluation.closed_loop`.
    path: output file; its suffix picks the container.
    camera: a camera name of the model.
    width, height: even frame size in pixels, within the model's offscreen buffer.
    fps: frames per second; 1/fps must be a multiple of the physics timestep.
    progress: called as progress(frames_done, n_frames).

  Returns:
    The path written.
  """
  model = env.physics.model.ptr
  path = pathlib.Path(path)
  if path.suffix not in (".mp4", ".gif"):
    raise ValueError(f"video path must end in .mp4 or .gif, got {str(path)!r}")
  if width % 2 or height % 2 or width < 16 or height < 16:
    raise ValueError(f"width and height must be even and >= 16, got {width}x{height}")
  if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
    cameras = [model.camera(i).name for i in range(model.ncam)]
    raise ValueError(f"camera must be one of {cameras}, got {camera!r}")
  dt = model.opt.timestep
  times = frame_times(trajectory, fps, dt)
  substeps_per_control = int(round(env.control_timestep() / dt))
  data = mujoco.MjData(model)
  nq = model.nq
  font = ImageFont.load_default(size=max(12, height // 24))
  use_packaged_ffmpeg()
  with atomic_path(path) as tmp:
    with mujoco.Renderer(model, height, width) as renderer, mediapy.VideoWriter(
        tmp, (height, width), fps=fps, codec="gif" if path.suffix == ".gif" else "h264") as out:
      for f, t in enumerate(times):
        substep = int(round(t / dt))
        k, offset = divmod(substep, substeps_per_control)
        if k == len(trajectory.actions):  # The last frame: the final state.
          k, offset = k - 1, substeps_per_control
        data.qpos[:], data.qvel[:] = trajectory.states[k][:nq], trajectory.states[k][nq:]
        data.ctrl[:] = trajectory.actions[k]
        data.time = trajectory.times[k]
        mujoco.mj_forward(model, data)
        if offset:
          mujoco.mj_step(model, data, offset)
        renderer.update_scene(data, camera=camera)
        image = Image.fromarray(renderer.render())
        in_goal = trajectory.in_goal is not None and trajectory.in_goal[
            min(k + (offset == substeps_per_control), len(trajectory.in_goal) - 1)]
        label = f"t = {t:5.2f} s" + ("   in goal" if in_goal else "")
        ImageDraw.Draw(image).text((10, 8), label, fill=(255, 255, 255), font=font)
        out.add_image(np.asarray(image))
        if progress is not None:
          progress(f + 1, len(times))
  return path
