"""Batch rewards for the registered dm_control suite tasks, equal to their get_reward.

Without them, the model builder calls each task's get_reward once per transition, which
costs several times the physics. Each function here computes the same reward for a batch:
the position-dependent quantities come from MuJoCo itself (`algorithm.kinematics`), and the
formula is the task's, written for arrays with dm_control's own `rewards.tolerance`.
`tests/test_suite_problems.py` asserts them bit-equal to get_reward after `env.step`.
"""

from collections.abc import Callable

from dm_control.rl import control
from dm_control.suite import pendulum
from dm_control.utils import rewards
import numpy as np

from fqi_mujoco.algorithm import kinematics

__all__ = ["BatchRewards", "batch_rewards"]

# (states, actions, next_states) -> (n,) rewards.
BatchRewards = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def _body(env: control.Environment, name: str) -> int:
  return int(env.physics.model.name2id(name, "body"))


def _row_norms(v: np.ndarray) -> np.ndarray:
  # np.linalg.norm of each row exactly as the task computes it for one vector
  # (sqrt of the row's dot product with itself), so the bits agree.
  return np.sqrt(np.array([row.dot(row) for row in v]))


def _pendulum(env: control.Environment) -> BatchRewards:
  pole = _body(env, "pole")

  def reward(states: np.ndarray, actions: np.ndarray, next_states: np.ndarray) -> np.ndarray:
    del states, actions
    zz = kinematics.positions(env.physics.model, next_states, {"zz": ("xmat", (pole, 8))})["zz"]
    return rewards.tolerance(zz, (pendulum._COSINE_BOUND, 1))

  return reward


def _cartpole(env: control.Environment) -> BatchRewards:
  task = env.task
  sparse = task._sparse
  poles = [b for b in range(2, env.physics.model.nbody)]
  picks = {f"zz{b}": ("xmat", (b, 8)) for b in poles}

  def reward(states: np.ndarray, actions: np.ndarray, next_states: np.ndarray) -> np.ndarray:
    del states
    found = kinematics.positions(env.physics.model, next_states, picks)
    cosines = np.stack([found[f"zz{b}"] for b in poles], axis=1)
    cart = next_states[:, 0]
    if sparse:
      cart_in_bounds = rewards.tolerance(cart, task._CART_RANGE)
      angle_in_bounds = rewards.tolerance(cosines, task._ANGLE_COSINE_RANGE).prod(axis=1)
      return cart_in_bounds * angle_in_bounds
    upright = (cosines + 1) / 2
    centered = (1 + rewards.tolerance(cart, margin=2)) / 2
    small_control = rewards.tolerance(actions, margin=1, value_at_margin=0, sigmoid="quadratic")[
      :, 0
    ]
    small_control = (4 + small_control) / 5
    nq = env.physics.model.nq
    small_velocity = rewards.tolerance(next_states[:, nq + 1 :], margin=5).min(axis=1)
    small_velocity = (1 + small_velocity) / 2
    return upright.mean(axis=1) * small_control * small_velocity * centered

  return reward


def _point_mass(env: control.Environment) -> BatchRewards:
  model = env.physics.model
  target, mass = model.name2id("target", "geom"), model.name2id("pointmass", "geom")
  target_size = env.physics.named.model.geom_size["target", 0]

  def reward(states: np.ndarray, actions: np.ndarray, next_states: np.ndarray) -> np.ndarray:
    del states
    found = kinematics.positions(
      model, next_states, {"target": ("geom_xpos", target), "mass": ("geom_xpos", mass)}
    )
    distance = _row_norms(found["target"] - found["mass"])
    near = rewards.tolerance(distance, bounds=(0, target_size), margin=target_size)
    control_reward = rewards.tolerance(actions, margin=1, value_at_margin=0, sigmoid="quadratic")
    small_control = (control_reward.mean(axis=1) + 4) / 5
    return near * small_control

  return reward


def _acrobot(env: control.Environment) -> BatchRewards:
  model = env.physics.model
  target, tip = model.name2id("target", "site"), model.name2id("tip", "site")
  radius = env.physics.named.model.site_size["target", 0]
  margin = 0 if env.task._sparse else 1

  def reward(states: np.ndarray, actions: np.ndarray, next_states: np.ndarray) -> np.ndarray:
    del states, actions
    found = kinematics.positions(
      model, next_states, {"target": ("site_xpos", target), "tip": ("site_xpos", tip)}
    )
    distance = _row_norms(found["target"] - found["tip"])
    return rewards.tolerance(distance, bounds=(0, radius), margin=margin)

  return reward


_FACTORIES: dict[str, Callable[[control.Environment], BatchRewards]] = {
  "pendulum": _pendulum,
  "cartpole": _cartpole,
  "point_mass": _point_mass,
  "acrobot": _acrobot,
}


def batch_rewards(domain: str, env: control.Environment) -> BatchRewards | None:
  """The batch reward of a suite domain's task in env, or None where there is none."""
  factory = _FACTORIES.get(domain)
  return None if factory is None else factory(env)
