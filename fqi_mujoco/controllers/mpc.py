"""Sampling MPC as a benchmark entry: predictive sampling on the controller's own model.

Howell, Gileadi, Tunyasuvunakool, Zakka, Erez, Tassa, "Predictive Sampling: Real-time
Behaviour Synthesis with MuJoCo" (2022), the simplest planner of MuJoCo MPC
(`algorithm/planners/predictive_sampling.py`), with MPPI's weighting as a setting. Its settings
per problem are the problem's preset for `mpc`, chosen by the planners' sweep on the tuning
seeds (`studies/tuning/planners.py`); any can be given on the command line,
`mpc[horizon_s=2,noise=0.25]`.
"""

import dataclasses
from typing import Any

import numpy as np

from fqi_mujoco.algorithm.planners.planning import Cost
from fqi_mujoco.algorithm.planners.predictive_sampling import PredictiveSampler, SamplingSettings
from fqi_mujoco.controllers.interface import EntryOptions
from fqi_mujoco.controllers.maker import Maker
from fqi_mujoco.controllers.planner_entry import PlannerEntry, PlanSettings, rollouts_for_budget
from fqi_mujoco.problems import Problem

__all__ = ["SamplingMPC", "Settings", "make"]


@dataclasses.dataclass(frozen=True)
class Settings(SamplingSettings, PlanSettings):
  """The entry's settings: the horizon, cost and budget (`PlanSettings`), then predictive
  sampling's own (`SamplingSettings`; a budget sets `samples` instead)."""


class SamplingMPC(PlannerEntry):
  """Predictive sampling: K roll-outs over H control steps, knot noise on the whole plan
  (`Settings`; goal and problem: `planner_entry.PlannerEntry`)."""

  def _build(
    self, model: Any, cost: Cost, low: np.ndarray, high: np.ndarray, n_substeps: int, horizon: int
  ) -> tuple[PredictiveSampler, dict[str, Any]]:
    settings = self.settings
    if self.budget is not None:
      samples = rollouts_for_budget(self.budget, horizon * n_substeps)
      settings = dataclasses.replace(settings, samples=samples)
    planner = PredictiveSampler(
      model,
      cost,
      low,
      high,
      n_substeps=n_substeps,
      horizon=horizon,
      settings=settings,
      terminal=self.terminal,
    )
    return planner, {"samples": settings.samples}


def _make(problem: Problem, options: EntryOptions, settings: Settings) -> SamplingMPC:
  del options
  return SamplingMPC(settings, goal=problem.goal, problem=problem)


# The entry `mpc`: predictive sampling with the problem's preset and the settings given.
make = Maker("mpc", _make, Settings, planner=True)
