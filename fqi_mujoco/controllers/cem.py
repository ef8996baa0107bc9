"""The cross-entropy method as a benchmark entry, on the controller's own model.

MuJoCo MPC's `cross_entropy` planner (`algorithm/cross_entropy.py`): elites of K
roll-outs, their mean plan and their knots' deviation kept between replans. Its settings
per problem are the problem's preset for `cem`; any can be given, `cem[elite_fraction=0.2]`.
"""

from typing import Any

import numpy as np

from fqi_mujoco.algorithm.cross_entropy import CrossEntropyPlanner
from fqi_mujoco.algorithm.planning import Cost
from fqi_mujoco.controllers.interface import EntryOptions
from fqi_mujoco.controllers.planner_entry import PlannerEntry, made, rollouts_for_budget
from fqi_mujoco.problems import Problem
from fqi_mujoco.problems.goals import Goal

__all__ = ["CrossEntropyMPC", "make"]


class CrossEntropyMPC(PlannerEntry):
  """The cross-entropy method: elites of K roll-outs over H control steps.

  Args:
    samples: K (a budget sets it instead). horizon_s: the horizon, s.
    noise: the knots' starting deviation, a fraction of each actuator's range.
    min_noise: the deviation's floor, likewise. elite_fraction: the elites' share of K.
    knots: the noise spline's knots. spline: "zero", "linear" or "cubic".
    iterations: updates per control step.
    cost: "goal", "reward" or "lqr" (`planner_entry`). budget: physics steps per control step.
    seed: the planner's seed.
    goal, problem: the planning cost's goal and problem (`planner_entry.PlannerEntry`).
  """

  entry_name = "cem"

  def __init__(
    self,
    *,
    samples: int = 32,
    horizon_s: float = 1.0,
    noise: float = 0.1,
    min_noise: float = 0.01,
    elite_fraction: float = 0.1,
    knots: int = 4,
    spline: str = "linear",
    iterations: int = 1,
    cost: str = "goal",
    budget: int | None = None,
    seed: int = 0,
    goal: Goal | None = None,
    problem: Problem | None = None,
  ):
    super().__init__(horizon_s=horizon_s, cost=cost, budget=budget, goal=goal, problem=problem)
    self.samples, self.noise, self.min_noise = samples, noise, min_noise
    self.elite_fraction, self.knots, self.spline = elite_fraction, knots, spline
    self.iterations, self.seed = iterations, seed

  def _build(
    self, model: Any, cost: Cost, low: np.ndarray, high: np.ndarray, n_substeps: int, horizon: int
  ) -> tuple[CrossEntropyPlanner, dict[str, Any]]:
    samples = self.samples
    if self.budget is not None:
      samples = rollouts_for_budget(self.budget, self.iterations * horizon * n_substeps)
    planner = CrossEntropyPlanner(
      model,
      cost,
      low,
      high,
      n_substeps=n_substeps,
      samples=samples,
      horizon=horizon,
      noise=self.noise,
      min_noise=self.min_noise,
      elite_fraction=self.elite_fraction,
      knots=self.knots,
      spline=self.spline,
      iterations=self.iterations,
      seed=self.seed,
    )
    settings = {
      "samples": samples,
      "elites": planner.elites,
      "noise": self.noise,
      "min_noise": self.min_noise,
      "elite_fraction": self.elite_fraction,
      "knots": self.knots,
      "spline": self.spline,
      "iterations": self.iterations,
    }
    return planner, settings


def make(problem: Problem, options: EntryOptions, **settings: Any) -> CrossEntropyMPC:
  """The entry `cem`: the cross-entropy method with the problem's preset and these settings."""
  del options
  return made(CrossEntropyMPC, "cem", problem, settings)


make.planner = True  # type: ignore[attr-defined]  # Scored at each budget by --budgets.
