"""The paper's analytic arm dynamics, eqs. (10)-(13), written from the paper, not from MuJoCo.

This is the reference the MJCF model is regression-tested against. Shapes broadcast: every
function takes arrays whose last axis is the one named and any leading batch axes.
"""

import dataclasses

import numpy as np

__all__ = [
  "ArmParameters",
  "TABLE_I",
  "inertia_matrix",
  "coriolis_damping_matrix",
  "accelerations",
  "state_derivative",
]


@dataclasses.dataclass(frozen=True)
class ArmParameters:
  """Physical parameters of the two-link arm (Table I of the paper), SI units."""

  l1: float = 0.4  # m, length of link 1
  m1: float = 1.25  # kg
  m2: float = 0.8  # kg
  i1: float = 0.066  # kg m^2, link 1 about its centre of mass
  i2: float = 0.043  # kg m^2, link 2 about its centre of mass
  c1: float = 0.2  # m, joint 1 to the centre of mass of link 1
  c2: float = 0.2  # m, joint 2 to the centre of mass of link 2
  b1: float = 0.08  # kg/s, viscous damping of joint 1
  b2: float = 0.02  # kg/s, viscous damping of joint 2

  @property
  def p1(self) -> float:
    return self.m1 * self.c1**2 + self.m2 * self.l1**2 + self.i1

  @property
  def p2(self) -> float:
    return self.m2 * self.c2**2 + self.i2

  @property
  def p3(self) -> float:
    return self.m2 * self.l1 * self.c2


TABLE_I = ArmParameters()


def inertia_matrix(a2: np.ndarray, params: ArmParameters = TABLE_I) -> np.ndarray:
  """M(a) of eq. (11). a2: (...) elbow angle, rad. Returns (..., 2, 2)."""
  c = np.cos(np.asarray(a2, dtype=float))
  m11 = params.p1 + params.p2 + 2 * params.p3 * c
  m12 = params.p2 + params.p3 * c
  m22 = np.full_like(c, params.p2)
  return np.stack([np.stack([m11, m12], -1), np.stack([m12, m22], -1)], -2)


def coriolis_damping_matrix(
  a2: np.ndarray, velocities: np.ndarray, params: ArmParameters = TABLE_I
) -> np.ndarray:
  """C(a, a') of eq. (12), damping included. velocities: (..., 2) rad/s. Returns (..., 2, 2)."""
  s = np.sin(np.asarray(a2, dtype=float))
  w1, w2 = np.moveaxis(np.asarray(velocities, dtype=float), -1, 0)
  c11 = params.b1 - params.p3 * w2 * s
  c12 = -params.p3 * (w1 + w2) * s
  c21 = params.p3 * w1 * s
  c22 = np.full_like(c11, params.b2)
  return np.stack([np.stack([c11, c12], -1), np.stack([c21, c22], -1)], -2)


def accelerations(
  state: np.ndarray, torque: np.ndarray, params: ArmParameters = TABLE_I
) -> np.ndarray:
  """a'' = M(a)^-1 (tau - C(a, a') a') of eq. (10) with G = 0.

  Args:
    state: (..., 4) [a1, a2, a1', a2'] in rad and rad/s.
    torque: (..., 2) [tau1, tau2] in N m.

  Returns:
    (..., 2) angular accelerations, rad/s^2.
  """
  state = np.asarray(state, dtype=float)
  a2, velocities = state[..., 1], state[..., 2:]
  rhs = np.asarray(torque, dtype=float) - np.einsum(
    "...ij,...j->...i", coriolis_damping_matrix(a2, velocities, params), velocities
  )
  return np.linalg.solve(inertia_matrix(a2, params), rhs[..., None])[..., 0]


def state_derivative(
  state: np.ndarray, torque: np.ndarray, params: ArmParameters = TABLE_I
) -> np.ndarray:
  """dx/dt for x = [a1, a2, a1', a2']: (..., 4)."""
  state = np.asarray(state, dtype=float)
  return np.concatenate([state[..., 2:], accelerations(state, torque, params)], -1)
