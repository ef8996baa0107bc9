"""Batch rewards for the registered dm_control suite tasks, equal to their get_reward.

Without them, the model builder calls each task's get_reward once per transition, which
costs several times the physics. A registration names its task's function
(`Problem.rewards`); `for_suite_task` finds it for an unregistered suite task by the
suite's own names. Each function here computes the same reward for a batch:
the position-dependent quantities come from MuJoCo itself (`algorithm.kinematics`), and the
formula is the task's, written for arrays with dm_control's own `rewards.tolerance`.
`tests/problems/test_suite_problems.py` asserts them bit-equal to get_reward after `env.step`.

dm_control keeps the tasks' constants private (`pendulum._COSINE_BOUND`, cartpole's
`_CART_RANGE`), so they are copied here with their source; `tests/problems/test_suite_problems.py`
pins each copy to dm_control's value, so a change there fails loudly instead of silently
giving another reward.
"""

from collections.abc import Callable
import warnings

from dm_control.rl import control
from dm_control.utils import rewards
import numpy as np

from fqi_mujoco.algorithm import kinematics

__all__ = [
  "BatchRewards",
  "acrobot",
  "acrobot_sparse",
  "cartpole",
  "cartpole_sparse",
  "for_suite_task",
  "pendulum",
  "point_mass",
]

# (states, actions, next_states) -> (n,) rewards.
BatchRewards = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]

PENDULUM_COSINE_BOUND = float(np.cos(np.deg2rad(8)))  # dm_control.suite.pendulum._COSINE_BOUND
CARTPOLE_CART_RANGE = (-0.25, 0.25)  # dm_control.suite.cartpole.Balance._CART_RANGE, m
CARTPOLE_ANGLE_COSINE_RANGE = (0.995, 1.0)  # cartpole.Balance._ANGLE_COSINE_RANGE
# A body's orientation matrix (MjData.xmat) is a row-major 3 x 3: "zz", the cosine of the
# angle between the body's and the world's z axes, is entry [2, 2], column 8. The tasks
# read it as physics.named.data.xmat[body, "zz"] (pendulum's pole_vertical()).
XMAT_ZZ = 8


def _scalar_tolerance(
  x: np.ndarray, bounds: tuple[float, float] = (0.0, 0.0), margin: float = 0.0
) -> np.ndarray:
  """rewards.tolerance(x[k]) for each k, as a task computes it for one number (gaussian).

  The tasks call tolerance on a scalar (the cart's position, a distance), and a scalar's
  (x * scale)**2 is C's pow, where numpy squares an array with x * x: the two differ in
  the last bit for about 1 value in 1,000. So the square is Python's, element by element;
  the rest is dm_control's formula for the gaussian sigmoid at value_at_margin = 0.1.
  """
  lower, upper = bounds
  in_bounds = (lower <= x) & (x <= upper)
  if margin == 0:
    return np.where(in_bounds, 1.0, 0.0)
  distance = np.where(x < lower, lower - x, x - upper) / margin
  scale = np.sqrt(-2 * np.log(0.1))
  squared = np.array([v**2 for v in (distance * scale).tolist()])
  return np.where(in_bounds, 1.0, np.exp(-0.5 * squared))


def _body(env: control.Environment, name: str) -> int:
  return int(env.physics.model.name2id(name, "body"))


def _row_norms(v: np.ndarray) -> np.ndarray:
  # np.linalg.norm of each row exactly as the task computes it for one vector
  # (sqrt of the row's dot product with itself), so the bits agree.
  return np.sqrt(np.array([row.dot(row) for row in v]))


def _pendulum(env: control.Environment, sparse: bool) -> BatchRewards:
  del sparse  # pendulum's one task is sparse by its own definition.
  pole = _body(env, "pole")

  def reward(states: np.ndarray, actions: np.ndarray, next_states: np.ndarray) -> np.ndarray:
    del states, actions
    picks = {"zz": ("xmat", (pole, XMAT_ZZ))}
    zz = kinematics.positions(env.physics.model, next_states, picks)["zz"]
    return rewards.tolerance(zz, (PENDULUM_COSINE_BOUND, 1))

  return reward


def _cartpole(env: control.Environment, sparse: bool) -> BatchRewards:
  poles = [b for b in range(2, env.physics.model.nbody)]  # pole_angle_cosine(): xmat[2:, zz].
  picks = {f"zz{b}": ("xmat", (b, XMAT_ZZ)) for b in poles}

  def reward(states: np.ndarray, actions: np.ndarray, next_states: np.ndarray) -> np.ndarray:
    del states
    found = kinematics.positions(env.physics.model, next_states, picks)
    cosines = np.stack([found[f"zz{b}"] for b in poles], axis=1)
    cart = next_states[:, 0]
    if sparse:
      cart_in_bounds = _scalar_tolerance(cart, CARTPOLE_CART_RANGE)
      angle_in_bounds = rewards.tolerance(cosines, CARTPOLE_ANGLE_COSINE_RANGE).prod(axis=1)
      return cart_in_bounds * angle_in_bounds
    upright = (cosines + 1) / 2
    centered = (1 + _scalar_tolerance(cart, margin=2)) / 2
    small_control = rewards.tolerance(actions, margin=1, value_at_margin=0, sigmoid="quadratic")[
      :, 0
    ]
    small_control = (4 + small_control) / 5
    nq = env.physics.model.nq
    small_velocity = rewards.tolerance(next_states[:, nq + 1 :], margin=5).min(axis=1)
    small_velocity = (1 + small_velocity) / 2
    return upright.mean(axis=1) * small_control * small_velocity * centered

  return reward


def _point_mass(env: control.Environment, sparse: bool) -> BatchRewards:
  del sparse  # point_mass has no sparse task.
  model = env.physics.model
  target, mass = model.name2id("target", "geom"), model.name2id("pointmass", "geom")
  target_size = env.physics.named.model.geom_size["target", 0]

  def reward(states: np.ndarray, actions: np.ndarray, next_states: np.ndarray) -> np.ndarray:
    del states
    found = kinematics.positions(
      model, next_states, {"target": ("geom_xpos", target), "mass": ("geom_xpos", mass)}
    )
    distance = _row_norms(found["target"] - found["mass"])
    near = _scalar_tolerance(distance, bounds=(0, target_size), margin=target_size)
    control_reward = rewards.tolerance(actions, margin=1, value_at_margin=0, sigmoid="quadratic")
    small_control = (control_reward.mean(axis=1) + 4) / 5
    return near * small_control

  return reward


def _acrobot(env: control.Environment, sparse: bool) -> BatchRewards:
  model = env.physics.model
  target, tip = model.name2id("target", "site"), model.name2id("tip", "site")
  radius = env.physics.named.model.site_size["target", 0]
  margin = 0 if sparse else 1

  def reward(states: np.ndarray, actions: np.ndarray, next_states: np.ndarray) -> np.ndarray:
    del states, actions
    found = kinematics.positions(
      model, next_states, {"target": ("site_xpos", target), "tip": ("site_xpos", tip)}
    )
    distance = _row_norms(found["target"] - found["tip"])
    return _scalar_tolerance(distance, bounds=(0, radius), margin=margin)

  return reward


def pendulum(env: control.Environment) -> BatchRewards:
  """pendulum/swingup's reward (sparse by its own definition)."""
  return _pendulum(env, sparse=False)


def cartpole(env: control.Environment) -> BatchRewards:
  """cartpole/balance's and cartpole/swingup's smooth reward."""
  return _cartpole(env, sparse=False)


def cartpole_sparse(env: control.Environment) -> BatchRewards:
  """cartpole's balance_sparse and swingup_sparse reward."""
  return _cartpole(env, sparse=True)


def point_mass(env: control.Environment) -> BatchRewards:
  """point_mass/easy's and point_mass/hard's reward."""
  return _point_mass(env, sparse=False)


def acrobot(env: control.Environment) -> BatchRewards:
  """acrobot/swingup's smooth reward."""
  return _acrobot(env, sparse=False)


def acrobot_sparse(env: control.Environment) -> BatchRewards:
  """acrobot/swingup_sparse's reward."""
  return _acrobot(env, sparse=True)


# The suite's domains, each with its smooth and its sparse tasks' function.
_SUITE = {
  "pendulum": (pendulum, pendulum),
  "cartpole": (cartpole, cartpole_sparse),
  "point_mass": (point_mass, point_mass),
  "acrobot": (acrobot, acrobot_sparse),
}


def for_suite_task(domain: str, task: str) -> Callable[[control.Environment], BatchRewards] | None:
  """The batch reward of the suite's `domain`/`task`, or None where none is written (an
  unregistered problem's, `registry.ad_hoc`). The suite names its sparse variants
  `..._sparse` (cartpole's balance_sparse, acrobot's swingup_sparse)."""
  smooth_and_sparse = _SUITE.get(domain)
  if smooth_and_sparse is None:
    return None
  return smooth_and_sparse[task.endswith("_sparse")]


def batch_rewards(domain: str, task: str, env: control.Environment) -> BatchRewards | None:
  """The batch reward of the suite's `domain`/`task` in env, or None (deprecated: read
  `Problem.batch_rewards(env)`)."""
  warnings.warn(
    "suite_rewards.batch_rewards is deprecated: read the problem's (Problem.batch_rewards)",
    DeprecationWarning,
    stacklevel=2,
  )
  factory = for_suite_task(domain, task)
  return None if factory is None else factory(env)
