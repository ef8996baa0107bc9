"""Off-screen video of a controlled trajectory: MuJoCo's renderer, mediapy, packaged ffmpeg."""

from collections.abc import Callable
import os
import pathlib
from typing import Any

from dm_control.rl import control
import imageio_ffmpeg
import mediapy
import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from fqi_mujoco.algorithm import durations, state
from fqi_mujoco.algorithm.closed_loop import Trajectory
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.rendering.video_settings import VideoSettings
from fqi_mujoco.storage.atomic import atomic_path

__all__ = ["render_trajectory"]


# A file's suffix -> the codec it is written with: H.264 in MP4 (what most players take),
# VP9 in WebM (open codecs: every browser, Debian's chromium included, plays it), GIF.
CODECS = {".mp4": "h264", ".webm": "vp9", ".gif": "gif"}


def use_packaged_ffmpeg() -> str:
  """Points mediapy at the ffmpeg binary of the imageio-ffmpeg package (no system ffmpeg)."""
  path = imageio_ffmpeg.get_ffmpeg_exe()
  mediapy.set_ffmpeg(path)
  return path


def resolve_camera(model: Any, camera: str | None) -> str:
  """The camera to film with: `camera`, or "top", or the model's first camera.

  Raises:
    ValidationError: the camera is not the model's, or the model has none.
  """
  model = state.raw_model(model)
  cameras = [model.camera(i).name for i in range(model.ncam)]
  if camera is None:
    if not cameras:
      raise ValidationError("the model has no camera to film with")
    return "top" if "top" in cameras else cameras[0]
  if camera not in cameras:
    raise ValidationError(f"camera must be one of {cameras}, got {camera!r}")
  return camera


def check_video_settings(
  env: control.Environment, path: str | os.PathLike[str], settings: VideoSettings
) -> int:
  """Raises ValidationError for settings render_trajectory would fail on, before slow work.

  Returns:
    The physics steps per frame.
  """
  model = state.raw_model(env.physics.model)
  if pathlib.Path(path).suffix not in CODECS:
    raise ValidationError(f"video path must end in .mp4, .webm or .gif, got {str(path)!r}")
  buffer = (model.vis.global_.offwidth, model.vis.global_.offheight)
  width, height = settings.width, settings.height
  if (
    width % 2 or height % 2 or width < 16 or height < 16 or width > buffer[0] or height > buffer[1]
  ):
    raise ValidationError(
      f"width and height must be even, >= 16 and within the model's "
      f"offscreen buffer {buffer[0]}x{buffer[1]}, got {width}x{height}"
    )
  resolve_camera(model, settings.camera)
  if not settings.fps > 0:
    raise ValidationError(f"fps must be positive, got {settings.fps}")
  return durations.whole_steps(
    1.0 / settings.fps,
    model.opt.timestep,
    message=f"fps must divide the physics rate {1 / model.opt.timestep:g} Hz",
    got=settings.fps,
  )


def render_trajectory(
  env: control.Environment,
  trajectory: Trajectory,
  path: str | os.PathLike[str],
  settings: VideoSettings = VideoSettings(),
  *,
  progress: Callable[[int, int], object] | None = None,
) -> pathlib.Path:
  """Renders the trajectory to a video file (.mp4, .webm or .gif), written atomically.

  Between control steps the motion is re-simulated at the physics rate from the recorded
  state under the recorded action, so the video is smooth at `fps` (> the 20 Hz control).
  The elapsed time, and whether the state is in the goal, are drawn on each frame.

  Args:
    env: the environment the trajectory came from (its model is rendered).
    trajectory: from `evaluation.closed_loop`.
    path: output file; its suffix picks the container.
    settings: camera, frame size and rate.
    progress: called as progress(frames_done, n_frames).

  Returns:
    The path written.
  """
  substeps_per_frame = check_video_settings(env, path, settings)
  camera = resolve_camera(env.physics.model, settings.camera)
  width, height, fps = settings.width, settings.height, settings.fps
  model = state.raw_model(env.physics.model)
  path = pathlib.Path(path)
  dt = model.opt.timestep
  n_frames = int(round(trajectory.times[-1] * fps)) + 1
  substeps_per_control = int(round(env.control_timestep() / dt))
  data = mujoco.MjData(model)
  font = ImageFont.load_default(size=max(12, height // 24))
  use_packaged_ffmpeg()
  codec = CODECS[path.suffix]
  with (
    atomic_path(path) as tmp,
    mujoco.Renderer(model, height, width) as renderer,
    mediapy.VideoWriter(tmp, (height, width), fps=fps, codec=codec) as out,
  ):
    for f in range(n_frames):
      substep, t = f * substeps_per_frame, f / fps
      k, offset = divmod(substep, substeps_per_control)
      if k == len(trajectory.actions):  # The last frame: the final state.
        k, offset = k - 1, substeps_per_control
      state.set_state(model, data, trajectory.states[k])
      data.ctrl[:] = trajectory.actions[k]
      data.time = trajectory.times[k]
      mujoco.mj_forward(model, data)
      if offset:
        mujoco.mj_step(model, data, offset)
      renderer.update_scene(data, camera=camera)
      image = Image.fromarray(renderer.render())
      in_goal = (
        trajectory.in_goal is not None
        and trajectory.in_goal[
          min(k + (offset == substeps_per_control), len(trajectory.in_goal) - 1)
        ]
      )
      label = f"t = {t:5.2f} s" + ("   in goal" if in_goal else "")
      ImageDraw.Draw(image).text((10, 8), label, fill=(255, 255, 255), font=font)
      out.add_image(np.asarray(image))
      if progress is not None:
        progress(f + 1, n_frames)
  return path
