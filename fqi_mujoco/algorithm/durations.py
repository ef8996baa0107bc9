"""Durations as whole numbers of steps: control periods, roll-outs and video frames.

The one home of the check that a duration is a whole number of steps (`whole_steps`), and
of the physics steps in a control period, which is dm_control's own count
(`control.compute_n_steps`, the one `control.Environment.step` runs), not a second one.
"""

from dm_control.rl import control
import numpy as np

from fqi_mujoco.errors import ValidationError

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


def whole_steps(duration: float, step: float, *, message: str, got: object = None) -> int:
  """duration / step as an integer >= 1, or ValidationError(message + what was found).

  `got` is what the message reports as found, by default `duration`.

  The one home of the check that a control period is a whole number of physics steps, a
  roll-out a whole number of control periods, and a video frame a whole number of steps.
  """
  ratio = duration / step if step > 0 else float("nan")
  n = round(ratio) if np.isfinite(ratio) else 0
  if not (duration > 0 and n >= 1 and abs(ratio - n) <= 1e-9 * max(ratio, 1.0)):
    shown = f"{duration:g}" if got is None else got
    raise ValidationError(f"{message}, got {shown}")
  return int(n)


def n_substeps(env: control.Environment) -> int:
  """Physics steps in one control period of env: dm_control's own count, as env.step uses.

  Raises:
    ValidationError: the control timestep is not a whole number of physics steps.
  """
  try:
    return int(control.compute_n_steps(env.control_timestep(), env.physics.timestep()))
  except ValueError as e:
    raise ValidationError(f"env's control timestep: {e}") from None
