"""Policies from theta: the paper's interpolated policy and the greedy discrete one."""

from collections.abc import Mapping
import enum
from typing import Any

from dm_control.rl import control
import dm_env
import numpy as np

from fqi_mujoco.algorithm import state
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.errors import ValidationError

__all__ = ["InterpolatedPolicy", "GreedyPolicy", "PolicyKind", "BoundPolicy"]


class PolicyKind(enum.Enum):
  INTERPOLATED = "interpolated"  # The paper's heuristic: memberships times core actions.
  GREEDY = "greedy"  # The best discrete action of the interpolated Q-function.


class _Policy:
  """States x = (qpos, qvel) in, actions out; `bound_to(env)` for TimeSteps in a loop.

  A dm_control observation is not the state (pendulum's holds the pole's cosine and sine,
  not its angle), so observations and TimeSteps are refused here: a policy bound to an
  environment reads x from its physics instead.
  """

  def __init__(self, partition: ProductPartition, theta: np.ndarray, actions: np.ndarray):
    theta, actions = np.asarray(theta, dtype=float), np.asarray(actions, dtype=float)
    if theta.shape != (partition.n_sets, len(actions)):
      raise ValidationError(
        f"theta must have shape ({partition.n_sets}, {len(actions)}) "
        f"(sets x actions), got {theta.shape}"
      )
    if actions.ndim != 2:
      raise ValidationError(f"actions must have shape (M, n_actuators), got {actions.shape}")
    self.partition, self.theta, self.actions = partition, theta, actions

  def _states(self, x: Any) -> tuple[np.ndarray, bool]:
    if isinstance(x, (dm_env.TimeStep, Mapping)):
      obs = x.observation if isinstance(x, dm_env.TimeStep) else x
      entries = ", ".join(f"{k} {np.shape(v)}" for k, v in obs.items())
      raise ValidationError(
        f"a policy takes states x = (qpos, qvel) of size {self.partition.ndim}, got an "
        f"observation ({entries}); an observation is not the state: use "
        f"policy.bound_to(env), which reads x from the environment's physics"
      )
    x = np.asarray(x, dtype=float)
    single = x.ndim == 1
    return np.atleast_2d(x), single

  def __call__(self, x: Any) -> np.ndarray:
    """(D,) or (n, D) states x = (qpos, qvel) -> (n_act,) or (n, n_act) actions."""
    states, single = self._states(x)
    out = self._actions(states)
    return out[0] if single else out

  def bound_to(self, env: control.Environment) -> "BoundPolicy":
    """This policy reading x from env's physics: call it with a TimeStep (or anything)."""
    return BoundPolicy(self, env)

  def _actions(self, states: np.ndarray) -> np.ndarray:
    raise NotImplementedError


class InterpolatedPolicy(_Policy):
  """`h(x) = sum_i mu_i(x) u_{j_i*}`, `j_i* = argmax_j theta[i, j]` (the paper's heuristic).

  A convex combination of discrete actions, so continuous and within their bounds.
  """

  def __init__(self, partition: ProductPartition, theta: np.ndarray, actions: np.ndarray):
    super().__init__(partition, theta, actions)
    self.core_actions = self.actions[np.argmax(self.theta, axis=1)]  # Ties: lowest index.

  def _actions(self, states: np.ndarray) -> np.ndarray:
    m = self.partition.memberships(states)
    return np.einsum("nk,nka->na", m.degrees, self.core_actions[m.indices])


class GreedyPolicy(_Policy):
  """u(x) = u_j with j = argmax_j sum_i mu_i(x) theta[i, j] (ties: lowest index)."""

  def q_values(self, states: np.ndarray) -> np.ndarray:
    """(n, M) interpolated Q(x, u_j) of (n, D) states."""
    m = self.partition.memberships(np.atleast_2d(states))
    return np.einsum("nk,nkm->nm", m.degrees, self.theta[m.indices])

  def _actions(self, states: np.ndarray) -> np.ndarray:
    return self.actions[np.argmax(self.q_values(states), axis=1)]


class BoundPolicy:
  """A policy bound to an environment: policy(time_step) acts on env's physics state.

  The state is read with `state.physics_state` (qpos then qvel), so it works on any task,
  whatever its observations hold.
  """

  def __init__(self, policy: _Policy, env: control.Environment):
    size = state.state_size(env.physics.model)
    if size != policy.partition.ndim:
      raise ValidationError(
        f"the environment's state has {size} dimensions (nq + nv), the policy's partition "
        f"{policy.partition.ndim}"
      )
    self.policy, self.env = policy, env

  def __call__(self, time_step: Any = None) -> np.ndarray:
    """The action at env's current state; the argument (a TimeStep) is not needed."""
    del time_step
    return self.policy(state.physics_state(self.env.physics))
