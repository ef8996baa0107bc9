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

__all__ = ["render_trajectory", "check_video_settings", "use_packaged_ffmpeg"]


def use_packaged_ffmpeg() -> str:
  """Points mediapy at the ffmpeg binary of the imageio-ffmpeg package (no system ffmpeg)."""
  path = imageio_ffmpeg.get_ffmpeg_exe()
  mediapy.set_ffmpeg(path)
  return path


def check_video_settings(env, path: str | os.PathLike, *, camera: str, width: int,
                         height: int, fps: float) -> int:
  """Raises ValueError for settings render_trajectory would fail on; before the slow work.

  Returns:
    The physics steps per frame.
  """
  model = env.physics.model.ptr
  if pathlib.Path(path).suffix not in (".mp4", ".gif"):
    raise ValueError(f"video path must end in .mp4 or .gif, got {str(path)!r}")
  buffer = (model.vis.global_.offwidth, model.vis.global_.offheight)
  if width % 2 or height % 2 or width < 16 or height < 16 or width > buffer[0] \
      or height > buffer[1]:
    raise ValueError(f"width and height must be even, >= 16 and within the model's "
                     f"offscreen buffer {buffer[0]}x{buffer[1]}, got {width}x{height}")
  if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
    cameras = [model.camera(i).name for i in range(model.ncam)]
    raise ValueError(f"camera must be one of {cameras}, got {camera!r}")
  per_frame = 1.0 / (fps * model.opt.timestep) if fps > 0 else 0.0
  if not (abs(per_frame - round(per_frame)) < 1e-9 and round(per_frame) >= 1):
    raise ValueError(f"fps must divide the physics rate {1 / model.opt.timestep:g} Hz, "
                     f"got {fps}")
  return int(round(per_frame))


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
  substeps_per_frame = check_video_settings(env, path, camera=camera, width=width,
                                            height=height, fps=fps)
  model = env.physics.model.ptr
  path = pathlib.Path(path)
  dt = model.opt.timestep
  n_frames = int(round(trajectory.times[-1] * fps)) + 1
  substeps_per_control = int(round(env.control_timestep() / dt))
  data = mujoco.MjData(model)
  nq = model.nq
  font = ImageFont.load_default(size=max(12, height // 24))
  use_packaged_ffmpeg()
  with atomic_path(path) as tmp:
    with mujoco.Renderer(model, height, width) as renderer, mediapy.VideoWriter(
        tmp, (height, width), fps=fps, codec="gif" if path.suffix == ".gif" else "h264") as out:
      for f in range(n_frames):
        substep, t = f * substeps_per_frame, f / fps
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
          progress(f + 1, n_frames)
  return path
