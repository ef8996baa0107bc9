"""Fuzzy Q-iteration as a benchmark entry: the paper's policies, from the problem's model.

Busoniu, Ernst, De Schutter, Babuska, "Fuzzy Approximation for Convergent Model-Based
Reinforcement Learning", FUZZ-IEEE 2007: the model built once on the nominal environment
(N x M transitions, each `action_repeat` control periods), solved by the problem's solver;
at each step the interpolated policy h(x) = sum_i mu_i(x) u_{j_i*} ("fqi") or the greedy
discrete action of the interpolated Q-function ("fqi-greedy").

Its settings override the problem's partition, actions, period and discount
(`fqi[sizes=(41,41,25,25),action_levels=5]`); none given, it solves the problem as
registered.
"""

import dataclasses
from typing import Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm.physics_partition import Spacing
from fqi_mujoco.algorithm.policy import GreedyPolicy, InterpolatedPolicy, PolicyKind
from fqi_mujoco.controllers.interface import EntryOptions, Preparation
from fqi_mujoco.controllers.maker import Maker
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem, solving

__all__ = ["FuzzyQIteration", "Settings", "make", "make_greedy"]


@dataclasses.dataclass(frozen=True)
class Settings:
  """What the entry changes of the problem before it builds and solves; None keeps the
  problem's (`problems.Problem` says what each is).

  Attributes:
    sizes: cores per state dimension, qpos then qvel.
    velocity_bounds: +-bound per qvel entry, one for all or one each.
    spacing: "even" or "packed", for all dimensions or one each.
    action_levels: levels per actuator from its minimum to its maximum.
    action_repeat: the model's period, in the environment's control steps.
    gamma: the model's discount, per model period.
  """

  sizes: tuple[int, ...] | None = None
  velocity_bounds: float | tuple[float, ...] | None = None
  spacing: str | tuple[str, ...] | None = None
  action_levels: int | None = None
  action_repeat: int | None = None
  gamma: float | None = None

  def applied(self, problem: Problem) -> Problem:
    """The problem with these settings; checked as `Problem.with_overrides` checks them.

    Raises:
      ValidationError: a value the problem refuses (sizes of another length, a spacing
        that is neither even nor packed).
    """
    given = {k: v for k, v in dataclasses.asdict(self).items() if v is not None}
    if "spacing" in given:
      spacing = given["spacing"]
      names = [spacing] if isinstance(spacing, str) else list(spacing)
      bad = [s for s in names if s not in {m.value for m in Spacing}]
      if bad:
        raise ValidationError(f"fqi: spacing must be even or packed, got {bad[0]!r}")
    for key in ("action_levels", "action_repeat"):
      if given.get(key) is not None:
        given[key] = validation.integer(f"fqi: {key}", given[key], low=1)
    return problem.with_overrides(**given)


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
      "sizes": list(self.problem.sizes),
      "velocity_bounds": self.problem.velocity_bounds,
      "spacing": str(self.problem.spacing.value)
      if isinstance(self.problem.spacing, Spacing)
      else [s.value for s in self.problem.spacing],
      "action_levels": self.problem.action_levels,
      "sets": solved.model.n_sets,
      "actions": solved.model.n_actions,
      "action_repeat": self.problem.action_repeat,
      "gamma": self.problem.gamma,
      "iterations": solved.result.iterations,
      "model_layout": solved.model.layout,
      "model_mb": solved.model.nbytes / 1e6,
      "build_s": solved.build_seconds,
      "solve_s": solved.solve_seconds,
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


def _build(problem: Problem, options: EntryOptions, settings: Settings) -> FuzzyQIteration:
  del options  # Nothing is trained from environment steps.
  return FuzzyQIteration(settings.applied(problem), PolicyKind.INTERPOLATED)


def _build_greedy(problem: Problem, options: EntryOptions, settings: Settings) -> FuzzyQIteration:
  del options
  return FuzzyQIteration(settings.applied(problem), PolicyKind.GREEDY)


make = Maker("fqi", _build, Settings)  # The entry `fqi`: the interpolated policy.
# The entry `fqi-greedy`: the greedy action of the interpolated Q-function.
make_greedy = Maker("fqi-greedy", _build_greedy, Settings)
