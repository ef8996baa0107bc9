"""Fuzzy Q-iteration as a benchmark entry: the paper's policies, from the problem's model.

Busoniu, Ernst, De Schutter, Babuska, "Fuzzy Approximation for Convergent Model-Based
Reinforcement Learning", FUZZ-IEEE 2007: the model built once on the nominal environment
(N x M transitions, each `action_repeat` control periods), solved by the problem's solver;
at each step the interpolated policy h(x) = sum_i mu_i(x) u_{j_i*} ("fqi") or the greedy
discrete action of the interpolated Q-function ("fqi-greedy").
"""

from typing import Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm.policy import GreedyPolicy, InterpolatedPolicy, PolicyKind
from fqi_mujoco.controllers.interface import EntryOptions, Preparation
from fqi_mujoco.problems import Problem, solving

__all__ = ["FuzzyQIteration", "make", "make_greedy"]


class FuzzyQIteration:
  """The registered problem's fuzzy Q-iteration solution, as a controller."""

  def __init__(self, problem: Problem, policy: PolicyKind = PolicyKind.INTERPOLATED):
    self.problem = problem
    self.kind = PolicyKind(policy)
    self._policy: InterpolatedPolicy | GreedyPolicy | None = None

  def prepare(self, env: control.Environment) -> Preparation:
    solved = solving.solve(self.problem, env=env)
    cls = InterpolatedPolicy if self.kind is PolicyKind.INTERPOLATED else GreedyPolicy
    self._policy = cls(solved.model.partition, solved.result.theta, solved.model.actions)
    settings: dict[str, Any] = {
      "sets": solved.model.n_sets,
      "actions": solved.model.n_actions,
      "action_repeat": self.problem.action_repeat,
      "gamma": self.problem.gamma,
      "iterations": solved.result.iterations,
      "policy": self.kind.value,
    }
    return Preparation(
      offline_transitions=solved.model.n_transitions * self.problem.action_repeat,
      settings=settings,
    )

  def reset(self) -> None:
    pass

  def __call__(self, state: np.ndarray) -> np.ndarray:
    if self._policy is None:
      raise RuntimeError("prepare(env) must run before the controller acts")
    return np.asarray(self._policy(np.asarray(state, dtype=float)))


def make(problem: Problem, options: EntryOptions) -> FuzzyQIteration:
  """The entry `fqi`: the interpolated policy."""
  del options  # Nothing is trained from environment steps.
  return FuzzyQIteration(problem, PolicyKind.INTERPOLATED)


def make_greedy(problem: Problem, options: EntryOptions) -> FuzzyQIteration:
  """The entry `fqi-greedy`: the greedy action of the interpolated Q-function."""
  del options
  return FuzzyQIteration(problem, PolicyKind.GREEDY)
