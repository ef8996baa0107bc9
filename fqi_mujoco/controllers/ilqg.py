"""iLQG as a benchmark entry: MuJoCo MPC's gradient-based planner, on the controller's
own model (`algorithm/planners/ilqg.py`), its derivatives by batched finite differences through
`mujoco.rollout`. Its settings per problem are the problem's preset for `ilqg`; any can be
given, `ilqg[horizon_s=1,iterations=2]`.
"""

import dataclasses
from typing import Any

import numpy as np

from fqi_mujoco.algorithm.planners.ilqg import ILQG, ILQGSettings
from fqi_mujoco.algorithm.planners.planning import Cost
from fqi_mujoco.controllers.interface import EntryOptions
from fqi_mujoco.controllers.maker import Maker
from fqi_mujoco.controllers.planner_entry import InfeasibleBudget, PlannerEntry, PlanSettings
from fqi_mujoco.problems import Problem

__all__ = ["ILQGMPC", "Settings", "make"]


@dataclasses.dataclass(frozen=True)
class Settings(ILQGSettings, PlanSettings):
  """The entry's settings: the horizon, cost and budget (`PlanSettings`), then iLQG's own
  (`ILQGSettings`; a budget sets `iterations` instead)."""


class ILQGMPC(PlannerEntry):
  """iLQG over H control steps, warm-started from the shifted previous plan (`Settings`;
  goal and problem: `planner_entry.PlannerEntry`)."""

  takes_terminal = False
  why_no_terminal = (
    "ilqg takes no terminal value: its backward pass needs the value's gradient and "
    "Hessian at the horizon's end, and the interpolated V is piecewise multilinear (its "
    "Hessian is zero inside every cell and undefined across them), so a finite-difference "
    "quadratic of it carries no curvature; use mpc or cem"
  )

  def _build(
    self, model: Any, cost: Cost, low: np.ndarray, high: np.ndarray, n_substeps: int, horizon: int
  ) -> tuple[ILQG, dict[str, Any]]:
    settings = self.settings
    if self.budget is not None:
      single = dataclasses.replace(settings, iterations=1)
      one = ILQG(
        model, cost, low, high, n_substeps=n_substeps, horizon=horizon, settings=single, threads=1
      )
      nominal = horizon * n_substeps
      per_iteration = one.physics_steps_per_plan - nominal
      one.close()
      iterations = (self.budget - nominal) // per_iteration
      if iterations < 1:
        raise InfeasibleBudget(
          f"budget {self.budget} is below one iLQG iteration of {per_iteration + nominal} "
          f"physics steps at horizon_s {self.horizon_s:g}; give a larger budget or a "
          f"shorter horizon_s"
        )
      settings = dataclasses.replace(settings, iterations=iterations)
    planner = ILQG(
      model, cost, low, high, n_substeps=n_substeps, horizon=horizon, settings=settings,
      wrap=self.cost_wrap,
    )  # fmt: skip
    return planner, {"iterations": settings.iterations}


def _make(problem: Problem, options: EntryOptions, settings: Settings) -> ILQGMPC:
  del options
  return ILQGMPC(settings, goal=problem.goal, problem=problem)


# The entry `ilqg`: iLQG with the problem's preset and the settings given.
make = Maker("ilqg", _make, Settings, planner=True)
