"""Control sequences through a few knots, as MuJoCo MPC's sampling planners draw them.

A sampling planner perturbs a plan of H control steps by noise on a few knots spread over
the horizon, interpolated to every step: noise on every step would average out, noise on
a few knots explores smooth controls over the whole horizon. MuJoCo MPC offers three
interpolations, and so does this: "zero" (each knot held until the next), "linear", and
"cubic" (Hermite, with each knot's slope the finite difference of its neighbours, as a
Catmull-Rom spline).
"""

import numpy as np

from fqi_mujoco.errors import ValidationError

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

ORDERS = ("zero", "linear", "cubic")


def knot_steps(horizon: int, knots: int) -> np.ndarray:
  """(knots,) where the knots sit, in control steps from now: the first at 0, the last at
  H - 1, evenly between."""
  return np.linspace(0.0, horizon - 1, knots)


def interpolate(values: np.ndarray, horizon: int, order: str) -> np.ndarray:
  """(K, H, nu) each control step's value of the splines through (K, knots, nu) knots.

  Args:
    values: (K, n, nu) the knots' values, at `knot_steps(horizon, n)`.
    horizon: H, control steps.
    order: one of `ORDERS`.

  Raises:
    ValidationError: an unknown order.
  """
  if order not in ORDERS:
    raise ValidationError(f"spline must be one of {list(ORDERS)}, got {order!r}")
  n = values.shape[1]
  at = knot_steps(horizon, n)
  steps = np.arange(horizon, dtype=float)
  # Each step lies in the interval [at[i], at[i + 1]], i = right - 1.
  right = np.clip(np.searchsorted(at, steps, side="right"), 1, n - 1)
  left = right - 1
  width = at[right] - at[left]
  s = ((steps - at[left]) / width)[None, :, None]  # 0 at the left knot, 1 at the right.
  if order == "zero":
    return np.where(s < 1.0, values[:, left], values[:, right])
  if order == "linear":
    return (1 - s) * values[:, left] + s * values[:, right]
  # Catmull-Rom slopes (one-sided at the ends), in value per interval.
  padded = np.concatenate([values[:, :1], values, values[:, -1:]], axis=1)
  slopes = (padded[:, 2:] - padded[:, :-2]) / np.where(
    (np.arange(n) == 0) | (np.arange(n) == n - 1), 1.0, 2.0
  )[None, :, None]
  h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
  h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
  return (
    h00 * values[:, left] + h10 * slopes[:, left] + h01 * values[:, right] + h11 * slopes[:, right]
  )


def shifted(plan: np.ndarray, steps: int = 1) -> np.ndarray:
  """(H, nu) the plan `steps` control steps on: its later steps first, its last held."""
  if steps <= 0:
    return plan.copy()
  steps = min(steps, len(plan) - 1)
  return np.concatenate([plan[steps:], np.repeat(plan[-1:], steps, axis=0)])
