"""An entry that takes its time: a zero action after a short sleep at every control step,
so that a test can interrupt a benchmark inside its cell (it stands for a planner)."""

import time

import numpy as np


class Slow:
  def prepare(self, env):
    self.nu = env.action_spec().shape[0]

  def reset(self):
    pass

  def __call__(self, state):
    time.sleep(0.005)
    return np.zeros(self.nu)


def make():
  return Slow()
