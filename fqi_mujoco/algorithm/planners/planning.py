"""What the receding-horizon planners share: the running cost they rank plans by, a
plan's total cost from its roll-out, and a plan as the real-time agent applies it.

Each planner (`predictive_sampling`, `cross_entropy`, `ilqg`) keeps a whole plan of H
control steps, simulates on its own model through `rollouts.Rollouts`, applies its plan's
first control and shifts the plan one control step on for the next replan (the warm start).
Each also gives its whole plan (`whole_plan`, a `Plan`) and moves it on by any number of
steps (`advance`), which is how the real-time agent (`real_time_agent`) uses it: a plan
made from the state of one control step is evaluated at a later one.
"""

from collections.abc import Callable
import dataclasses

import numpy as np

from fqi_mujoco import validation

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

# cost(states before (n, D), controls (n, nu), states after (n, D)) -> (n,), lower is better.
Cost = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


# terminal(states at the horizon's end (n, D)) -> (n,) a cost added to each plan's.
Terminal = Callable[[np.ndarray], np.ndarray]


@dataclasses.dataclass(frozen=True, eq=False)
class Plan:
  """A planner's whole plan from the state it was made from, at the control steps after it.

  Attributes:
    controls: (H, nu) the controls of its H control steps.
    low, high: (nu,) the control bounds the feedback's sum is clipped to.
    states: (H + 1, D) the states it expects (iLQG's nominal), None without feedback.
    gains: (H, nu, D) the feedback gains on the state's deviation from them, or None.
  """

  controls: np.ndarray
  low: np.ndarray
  high: np.ndarray
  states: np.ndarray | None = None
  gains: np.ndarray | None = None

  def action(self, steps: int, x: np.ndarray) -> np.ndarray:
    """(nu,) the control `steps` control steps after the plan's state, at state (D,) x:
    its control there (its last one past the horizon), plus the feedback on x's deviation
    from the state it expects, clipped to the bounds."""
    steps = validation.integer("steps", steps, low=0)
    t = min(steps, len(self.controls) - 1)
    u = self.controls[t]
    if self.gains is None or self.states is None:
      return u.copy()
    deviation = np.asarray(x, dtype=float) - self.states[t]
    return np.clip(u + self.gains[t] @ deviation, self.low, self.high)


def plan_costs(
  cost: Cost,
  x: np.ndarray,
  controls: np.ndarray,
  after: np.ndarray,
  terminal: Terminal | None = None,
) -> np.ndarray:
  """(K,) each plan's summed running cost, plus its terminal cost at the state it ends in;
  a plan whose cost is not finite costs inf.

  Args:
    cost: the running cost.
    x: (D,) the state the plans start from.
    controls: (K, H, nu) the plans.
    after: (K, H, D) the states after each of their control steps.
    terminal: a cost of the last states (`terminal_value`: minus a weighted value), None
      for none.
  """
  k, h, nu = controls.shape
  before = np.concatenate([np.broadcast_to(x, (k, 1, len(x))), after[:, :-1]], axis=1)
  running = cost(
    before.reshape(k * h, -1), controls.reshape(k * h, nu), after.reshape(k * h, -1)
  ).reshape(k, h)
  total = np.where(np.isfinite(running), running, np.inf).sum(axis=1)
  if terminal is not None:
    end = np.asarray(terminal(after[:, -1]), dtype=float)
    total = total + np.where(np.isfinite(end), end, np.inf)
  return total
