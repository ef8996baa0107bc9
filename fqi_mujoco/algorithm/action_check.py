"""The one check of a controller's action, before it reaches the plant.

Every control loop of the package (`closed_loop.run_steps`, and so the benchmark, the
robustness runs and `evaluate`) and the Gymnasium environments pass each action through
`checked_action`. An action that is not an array of numbers, has the wrong shape or is not
finite is refused (`BadAction`, naming what was wrong); one outside the actuators' range is
clipped to it, as the plant's actuator would clip it, and reported as clipped, so that a
controller leaning on clipping can be counted, never silently clamped by MuJoCo.
"""

from typing import Any

from dm_env import specs
import numpy as np

from fqi_mujoco.errors import ValidationError

__all__ = ["BadAction", "checked_action"]


class BadAction(ValidationError):
  """An action the plant cannot take; `what` says why, `step` is its control step if known."""

  def __init__(self, what: str, step: int | None = None):
    self.what, self.step = what, step
    super().__init__(what if step is None else f"control step {step}: {what}")

  def __reduce__(self) -> tuple[type, tuple[str, int | None]]:  # Whole across processes.
    return (type(self), (self.what, self.step))


def _shown(action: Any) -> str:
  text = repr(action)
  return text if len(text) <= 60 else text[:57] + "..."


def checked_action(action: Any, spec: specs.BoundedArray) -> tuple[np.ndarray, bool]:
  """(the action as float64, clipped to the spec's range; whether it had to be clipped).

  Args:
    action: what the controller returned.
    spec: the environment's action spec (its shape and bounds).

  Raises:
    BadAction: None, not numbers (a string, an object), the wrong shape, or NaN / inf.
  """
  if action is None:
    raise BadAction("the action is None; a controller returns an array of numbers")
  raw = np.asarray(action) if not isinstance(action, (str, bytes)) else None
  if raw is None or raw.dtype.kind not in "biuf":
    raise BadAction(
      f"the action is {type(action).__name__} {_shown(action)}, not an array of numbers"
    )
  if raw.shape != tuple(spec.shape):
    raise BadAction(
      f"the action has shape {raw.shape}; the task's {spec.shape[0]} actuators need "
      f"shape {tuple(spec.shape)}"
    )
  value = raw.astype(float)
  if not np.isfinite(value).all():
    raise BadAction(f"the action {value.tolist()} is not finite")
  low = np.asarray(getattr(spec, "minimum", -np.inf), dtype=float)  # An unbounded spec: none.
  high = np.asarray(getattr(spec, "maximum", np.inf), dtype=float)
  clipped = np.clip(value, low, high)
  return clipped, bool((clipped != value).any())
