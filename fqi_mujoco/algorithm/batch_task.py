"""What a task may offer so that the model is built without a Python loop per transition."""

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["BatchTask"]


@runtime_checkable
class BatchTask(Protocol):
  """Batch versions of a task's after_step and get_reward.

  States are MuJoCo's (qpos, qvel) concatenated: (n, nq + nv).
  """

  def normalize_states(self, states: np.ndarray) -> np.ndarray:
    """(n, D) raw states after a step -> (n, D), exactly what the task's after_step does."""
    ...

  def transition_rewards(
    self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray
  ) -> np.ndarray:
    """(n,) the task's get_reward for each transition, given normalised next states."""
    ...
