"""The rewards rho(x_i, u_j) of a batch of transitions, from a function or from the task."""

from collections.abc import Callable
from typing import Any

import numpy as np

from fqi_mujoco.algorithm import state
from fqi_mujoco.algorithm.batch_task import BatchTask
from fqi_mujoco.errors import ValidationError

__all__ = ["RewardFunction", "batch_rewards"]

# rewards(states, actions, next_states) -> (n,): a task's reward for a batch of transitions.
RewardFunction = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def batch_rewards(
  physics: Any,
  task: Any,
  rewards: RewardFunction | None,
  states: np.ndarray,
  controls: np.ndarray,
  next_states: np.ndarray,
) -> np.ndarray:
  """(n,) rewards of (n, D) states under (n, nu) controls reaching (n, D) next states.

  From `rewards` when given, else the task's `transition_rewards` (`BatchTask`), else the
  task's own get_reward, one transition at a time.
  """
  if rewards is not None:
    out = np.asarray(rewards(states, controls, next_states), dtype=float)
  elif isinstance(task, BatchTask):
    out = np.asarray(task.transition_rewards(states, controls, next_states), dtype=float)
  else:
    return _rewards_one_by_one(physics, task, controls, next_states)
  if out.shape != (len(states),):
    raise ValidationError(f"the batch rewards must have shape ({len(states)},), got {out.shape}")
  return out


def _rewards_one_by_one(
  physics: Any, task: Any, controls: np.ndarray, next_states: np.ndarray
) -> np.ndarray:
  """The task's own get_reward at each next state, with the control that led there."""
  out = np.empty(len(next_states))
  for k, (u, x) in enumerate(zip(controls, next_states)):
    with physics.reset_context():
      state.set_state(physics.model, physics.data, x)
      physics.data.ctrl[:] = u
    out[k] = task.get_reward(physics)
  return out
