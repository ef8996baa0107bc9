"""The benchmark's budgets: each planner entry at fixed physics steps per control step.

`benchmark --budgets 1000,4000` adds, for each planner entry (`Entry.planner`), the same
entry at each budget ("mpc" -> "mpc[budget=1000]"), and a budget that holds no plan on a
problem is found before any run, so that it is not run and the manifest says why.
"""

from collections.abc import Sequence

from fqi_mujoco.controllers import entry as find_entry
from fqi_mujoco.controllers import split_settings
from fqi_mujoco.controllers.planner_entry import InfeasibleBudget, PlannerEntry
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem

__all__ = ["infeasible_budgets", "with_budgets"]


def with_budgets(controllers: Sequence[str], budgets: Sequence[int]) -> list[str]:
  """The entries, then each planner entry at each budget: "mpc" -> "mpc[budget=1000]"
  (its other settings kept: "mpc[noise=0.1,budget=1000]").

  Raises:
    ValidationError: a budget that is not a positive integer, or given twice.
  """
  for budget in budgets:
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
      raise ValidationError(f"budgets must be positive integers (physics steps), got {budget!r}")
  if len(set(budgets)) < len(budgets):
    raise ValidationError(f"budgets must be listed once each, got {list(budgets)}")
  out = list(controllers)
  for name in controllers:
    base, settings = split_settings(name)
    if not budgets or not find_entry(name).planner:
      continue
    if "budget" in dict(settings):
      raise ValidationError(f"{name} has a budget already; --budgets gives one to each planner")
    for budget in budgets:
      given = ",".join(f"{k}={v!r}" for k, v in settings)
      out.append(f"{base}[{given + ',' if given else ''}budget={budget}]")
  return out


def infeasible_budgets(
  controllers: Sequence[str], problems: Sequence[Problem]
) -> list[dict[str, str]]:
  """The (budgeted entry, problem) pairs whose budget holds no plan: each prepared here on
  the nominal environment (a planner's preparation does no offline work), before any run.
  They are not run, and the manifest and the table say why."""
  out = []
  for name in controllers:
    if "budget" not in dict(split_settings(name)[1]):
      continue
    for problem in problems:
      made = find_entry(name).make(problem).controller
      try:
        made.prepare(problem.environment())
      except InfeasibleBudget as e:
        out.append({"controller": name, "problem": problem.name, "why": str(e)})
      finally:
        if isinstance(made, PlannerEntry):
          made.close()  # Its roll-outs' thread pool; the runs make their own.
  return out
