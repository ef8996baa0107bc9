"""theta*, the fixed point of fuzzy Q-iteration itself, to a certified Bellman residual.

The solvers stop at ||theta_l+1 - theta_l||_inf <= eps, which leaves them up to
gamma eps / (1 - gamma) from theta*. Distances to theta* (Fig. 4) need theta* itself, and
it must not depend on the eps or the iteration cap a user chose. Here serial sweeps go on
from any start until the Bellman residual ||T(theta) - theta||_inf, measured with a
parallel sweep, is at most `residual_tol`; then ||theta - theta*||_inf <= residual_tol /
(1 - gamma) by the contraction property.
"""

import dataclasses

import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm import sweeps
from fqi_mujoco.algorithm.fuzzy_model import FuzzyModel
from fqi_mujoco.errors import ValidationError

__all__ = ["FixedPoint", "fixed_point", "bellman_residual"]

DEFAULT_RESIDUAL_TOL = 1e-9
_STALL_SWEEPS = 50  # Sweeps without a smaller step: floating point's floor is reached.


class FixedPointError(RuntimeError):
  """The residual could not be brought under the tolerance (it stalled above it)."""


@dataclasses.dataclass(frozen=True, eq=False)
class FixedPoint:
  """theta* and its certificate.

  Attributes:
    theta: (N, M) the fixed point.
    residual: ||T(theta) - theta||_inf, from one parallel sweep.
    sweeps: serial sweeps made from theta0.
    distance_bound: residual / (1 - gamma), a bound on ||theta - theta*_exact||_inf.
  """

  theta: np.ndarray
  residual: float
  sweeps: int
  distance_bound: float


def bellman_residual(model: FuzzyModel, theta: np.ndarray, *, gamma: float) -> float:
  """||T(theta) - theta||_inf, T the parallel mapping (Algorithm 1's sweep)."""
  _, parallel_sweep = sweeps.kernels(model.n_actions, model.layout, model.partition.ndim)
  theta = np.ascontiguousarray(theta, dtype=np.float64)
  return float(
    parallel_sweep(
      theta, np.empty_like(theta), model.rewards, gamma, *model.sweep_arrays(), model.sweep_order()
    )
  )


def fixed_point(
  model: FuzzyModel,
  *,
  gamma: float,
  theta0: np.ndarray | None = None,
  residual_tol: float = DEFAULT_RESIDUAL_TOL,
  max_sweeps: int = 1_000_000,
) -> FixedPoint:
  """theta* by serial sweeps from theta0 (default zeros) to a Bellman residual <= residual_tol.

  The start only changes how many sweeps it takes: a nearly converged solver result is a
  good theta0. The residual is checked whenever the serial step has fallen a decade below
  the last check, so the cost is a few parallel sweeps.

  Raises:
    ValidationError: a bad argument.
    FixedPointError: the step stopped shrinking (floating point's floor) with the residual
      still above residual_tol, or max_sweeps were done.
  """
  gamma = validation.discount("gamma", gamma)
  validation.number("residual_tol", residual_tol, above=0, finite=True)
  shape = (model.n_sets, model.n_actions)
  theta = np.zeros(shape) if theta0 is None else np.array(theta0, dtype=np.float64, order="C")
  if theta.shape != shape or not np.isfinite(theta).all():
    raise ValidationError(f"theta0 must be a finite array of shape {shape}, got {theta.shape}")
  serial_sweep, _ = sweeps.kernels(model.n_actions, model.layout, model.partition.ndim)
  args = (model.rewards, float(gamma), *model.sweep_arrays())
  # A serial step of d leaves a residual of the same order; check once below a tenth of it.
  check_below = residual_tol / 10
  best, since_best, residual = np.inf, 0, np.inf
  for n in range(1, max_sweeps + 1):
    delta = serial_sweep(theta, *args)
    best, since_best = (delta, 0) if delta < best else (best, since_best + 1)
    stalled = since_best >= _STALL_SWEEPS or delta == 0.0
    if delta <= check_below or stalled:
      residual = bellman_residual(model, theta, gamma=gamma)
      if residual <= residual_tol:
        return FixedPoint(
          theta=theta,
          residual=residual,
          sweeps=n,
          distance_bound=residual / (1 - gamma),
        )
      if stalled:
        break
      check_below = delta / 10
  why = "the step stopped shrinking" if stalled else f"max_sweeps {max_sweeps} were done"
  raise FixedPointError(
    f"the Bellman residual is {residual:.3g} > residual_tol {residual_tol:g} after {n} serial "
    f"sweeps: {why}"
  )
