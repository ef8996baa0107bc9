"""A problem started near its goal: whether a controller keeps the goal, apart from
whether it reaches it.

A swing-up's return mixes two abilities: bringing the system up and holding it there. From
the goal state with one angle moved a little, at rest, a run asks only the second, so a
low swing-up score can be read as "never gets there" or "gets there and falls off". The
runs are fixed starts (`protocol.Protocol`), so every study that scores a problem scores
this one, and a result is keyed on the starts like on any other setting.
"""

from collections.abc import Sequence
import dataclasses

import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems.problem import Problem
from fqi_mujoco.problems.protocol import Protocol, as_starts

__all__ = ["near_goal", "near_goal_starts"]


def near_goal_starts(problem: Problem, offsets: Sequence[float]) -> np.ndarray:
  """(2 x len(offsets) x n_angles, D) the starts near the problem's goal: for each offset
  d (rad), in order, and each of the goal's angles, the goal state with that angle moved
  by -d, then by +d; every other entry the goal's (its velocities: at rest).

  Raises:
    ValidationError: a problem without a planning goal or whose goal has no angle;
      offsets that are not a non-empty list of distinct numbers in (0, pi].
  """
  if problem.goal is None or not problem.goal.angles:
    why = "its goal is None" if problem.goal is None else "its goal's angles are ()"
    raise ValidationError(
      f"near_goal: {problem.name} has no goal with an angle to start near ({why})"
    )
  if isinstance(offsets, (str, bytes)) or not isinstance(offsets, Sequence) or not offsets:
    raise ValidationError(f"offsets must be a non-empty list of angles in rad, got {offsets!r}")
  for d in offsets:
    validation.number("offsets", d, above=0.0, high=np.pi, unit="rad")
  if len(set(offsets)) < len(offsets):
    raise ValidationError(f"offsets must be listed once each, got {list(offsets)}")
  goal = np.asarray(problem.goal.state, dtype=float)
  starts = []
  for d in offsets:
    for i in problem.goal.angles:
      for sign in (-1.0, 1.0):
        x0 = goal.copy()
        x0[i] += sign * float(d)
        starts.append(x0)
  return np.array(starts)


def near_goal(problem: Problem, offsets: Sequence[float]) -> Problem:
  """`problem` with its runs started near its goal (`near_goal_starts`), each run as long
  as one of the problem's own (its fixed starts' seconds, else the task's episode) and
  scored on the problem's own scale (its protocol's gamma: a suite task's undiscounted sum
  of rewards, the arm's discounted return).

  Raises:
    ValidationError: as `near_goal_starts`.
  """
  starts = near_goal_starts(problem, offsets)
  seconds = problem.protocol.seconds
  if not problem.protocol.fixed:
    env = problem.environment()
    seconds = problem.steps_per_run(env) * env.control_timestep()
  protocol = Protocol(starts=as_starts(starts), seconds=seconds, gamma=problem.protocol.gamma)
  return dataclasses.replace(problem, protocol=protocol)
