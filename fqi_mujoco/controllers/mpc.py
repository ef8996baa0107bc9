"""Sampling MPC as a benchmark entry: predictive sampling on the controller's own model.

Howell, Gileadi, Tunyasuvunakool, Zakka, Erez, Tassa, "Predictive Sampling: Real-time
Behaviour Synthesis with MuJoCo" (2022), the simplest planner of MuJoCo MPC
(`algorithm/predictive_sampling.py`), with MPPI's weighting as a setting. Its settings
per problem are the problem's preset for `mpc`, chosen by the planners' sweep on the tuning
seeds (`studies/planner_tuning.py`); any can be given on the command line,
`mpc[horizon_s=2,noise=0.25]`.
"""

from typing import Any

import numpy as np

from fqi_mujoco.algorithm.planning import Cost
from fqi_mujoco.algorithm.predictive_sampling import PredictiveSampler
from fqi_mujoco.controllers.interface import EntryOptions
from fqi_mujoco.controllers.planner_entry import PlannerEntry, made, rollouts_for_budget
from fqi_mujoco.problems import Problem
from fqi_mujoco.problems.goals import Goal

__all__ = ["SamplingMPC", "make"]


class SamplingMPC(PlannerEntry):
  """Predictive sampling: K roll-outs over H control steps, knot noise on the whole plan.

  Args:
    samples: K (a budget sets it instead). horizon_s: the horizon, s.
    noise: the knot noise's standard deviation, as a fraction of each actuator's range.
    knots: the noise spline's knots over the horizon. spline: "zero", "linear", "cubic".
    keep_nominal: whether the plan itself is a candidate.
    temperature: 0 keeps the cheapest roll-out; above 0, MPPI's weighted average.
    cost: "goal", "reward" or "lqr" (`planner_entry`). budget: physics steps per control step.
    seed: the planner's seed.
    goal, problem: the planning cost's goal and problem (`planner_entry.PlannerEntry`).
  """

  entry_name = "mpc"

  def __init__(
    self,
    *,
    samples: int = 32,
    horizon_s: float = 1.0,
    noise: float = 0.05,
    knots: int = 4,
    spline: str = "linear",
    keep_nominal: bool = True,
    temperature: float = 0.0,
    cost: str = "goal",
    budget: int | None = None,
    seed: int = 0,
    goal: Goal | None = None,
    problem: Problem | None = None,
  ):
    super().__init__(horizon_s=horizon_s, cost=cost, budget=budget, goal=goal, problem=problem)
    self.samples, self.noise, self.knots, self.spline = samples, noise, knots, spline
    self.keep_nominal, self.temperature, self.seed = keep_nominal, temperature, seed

  def _build(
    self, model: Any, cost: Cost, low: np.ndarray, high: np.ndarray, n_substeps: int, horizon: int
  ) -> tuple[PredictiveSampler, dict[str, Any]]:
    samples = self.samples
    if self.budget is not None:
      samples = rollouts_for_budget(self.budget, horizon * n_substeps)
    planner = PredictiveSampler(
      model,
      cost,
      low,
      high,
      n_substeps=n_substeps,
      samples=samples,
      horizon=horizon,
      noise=self.noise,
      knots=self.knots,
      spline=self.spline,
      keep_nominal=self.keep_nominal,
      temperature=self.temperature,
      seed=self.seed,
    )
    settings = {
      "samples": samples,
      "noise": self.noise,
      "knots": self.knots,
      "spline": self.spline,
      "keep_nominal": self.keep_nominal,
      "temperature": self.temperature,
    }
    return planner, settings


def make(problem: Problem, options: EntryOptions, **settings: Any) -> SamplingMPC:
  """The entry `mpc`: predictive sampling with the problem's preset and these settings."""
  del options
  return made(SamplingMPC, "mpc", problem, settings)


make.planner = True  # type: ignore[attr-defined]  # Scored at each budget by --budgets.
