"""Discrete action sets U_d: products of per-actuator levels, or explicit lists."""

from collections.abc import Sequence
import itertools

from dm_env import specs
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.errors import ValidationError

__all__ = ["action_grid", "bound_levels"]


def action_grid(levels: Sequence[Sequence[float] | np.ndarray]) -> np.ndarray:
  """The Cartesian product of per-actuator levels.

  Args:
    levels: one sequence of values per actuator.

  Returns:
    (M, n_actuators) actions, M = prod(len(l)); the last actuator varies fastest.
  """
  arrays = [np.asarray(l, dtype=float) for l in levels]
  if not arrays or any(a.ndim != 1 or a.size == 0 for a in arrays):
    raise ValidationError(f"levels must be one non-empty 1-D sequence per actuator, got {arrays}")
  return np.array(list(itertools.product(*arrays)), dtype=float)


def bound_levels(action_spec: specs.BoundedArray, n_levels: int = 3) -> np.ndarray:
  """Evenly spaced levels from each actuator's minimum to its maximum, all combined.

  With n_levels = 3 and symmetric bounds these are the paper's {-max, 0, +max} per joint.
  Returns (n_levels**n_actuators, n_actuators).
  """
  n_levels = validation.integer("n_levels", n_levels, low=2)
  low = np.broadcast_to(action_spec.minimum, action_spec.shape)
  high = np.broadcast_to(action_spec.maximum, action_spec.shape)
  if not (np.isfinite(low).all() and np.isfinite(high).all()):
    raise ValidationError(f"action_spec bounds must be finite, got [{low}, {high}]")
  return action_grid([np.linspace(lo, hi, n_levels) for lo, hi in zip(low, high)])


def check_actions(actions: np.ndarray, action_spec: specs.BoundedArray) -> np.ndarray:
  """Returns actions as a (M, n_actuators) float array, or raises a ValidationError saying why."""
  actions = np.asarray(actions, dtype=float)
  if actions.ndim != 2 or actions.shape[1:] != action_spec.shape or len(actions) == 0:
    raise ValidationError(
      f"actions must have shape (M, {action_spec.shape[0]}) with M >= 1, got {actions.shape}"
    )
  if not np.isfinite(actions).all():
    raise ValidationError("actions must be finite")
  low, high = action_spec.minimum, action_spec.maximum
  outside = np.any((actions < low) | (actions > high), axis=1)
  if outside.any():
    j = int(np.argmax(outside))
    raise ValidationError(
      f"actions must lie within the action spec's bounds [{low}, {high}]; "
      f"action {j} is {actions[j]}"
    )
  if len(np.unique(actions, axis=0)) != len(actions):
    raise ValidationError("actions must be distinct")
  return actions
