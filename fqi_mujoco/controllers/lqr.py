"""LQR as a benchmark entry: regulate to the task's equilibrium with one linear gain.

Infinite-horizon discrete LQR (Kalman 1960; Anderson and Moore, "Optimal Control: Linear
Quadratic Methods", 1990), on the control period's dynamics linearised about the goal
(`problems/goals.py`, the problem's) on the controller's own copy of the model, u = -K (x
- x_goal) with angle errors wrapped, clipped to the actuator range as the actuators would
clip it. A local method: expected to fail far from the goal (the swing-up tasks), a
result to report.
"""

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm import durations, lqr
from fqi_mujoco.controllers.interface import (
  EntryOptions,
  Preparation,
  own_model,
)
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem, goals
from fqi_mujoco.problems.goals import Goal

__all__ = ["LQR", "make"]


class LQR:
  """u = clip(-K wrapped(x - x_goal)), K from the DARE of the linearised control period.

  The defaults are the tuned entry, chosen by its sweep on the tuning seeds
  (`studies/tuning/baselines.py`): the gain depends only on the ratio of Q to R, and 100 times
  the goal's own weights' ratio was best on the arm and as good as any on cartpole balance
  and point_mass easy.

  Args:
    q_scale, r_scale: multiply the goal's Q and R (the tuning sweep's knobs).
    goal: the equilibrium and weights (`problems.goals.Goal`; a problem's is
      `Problem.goal`).

  Raises:
    ValidationError: no goal.
  """

  def __init__(self, *, q_scale: float = 10.0, r_scale: float = 0.1, goal: Goal | None = None):
    if not isinstance(goal, Goal):
      raise ValidationError(
        f"goal: LQR regulates to a goal (problems.goals.Goal, a problem's Problem.goal), got "
        f"{goal!r:.60}"
      )
    self.q_scale, self.r_scale, self.goal = float(q_scale), float(r_scale), goal
    self._gain: np.ndarray | None = None

  def prepare(self, env: control.Environment) -> Preparation:
    model, _ = own_model(env)
    self._goal = self.goal
    spec = env.action_spec()
    self._low, self._high = spec.minimum, spec.maximum
    n_substeps = durations.n_substeps(env)
    a, b = lqr.linearize(
      model, np.array(self._goal.state), np.zeros(model.nu), n_substeps=n_substeps
    )
    q = self.q_scale * np.diag(self._goal.q)
    r = self.r_scale * np.diag(self._goal.r)
    self._gain, _ = lqr.discrete_lqr_gain(a, b, q, r)
    dim = len(self._goal.state)
    return Preparation(
      offline_transitions=2 * (dim + model.nu),  # Two periods per differenced coordinate.
      settings={"q_scale": self.q_scale, "r_scale": self.r_scale, "gain": self._gain.tolist()},
    )

  def reset(self) -> None:
    pass

  def __call__(self, state: np.ndarray) -> np.ndarray:
    if self._gain is None:
      raise RuntimeError("prepare(env) must run before the controller acts")
    error = goals.wrapped_error(np.asarray(state, dtype=float), self._goal)
    return np.clip(-self._gain @ error, self._low, self._high)


def make(problem: Problem, options: EntryOptions) -> LQR:
  """The entry `lqr`: the tuned LQR about the problem's goal."""
  del options
  return LQR(goal=problem.goal)
