"""The analytic arm, eqs. (10)-(13), integrated to high accuracy: the reference for MuJoCo."""

import numpy as np
from scipy.integrate import solve_ivp

from fqi_mujoco.tasks import two_link_arm_ode


def integrate_arm_ode(states: np.ndarray, torques: np.ndarray, duration: float) -> np.ndarray:
  """Integrates eq. (10) with DOP853 from (n, 4) states under (n, 2) constant torques.

  The batch is integrated in chunks of 50 independent systems; solve_ivp's error norm is an
  RMS over a chunk, so the tolerance is set 10x below the 1e-11 a single system would use.
  """
  out = np.empty_like(states)
  for start in range(0, len(states), 50):
    x0, tau = states[start : start + 50], torques[start : start + 50]
    n = len(x0)

    def rhs(_, y, tau=tau, n=n):
      return two_link_arm_ode.state_derivative(y.reshape(n, 4), tau).ravel()

    sol = solve_ivp(rhs, (0.0, duration), x0.ravel(), method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success, sol.message
    out[start : start + n] = sol.y[:, -1].reshape(n, 4)
  return out
