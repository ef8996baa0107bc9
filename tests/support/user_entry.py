"""A complete user entry of the benchmark, as the README shows it: a PD controller.

Entered with `fqi-mujoco benchmark --controllers support.user_entry:make` (with `tests` on
PYTHONPATH); nothing in the project changes for it.
"""

import numpy as np

from fqi_mujoco.experiments.controllers.interface import Preparation


class PD:
  """u = -kp * angle error - kd * velocity, clipped to the actuators (fully actuated arms)."""

  def __init__(self, kp: float = 3.0, kd: float = 1.0):
    self.kp, self.kd = kp, kd

  def prepare(self, env):
    spec = env.action_spec()
    self.low, self.high, self.nq = spec.minimum, spec.maximum, env.physics.model.nq
    return Preparation(offline_transitions=0, settings={"kp": self.kp, "kd": self.kd})

  def reset(self):
    pass

  def __call__(self, state):
    angles = (state[: self.nq] + np.pi) % (2 * np.pi) - np.pi
    return np.clip(-self.kp * angles - self.kd * state[self.nq :], self.low, self.high)


def make():
  return PD()
