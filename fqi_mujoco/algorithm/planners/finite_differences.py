"""Derivatives by central differences, batched: of the control period on a planner's own
model, and of a running cost.

MuJoCo's `mjd_transitionFD` differentiates one physics step, and refuses the RK4
integrator some suite tasks use (acrobot's, cartpole's); a planner needs the whole control
period, held control and all. So the transition's Jacobians come from roll-outs: for each
of H states and each of the D state and nu control coordinates, one roll-out of one
control step at +eps and one at -eps, all 2 H (D + nu) of them in one batch through
`mujoco.rollout` (`rollouts.Rollouts`), on its thread pool. A state is (qpos, qvel) of
hinges and slides (`state.state_size` refuses free and ball joints), so its coordinates
are a vector space and a perturbation is a plain sum. A control at its actuator's bound is
clamped by MuJoCo on one side of the difference, so its column there is halved; the
planners clip their plans to the bounds, where that column matters least.

A running cost of wrapped angle errors (a quadratic of the error wrapped to [-pi, pi), as
LQR's) has a kink where an error crosses +-pi, the point farthest from the goal, and a
central difference that straddles it averages the slopes of its two sides. At an error of
exactly -pi they cancel: the arm's x0 has both links folded back, so every derivative of
the cost there is zero, iLQG's step is zero, and it never leaves (MuJoCo MPC's iLQG would
do the same). So a cost with such angles (`AngleWrap`) is differentiated at a point moved
just inside its own side of the wrap (`inside_wrap`): -pi belongs to [-pi, pi)'s negative
side, the side LQR's feedback on the wrapped error acts from. A point farther in than the
differences reach is not moved, so its derivatives are the same to the last bit.
"""

from collections.abc import Callable
import dataclasses

import numpy as np

from fqi_mujoco.algorithm.angles import wrap_angle
from fqi_mujoco.algorithm.planners.rollouts import Rollouts

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

# cost(states (n, D), controls (n, nu)) -> (n,): a running cost of where a control is applied.
StateControlCost = Callable[[np.ndarray, np.ndarray], np.ndarray]

COST_STEP = 1e-4  # The cost's difference step, in the coordinates' own units.


@dataclasses.dataclass(frozen=True)
class AngleWrap:
  """The state entries a running cost takes as angle errors wrapped to [-pi, pi).

  Attributes:
    angles: their indices in the state.
    centre: (D,) the state the errors are measured from (the goal).
  """

  angles: tuple[int, ...]
  centre: np.ndarray


def inside_wrap(states: np.ndarray, wrap: AngleWrap, *, margin: float) -> np.ndarray:
  """(n, D) the states, with each wrapped angle whose error lies within `margin` of +-pi
  moved to `margin` inside it on its own side of [-pi, pi); the states themselves (the same
  array) where none is that near."""
  states = np.asarray(states, dtype=float)
  moved = None
  for i in wrap.angles:
    error = wrap_angle(states[:, i] - wrap.centre[i])
    low, high = error < -np.pi + margin, error > np.pi - margin
    if low.any() or high.any():
      moved = states.copy() if moved is None else moved
      moved[low, i] += (-np.pi + margin) - error[low]
      moved[high, i] += (np.pi - margin) - error[high]
  return states if moved is None else moved


def transition_jacobians(
  rollouts: Rollouts, states: np.ndarray, controls: np.ndarray, *, eps: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
  """A = df/dx (H, D, D) and B = df/du (H, D, nu) of one control step x' = f(x, u), at each
  of H (state, control) pairs.

  Args:
    rollouts: the planner's roll-outs (its model and control period).
    states: (H, D) the states.
    controls: (H, nu) the controls applied there.
    eps: the difference's half-width, in the coordinates' own units.
  """
  h, d = states.shape
  nu = controls.shape[1]
  n = d + nu
  # Row 2i: coordinate i of z = (x, u) at +eps, row 2i + 1: at -eps.
  signs = np.repeat(np.eye(n), 2, axis=0) * np.tile([eps, -eps], n)[:, None]  # (2n, n)
  z = np.concatenate([states, controls], axis=1)[:, None] + signs[None]  # (H, 2n, n)
  after = rollouts.run(z[..., :d].reshape(-1, d), z[..., d:].reshape(-1, 1, nu))
  after = after[:, 0].reshape(h, n, 2, d)
  jacobian = (after[:, :, 0] - after[:, :, 1]) / (2 * eps)  # (H, n, D): d f / d z_i
  jacobian = np.swapaxes(jacobian, 1, 2)  # (H, D, n)
  return jacobian[..., :d], jacobian[..., d:]


def cost_derivatives(
  cost: StateControlCost,
  states: np.ndarray,
  controls: np.ndarray,
  *,
  step: float = COST_STEP,
  wrap: AngleWrap | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
  """The running cost's gradient and Hessian at each of H (state, control) pairs.

  Central differences for the gradient; for the Hessian, the four-point second difference
  (c(+i+j) - c(+i-j) - c(-i+j) + c(-i-j)) / (4 step^2), which on the diagonal is the
  three-point one at twice the step. All in one call of the (vectorised) cost.

  Args:
    wrap: the angles the cost wraps: where a difference would cross the wrap, the
      derivatives are taken 3 steps inside it (`inside_wrap`); None: the cost has none.

  Returns:
    lx (H, D), lu (H, nu), lxx (H, D, D), luu (H, nu, nu), lux (H, nu, D).
  """
  if wrap is not None:  # The differences reach 2 steps; 3 keeps rounding off the kink.
    states = inside_wrap(states, wrap, margin=3 * step)
  h, d = states.shape
  n = d + controls.shape[1]
  z = np.concatenate([states, controls], axis=1)  # (H, n)
  e = np.eye(n) * step
  plus_minus = np.stack([e, -e])  # (2, n, n)
  first = z[:, None, None] + plus_minus[None]  # (H, 2, n, n)
  si = np.array([1.0, 1.0, -1.0, -1.0])[:, None, None, None]
  sj = np.array([1.0, -1.0, 1.0, -1.0])[:, None, None, None]
  pairs = si * e[None, :, None, :] + sj * e[None, None, :, :]  # (4, n, n, n): at (i, j).
  second = z[:, None, None, None] + pairs[None]  # (H, 4, n, n, n)
  points = np.concatenate([first.reshape(-1, n), second.reshape(-1, n)])
  values = cost(points[:, :d], points[:, d:])
  c1 = values[: first.size // n].reshape(h, 2, n)
  c2 = values[first.size // n :].reshape(h, 4, n, n)
  gradient = (c1[:, 0] - c1[:, 1]) / (2 * step)
  hessian = (c2[:, 0] - c2[:, 1] - c2[:, 2] + c2[:, 3]) / (4 * step**2)
  hessian = (hessian + np.swapaxes(hessian, 1, 2)) / 2
  return (
    gradient[:, :d],
    gradient[:, d:],
    hessian[:, :d, :d],
    hessian[:, d:, d:],
    hessian[:, d:, :d],
  )
