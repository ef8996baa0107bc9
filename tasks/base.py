"""The suite's task contract (`dm_control.suite.base.Task`) without importing the suite.

`dm_control.suite.base` lives inside the `dm_control.suite` package, whose __init__ imports
every suite domain (quadruped brings scipy.ndimage): 0.16 s of every command's start-up,
for a domain that needs none of them. This base class keeps the contract a suite task has:
randomness only through `self.random` (a seed, a RandomState or None), actions set as the
actuators' controls, `initialize_episode` ending in `after_step` (so a subclass calls
`super().initialize_episode(physics)` last), and a boolean `visualize_reward`.
`tests/problems/test_suite_invariants.py` checks the arm's task against the suite's own invariants.
"""

from typing import Any

from dm_control import mujoco
from dm_control.rl import control
from dm_env import specs
import numpy as np

__all__ = ["Task"]


class Task(control.Task):
  """A task whose actions are the controls of the MuJoCo actuators, in the MJCF's order."""

  def __init__(self, random: Any = None):
    """Args: random: an integer seed, a `np.random.RandomState`, or None (a fresh seed)."""
    if not isinstance(random, np.random.RandomState):
      random = np.random.RandomState(random)
    self._random = random
    self._visualize_reward = False

  @property
  def random(self) -> np.random.RandomState:
    """The task's only source of randomness."""
    return self._random

  def action_spec(self, physics: mujoco.Physics) -> specs.BoundedArray:
    """One bounded entry per actuator, from the model's control ranges."""
    return mujoco.action_spec(physics)

  def initialize_episode(self, physics: mujoco.Physics) -> None:
    """Subclasses set the start state, then call this last."""
    self.after_step(physics)

  def before_step(self, action: Any, physics: mujoco.Physics) -> None:
    """Sets the actuators' controls to `action`."""
    physics.set_control(action)

  def after_step(self, physics: mujoco.Physics) -> None:
    """Nothing by default; a subclass normalises its state or colours its reward here."""

  @property
  def visualize_reward(self) -> bool:
    return self._visualize_reward

  @visualize_reward.setter
  def visualize_reward(self, value: bool) -> None:
    if not isinstance(value, bool):
      raise ValueError(f"visualize_reward must be a bool, got {type(value).__name__}")
    self._visualize_reward = value
