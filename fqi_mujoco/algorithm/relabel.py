"""A built model's rewards recomputed for another task of the same physics."""

import dataclasses

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm.fuzzy_model import FuzzyModel
from fqi_mujoco.algorithm.model_rewards import RewardFunction, batch_rewards
from fqi_mujoco.errors import ValidationError

__all__ = ["relabel_rewards"]


def relabel_rewards(
  model: FuzzyModel, env: control.Environment, *, rewards: RewardFunction | None = None
) -> FuzzyModel:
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
