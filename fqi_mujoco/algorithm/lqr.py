"""Infinite-horizon discrete LQR about an equilibrium, on a MuJoCo model's control period.

The dynamics are linearised by central differences of whole control periods (the physics
steps one control step runs), on a model the caller owns. MuJoCo's own `mjd_transitionFD`
refuses the RK4 integrator that cartpole, acrobot and the arm use (MuJoCo 4.0.1), and
differences of full periods are what the controller acts on anyway. The gain comes from
`scipy.linalg.solve_discrete_are`; `tests/controllers/test_controllers.py` checks it
against the Riccati recursion iterated to its fixed point and against a closed-form scalar
case.
"""

from typing import Any

import mujoco
import numpy as np
import scipy.linalg

from fqi_mujoco.algorithm import state
from fqi_mujoco.errors import ValidationError

__all__ = ["linearize", "discrete_lqr_gain", "period_step"]


def period_step(
  model: mujoco.MjModel, data: mujoco.MjData, x: np.ndarray, u: np.ndarray, n_substeps: int
) -> np.ndarray:
  """(D,) (qpos, qvel) after one control period from (D,) x under (nu,) u held constant.

  Starts from a reset MjData (time 0, zero warm start), as `mujoco.rollout` does.
  """
  mujoco.mj_resetData(model, data)
  state.set_state(model, data, x)
  data.ctrl[:] = u
  mujoco.mj_step(model, data, nstep=n_substeps)
  return state.get_state(model, data)


def linearize(
  model: Any,
  x: np.ndarray,
  u: np.ndarray,
  *,
  n_substeps: int,
  eps: float = 1e-6,
) -> tuple[np.ndarray, np.ndarray]:
  """A = df/dx, B = df/du of one control period at (x, u), by central differences.

  Args:
    model: an MjModel (or a dm_control wrapper) whose state is (qpos, qvel), nq == nv.
    x: (D,) the state; u: (nu,) the control.
    n_substeps: physics steps per control period.
    eps: the difference step, in the state's and the control's own units.

  Returns:
    A: (D, D), B: (D, nu).
  """
  model = state.raw_model(model)
  data = mujoco.MjData(model)
  x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
  f = lambda xx, uu: period_step(model, data, xx, uu, n_substeps)  # noqa: E731
  a = np.empty((len(x), len(x)))
  for i in range(len(x)):
    step = np.zeros_like(x)
    step[i] = eps
    a[:, i] = (f(x + step, u) - f(x - step, u)) / (2 * eps)
  b = np.empty((len(x), len(u)))
  for j in range(len(u)):
    step = np.zeros_like(u)
    step[j] = eps
    b[:, j] = (f(x, u + step) - f(x, u - step)) / (2 * eps)
  return a, b


def discrete_lqr_gain(
  a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
  """K and P of u = -K x minimising sum_k x_k' Q x_k + u_k' R u_k for x_{k+1} = A x_k + B u_k.

  Args:
    a: (D, D); b: (D, nu); q: (D, D) positive semi-definite; r: (nu, nu) positive definite.

  Returns:
    K: (nu, D) the gain; P: (D, D) the cost-to-go, x' P x.

  Raises:
    ValidationError: the DARE has no stabilising solution (an uncontrollable unstable mode).
  """
  try:
    p = scipy.linalg.solve_discrete_are(a, b, q, r)
  except (np.linalg.LinAlgError, ValueError) as e:
    raise ValidationError(f"the linearised system has no stabilising LQR solution: {e}") from None
  k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
  return k, p
