"""How a trajectory is filmed: the settings alone, so that reading them loads no renderer.

The command line and `reproduce` build these before they know whether they will film;
`rendering.video` (mediapy, matplotlib's colours, GL) is imported only when they do.
"""

import dataclasses

__all__ = ["VideoSettings"]


@dataclasses.dataclass(frozen=True)
class VideoSettings:
  """How a trajectory is filmed; the one home of these defaults.

  Attributes:
    camera: a camera name of the model, or None: the model's "top" camera if it has one,
      else its first.
    width, height: even frame size in pixels, within the model's offscreen buffer.
    fps: frames per second; 1 / fps must be a multiple of the physics timestep.
  """

  camera: str | None = None
  width: int = 640
  height: int = 480
  fps: float = 50.0
