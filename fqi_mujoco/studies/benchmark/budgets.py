"""The benchmark's budgets: each planner entry at fixed physics steps per control step.

`benchmark --budgets 1000,4000` adds, for each planner entry (`Entry.planner`), the same
entry at each budget ("mpc" -> "mpc[budget=1000]"), and a budget that holds no plan on a
problem is found before any run, so that it is not run and the manifest says why.
"""

from collections.abc import Sequence

from fqi_mujoco import validation
from fqi_mujoco.controllers import Entry
from fqi_mujoco.controllers.planner_entry import InfeasibleBudget, PlannerEntry
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem

__all__ = ["infeasible_budgets", "with_budgets"]


def with_budgets(controllers: Sequence[Entry], budgets: Sequence[int]) -> list[Entry]:
  """The entries, then each planner entry at each budget: "mpc" -> "mpc[budget=1000]"
  (its other settings kept: "mpc[noise=0.1,budget=1000]").

  Raises:
    ValidationError: a budget that is not a positive integer, or given twice; a planner
      that has a budget already.
  """
  for budget in budgets:
    validation.integer("budgets", budget, low=1, note="physics steps, each budget")
  if len(set(budgets)) < len(budgets):
    raise ValidationError(f"budgets must be listed once each, got {list(budgets)}")
  out = list(controllers)
  for entry in controllers:
    if not budgets or not entry.planner:
      continue
    if "budget" in entry.given:
      raise ValidationError(
        f"{entry.name} has a budget already; --budgets gives one to each planner"
      )
    out += [entry.with_settings(budget=budget) for budget in budgets]
  return out


def infeasible_budgets(
  controllers: Sequence[Entry], problems: Sequence[Problem]
) -> list[dict[str, str]]:
  """The (budgeted entry, problem) pairs whose budget holds no plan: each prepared here on
  the nominal environment (a planner's preparation does no offline work), before any run.
  They are not run, and the manifest and the table say why."""
  out = []
  for entry in controllers:
    if "budget" not in entry.given:
      continue
    for problem in problems:
      made = entry.make(problem).controller
      try:
        made.prepare(problem.environment())
      except InfeasibleBudget as e:
        out.append({"controller": entry.name, "problem": problem.name, "why": str(e)})
      finally:
        if isinstance(made, PlannerEntry):
          made.close()  # Its roll-outs' thread pool; the runs make their own.
  return out
