"""The rewards rho(x_i, u_j) of a batch of transitions, from a function or from the task."""

from collections.abc import Callable
import dataclasses
from typing import TYPE_CHECKING, Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm import state
from fqi_mujoco.algorithm.batch_task import BatchTask
from fqi_mujoco.errors import ValidationError

if TYPE_CHECKING:
  from fqi_mujoco.algorithm.fuzzy_model import FuzzyModel

__all__ = ["RewardFunction", "relabel_rewards"]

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


def relabel_rewards(
  model: "FuzzyModel", env: control.Environment, *, rewards: RewardFunction | None = None
) -> "FuzzyModel":
  """The same transitions with the rewards of env's task, which must share the physics.

  Two tasks of one domain that differ only in the reward (cartpole balance and swingup)
  share every next state and membership; only rho is recomputed.
  """
  if model.next_states is None:
    raise ValidationError(
      "model keeps no next states (layout 'factored'), so its rewards cannot be relabelled; "
      "build it with this reward, or with layout='csr'"
    )
  n = model.n_transitions
  states = model.partition.cores[np.arange(n) // model.n_actions]
  controls = model.actions[np.arange(n) % model.n_actions]
  values = batch_rewards(env.physics, env.task, rewards, states, controls, model.next_states)
  return dataclasses.replace(model, rewards=values.reshape(model.n_sets, model.n_actions))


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
