"""A PD controller as a benchmark entry: `--controllers user_entry:make` beside this file."""

import numpy as np

import fqi_mujoco as fqi


class PD:
  """u = -kp * angle error - kd * velocity, one joint per actuator (the arm, the pendulum)."""

  def __init__(self, kp: float = 3.0, kd: float = 1.0):
    self.kp, self.kd = kp, kd

  def prepare(self, env):
    self.nq = env.physics.model.nq  # No offline work: the settings, for the report.
    return fqi.Preparation(settings={"kp": self.kp, "kd": self.kd})

  def reset(self):
    pass

  def __call__(self, state):
    angles = (state[: self.nq] + np.pi) % (2 * np.pi) - np.pi
    return -self.kp * angles - self.kd * state[self.nq :]  # Clipped to the motors, counted.


def make():
  return PD()


if __name__ == "__main__":
  row, _ = fqi.score(make, fqi.problem("two_link_arm/stabilize"), starts=2)
  print(
    f"mean {row['mean']:.1f}, {row['successes']} of 2 starts held, "
    f"{row['clipped_steps']} steps clipped"
  )
