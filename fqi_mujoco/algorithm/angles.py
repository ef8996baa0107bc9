"""Angles on the circle: the one way every cost, rule and derivative here wraps them."""

import numpy as np

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


def wrap_angle(angle: np.ndarray) -> np.ndarray:
  """Angles (rad, any shape) wrapped to [-pi, pi)."""
  return (angle + np.pi) % (2 * np.pi) - np.pi
