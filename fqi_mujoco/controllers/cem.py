"""The cross-entropy method as a benchmark entry, on the controller's own model.

MuJoCo MPC's `cross_entropy` planner (`algorithm/planners/cross_entropy.py`): elites of K
roll-outs, their mean plan and their knots' deviation kept between replans. Its settings
per problem are the problem's preset for `cem`; any can be given, `cem[elite_fraction=0.2]`.
"""

import dataclasses
from typing import Any

import numpy as np

from fqi_mujoco.algorithm.planners.cross_entropy import CrossEntropyPlanner, CrossEntropySettings
from fqi_mujoco.algorithm.planners.planning import Cost
from fqi_mujoco.controllers.interface import EntryOptions
from fqi_mujoco.controllers.maker import Maker
from fqi_mujoco.controllers.planner_entry import PlannerEntry, PlanSettings, rollouts_for_budget
from fqi_mujoco.problems import Problem

__all__ = ["CrossEntropyMPC", "Settings", "make"]


@dataclasses.dataclass(frozen=True)
class Settings(CrossEntropySettings, PlanSettings):
  """The entry's settings: the horizon, cost and budget (`PlanSettings`), then the
  cross-entropy method's own (`CrossEntropySettings`; a budget sets `samples` instead)."""


class CrossEntropyMPC(PlannerEntry):
  """The cross-entropy method over H control steps (`Settings`; goal and problem:
  `planner_entry.PlannerEntry`)."""

  def _build(
    self, model: Any, cost: Cost, low: np.ndarray, high: np.ndarray, n_substeps: int, horizon: int
  ) -> tuple[CrossEntropyPlanner, dict[str, Any]]:
    settings = self.settings
    if self.budget is not None:
      per_rollout = settings.iterations * horizon * n_substeps
      settings = dataclasses.replace(
        settings, samples=rollouts_for_budget(self.budget, per_rollout)
      )
    planner = CrossEntropyPlanner(
      model,
      cost,
      low,
      high,
      n_substeps=n_substeps,
      horizon=horizon,
      settings=settings,
      terminal=self.terminal,
    )
    return planner, {"samples": settings.samples, "elites": planner.elites}


def _make(problem: Problem, options: EntryOptions, settings: Settings) -> CrossEntropyMPC:
  del options
  return CrossEntropyMPC(settings, goal=problem.goal, problem=problem)


# The entry `cem`: the cross-entropy method with the problem's preset and the settings given.
make = Maker("cem", _make, Settings, planner=True)
