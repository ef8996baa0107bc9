"""What a model-based baseline needs to know of a task beyond its MuJoCo model.

LQR needs the equilibrium to regulate to, which of the state's entries are angles (their
error wraps around the circle), and its weights; a sampling planner needs a cost to rank
rollouts by. Both are the baselines' own choices, documented here and chosen by the
tuning sweeps (the site's tuning page), never the task's reward read from the plant: every
entry is scored by the task's own reward. Each goal is a value (`ARM`, `CARTPOLE`, ...) that
a problem's registration names (`Problem.goal`); an entry reads it from there.
"""

from collections.abc import Callable
import dataclasses
from typing import Any
import warnings

from dm_control.utils import rewards
import numpy as np

from fqi_mujoco.algorithm.angles import wrap_angle
from fqi_mujoco.errors import ValidationError

__all__ = ["ACROBOT", "ARM", "CARTPOLE", "Goal", "PENDULUM", "POINT_MASS", "wrapped_error"]

# cost(states (n, D) after each control step, controls (n, nu)) -> (n,), lower is better.
PlanningCost = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclasses.dataclass(frozen=True)
class Goal:
  """A task's equilibrium and the baselines' weights about it.

  Attributes:
    state: (D,) the equilibrium (qpos then qvel); u = 0 holds it.
    angles: indices of the state entries that are angles (their error is wrapped).
    q, r: the LQR weights, the diagonals of Q (D,) and R (nu,).
    planning_cost: the sampling planner's running cost.
    description: what the planning cost is, for the README and the report.
    cost_wraps_angles: whether planning_cost is a function of the angle errors wrapped to
      [-pi, pi) (the arm's box cost), and so has a kink where one crosses +-pi; a cost of
      cosines (pendulum's, cartpole's, acrobot's) is smooth there.
  """

  state: tuple[float, ...]
  angles: tuple[int, ...]
  q: tuple[float, ...]
  r: tuple[float, ...]
  planning_cost: PlanningCost
  description: str
  cost_wraps_angles: bool = False


def wrapped_error(states: np.ndarray, goal: Goal) -> np.ndarray:
  """(..., D) states - goal, with angle entries wrapped to [-pi, pi)."""
  error = np.asarray(states, dtype=float) - np.asarray(goal.state)
  for i in goal.angles:
    error[..., i] = wrap_angle(error[..., i])
  return error


def _quadratic(
  weights: tuple[float, ...],
  control_weight: float,
  goal_state: tuple[float, ...],
  angles: tuple[int, ...],
) -> PlanningCost:
  w = np.asarray(weights)

  def cost(states: np.ndarray, controls: np.ndarray) -> np.ndarray:
    error = np.asarray(states, dtype=float) - np.asarray(goal_state)
    for i in angles:
      error[:, i] = wrap_angle(error[:, i])
    return (error**2 * w).sum(axis=1) + control_weight * (controls**2).sum(axis=1)

  return cost


def _upright(velocity_weight: float, control_weight: float, n_angles: int) -> PlanningCost:
  """sum over the chain of (1 - cos) of each link's absolute angle, plus small terms."""

  def cost(states: np.ndarray, controls: np.ndarray) -> np.ndarray:
    absolute = np.cumsum(states[:, :n_angles], axis=1)
    velocities = states[:, n_angles:]
    return (
      (1 - np.cos(absolute)).sum(axis=1)
      + velocity_weight * (velocities**2).sum(axis=1)
      + control_weight * (controls**2).sum(axis=1)
    )

  return cost


def _cartpole_cost(states: np.ndarray, controls: np.ndarray) -> np.ndarray:
  """Minus the suite's smooth cartpole reward, written from the state (cos of the hinge)."""
  x, theta, w = states[:, 0], states[:, 1], states[:, 3]
  upright = (np.cos(theta) + 1) / 2
  centered = (1 + rewards.tolerance(x, margin=2)) / 2
  small_control = (
    4 + rewards.tolerance(controls[:, 0], margin=1, value_at_margin=0, sigmoid="quadratic")
  ) / 5
  small_velocity = (1 + rewards.tolerance(w, margin=5)) / 2
  return -(upright * centered * small_control * small_velocity)


def _acrobot_reward_cost(states: np.ndarray, controls: np.ndarray) -> np.ndarray:
  """Minus the suite's smooth acrobot reward, from the state: a Gaussian tolerance of the
  tip's distance to the target, 0 within its 0.2 m radius, 0.1 at 1 m beyond it.

  acrobot.xml: both links are 1 m and hinge about y; the shoulder is at z = 2 m and the
  target at z = 4 m above it, so the tip is (sin a1 + sin(a1 + a2), cos a1 + cos(a1 + a2))
  from the shoulder, and the target (0, 2). Tested equal to the task's reward.
  """
  del controls
  a1, a12 = states[:, 0], states[:, 0] + states[:, 1]
  distance = np.hypot(np.sin(a1) + np.sin(a12), np.cos(a1) + np.cos(a12) - 2.0)
  return -rewards.tolerance(distance, bounds=(0.0, ACROBOT_TARGET_RADIUS), margin=1.0)


ACROBOT_TARGET_RADIUS = 0.2  # acrobot.xml's target site size, m.


def _arm_box_cost(states: np.ndarray, controls: np.ndarray) -> np.ndarray:
  """The arm's error in units of its goal box, squared, and a small control term:
  (a / 5 deg)^2 + (a' / 0.1 rad/s)^2 summed over the joints, + 0.001 |u|^2, angles wrapped.
  A cost in the box's own units keeps a planner inside it, where the study's quadratic
  weighs a velocity of 0.1 rad/s (the box's edge) at nothing."""
  angles = wrap_angle(states[:, :2])
  scaled = np.concatenate([angles / np.deg2rad(5.0), states[:, 2:] / 0.1], axis=1)
  return (scaled**2).sum(axis=1) + 0.001 * (controls**2).sum(axis=1)


_ARM_Q = (1.0, 1.0, 0.05, 0.05)  # The study's quadratic reward: angles, then 0.05 velocities.

ARM = Goal(
  state=(0.0, 0.0, 0.0, 0.0),
  angles=(0, 1),
  q=_ARM_Q,
  r=(0.1, 0.1),
  planning_cost=_arm_box_cost,
  description="(a / 5 deg)^2 + (a' / 0.1 rad/s)^2 + 0.001 |u|^2, angles wrapped: the "
  "error in units of the goal box",
  cost_wraps_angles=True,
)
CARTPOLE = Goal(
  state=(0.0, 0.0, 0.0, 0.0),
  angles=(1,),
  q=(1.0, 10.0, 0.1, 0.1),
  r=(0.1,),
  planning_cost=_cartpole_cost,
  description="minus the suite's smooth reward (upright x centred x small control x small "
  "velocity), from the state",
)
POINT_MASS = Goal(
  state=(0.0, 0.0, 0.0, 0.0),
  angles=(),
  q=(100.0, 100.0, 1.0, 1.0),
  r=(0.1, 0.1),
  planning_cost=_quadratic((100.0, 100.0, 1.0, 1.0), 0.1, (0.0, 0.0, 0.0, 0.0), ()),
  description="100 |p|^2 + |p'|^2 + 0.1 |u|^2 (the target is at the origin)",
)
PENDULUM = Goal(
  state=(0.0, 0.0),
  angles=(0,),
  q=(10.0, 0.1),
  r=(0.1,),
  planning_cost=_upright(0.01, 0.001, 1),
  description="(1 - cos hinge) + 0.01 hinge'^2 + 0.001 u^2",
)
ACROBOT = Goal(
  state=(0.0, 0.0, 0.0, 0.0),
  angles=(0, 1),
  q=(10.0, 10.0, 0.1, 0.1),
  r=(0.1,),
  planning_cost=_acrobot_reward_cost,
  description="minus the suite's smooth reward (the tip's distance to the target), from the state",
)


# The goals by their MJCF model's name, as 0.6.0 looked them up: deprecated, a problem
# names its goal.
_BY_MODEL = {
  "two_link_arm": ARM,
  "cart-pole": CARTPOLE,
  "planar point mass": POINT_MASS,
  "pendulum": PENDULUM,
  "acrobot": ACROBOT,
}


def goal_of(model_name: str) -> Goal:
  """The Goal of a task's MJCF model (deprecated: read `Problem.goal`, or name the value,
  `goals.ARM`).

  Raises:
    ValidationError: no goal is written for the model (the message lists those that are).
  """
  warnings.warn(
    "goals.goal_of is deprecated: read the problem's goal (Problem.goal) or name the value "
    "(goals.ARM, goals.CARTPOLE, ...); it goes in the next release",
    DeprecationWarning,
    stacklevel=2,
  )
  if model_name not in _BY_MODEL:
    raise ValidationError(
      f"no goal is written for the model {model_name!r} (known: {sorted(_BY_MODEL)}); give "
      f"the problem a goal (Problem(goal=goals.Goal(...)))"
    )
  return _BY_MODEL[model_name]


def __getattr__(name: str) -> Any:
  if name == "GOALS":
    warnings.warn(
      "goals.GOALS is deprecated: name the goal (goals.ARM, ...) or read Problem.goal; it "
      "goes in the next release",
      DeprecationWarning,
      stacklevel=2,
    )
    return dict(_BY_MODEL)
  raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
