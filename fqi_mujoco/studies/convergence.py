"""The distance to the fixed point per iteration, ||theta_l - theta*||_inf, without keeping
every iterate in float64 or solving twice."""

import numpy as np

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


class StepRecorder:
  """A q_iteration callback that keeps each step theta_l - theta_{l-1} in float32.

  theta* - theta_l = (theta* - theta_L) + sum_{k > l} step_k, summed backwards in float64
  once theta* is known. A step's float32 rounding is relative to the step itself, so the
  distances come out to about 1e-6 relative accuracy, at half the memory of float64
  iterates and none of the cost of a second solve.
  """

  def __init__(self, theta0: np.ndarray):
    self._last = np.array(theta0, dtype=np.float64)
    self._steps: list[np.ndarray] = []

  def __call__(self, iteration: int, theta: np.ndarray) -> None:
    del iteration
    self._steps.append((theta - self._last).astype(np.float32))
    self._last[...] = theta

  def distances_to(self, theta_star: np.ndarray) -> np.ndarray:
    """(L,) ||theta_l - theta*||_inf for l = 1..L."""
    remaining = np.asarray(theta_star, dtype=np.float64) - self._last  # theta* - theta_L.
    out = np.empty(len(self._steps))
    for l in range(len(self._steps) - 1, -1, -1):
      out[l] = np.abs(remaining).max()
      remaining += self._steps[l]  # Now theta* - theta_{l-1}, in 0-based step numbering.
    return out
