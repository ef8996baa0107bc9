"""iLQG as a benchmark entry: MuJoCo MPC's gradient-based planner, on the controller's
own model (`algorithm/ilqg.py`), its derivatives by batched finite differences through
`mujoco.rollout`. Its settings per problem are the problem's preset for `ilqg`; any can be
given, `ilqg[horizon_s=1,iterations=2]`.
"""

from typing import Any

import numpy as np

from fqi_mujoco.algorithm.ilqg import ILQG
from fqi_mujoco.algorithm.planning import Cost
from fqi_mujoco.controllers.interface import EntryOptions
from fqi_mujoco.controllers.planner_entry import InfeasibleBudget, PlannerEntry, made
from fqi_mujoco.problems import Problem
from fqi_mujoco.problems.goals import Goal

__all__ = ["ILQGMPC", "make"]


class ILQGMPC(PlannerEntry):
  """iLQG over H control steps, warm-started from the shifted previous plan.

  Args:
    horizon_s: the horizon, s. iterations: iLQG iterations per replan (a budget sets
      them instead). replan_every: control steps between replans, the feedback gains
      acting in between.
    cost: "goal", "reward" or "lqr" (`planner_entry`). budget: physics steps per control step.
    goal, problem: the planning cost's goal and problem (`planner_entry.PlannerEntry`).
  """

  entry_name = "ilqg"

  def __init__(
    self,
    *,
    horizon_s: float = 1.0,
    iterations: int = 1,
    replan_every: int = 1,
    cost: str = "goal",
    budget: int | None = None,
    goal: Goal | None = None,
    problem: Problem | None = None,
  ):
    super().__init__(horizon_s=horizon_s, cost=cost, budget=budget, goal=goal, problem=problem)
    self.iterations, self.replan_every = iterations, replan_every

  def _build(
    self, model: Any, cost: Cost, low: np.ndarray, high: np.ndarray, n_substeps: int, horizon: int
  ) -> tuple[ILQG, dict[str, Any]]:
    iterations = self.iterations
    if self.budget is not None:
      one = ILQG(model, cost, low, high, n_substeps=n_substeps, horizon=horizon, threads=1)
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
    planner = ILQG(
      model,
      cost,
      low,
      high,
      n_substeps=n_substeps,
      horizon=horizon,
      iterations=iterations,
      replan_every=self.replan_every,
    )
    settings = {"iterations": iterations, "replan_every": self.replan_every}
    return planner, settings


def make(problem: Problem, options: EntryOptions, **settings: Any) -> ILQGMPC:
  """The entry `ilqg`: iLQG with the problem's preset and these settings."""
  del options
  return made(ILQGMPC, "ilqg", problem, settings)


make.planner = True  # type: ignore[attr-defined]  # Scored at each budget by --budgets.
