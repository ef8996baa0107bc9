"""Sampling MPC as a benchmark entry: predictive sampling on the controller's own model.

Howell, Gileadi, Tunyasuvunakool, Zakka, Erez, Tassa, "Predictive Sampling: Real-time
Behaviour Synthesis with MuJoCo" (2022), the simplest planner of MuJoCo MPC
(`algorithm/predictive_sampling.py`). It replans at every control step from the observed
state, with the planning cost of the problem's goal (`problems/goals.py`) (a sparse task
reward gives a sampler no signal where no rollout reaches the goal, so, as MuJoCo MPC's
tasks do, it ranks rollouts by its own dense cost); it is scored, like every entry, by
the task's reward.
"""

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm import durations
from fqi_mujoco.algorithm.predictive_sampling import PredictiveSampler
from fqi_mujoco.controllers.interface import (
  EntryOptions,
  Preparation,
  model_name,
  own_model,
)
from fqi_mujoco.problems import Problem, goals
from fqi_mujoco.problems.goals import Goal

__all__ = ["SamplingMPC", "make"]


class SamplingMPC:
  """Predictive sampling: K candidates over H control steps, noise a fraction of the range.

  The defaults are the tuned entry, chosen by its sweep on the tuning seeds
  (`studies/tuning.py`): a 1 s horizon over 4 knots with noise 0.05 of the range was
  best on cartpole balance and the arm, and level on cartpole swingup.

  Args:
    samples: K. horizon_s: the horizon, s (H = horizon_s / the control timestep).
    noise: the noise's standard deviation, as a fraction of each actuator's range.
    knots: the control spline's knots over the horizon.
    seed: the planner's seed.
    goal: the planning cost's goal (`problems.goals.Goal`); None: the one written for the
      environment's MJCF model.
  """

  def __init__(
    self,
    *,
    samples: int = 32,
    horizon_s: float = 1.0,
    noise: float = 0.05,
    knots: int = 4,
    seed: int = 0,
    goal: Goal | None = None,
  ):
    self.goal = goal
    self.samples, self.horizon_s, self.noise, self.seed = samples, horizon_s, noise, seed
    self.knots = knots
    self._planner: PredictiveSampler | None = None

  def prepare(self, env: control.Environment) -> Preparation:
    model, _ = own_model(env)
    goal = self.goal or goals.goal_of(model_name(model))
    spec = env.action_spec()
    horizon = durations.whole_steps(
      self.horizon_s, env.control_timestep(), message="horizon_s must be a multiple of Ts"
    )
    n_substeps = durations.n_substeps(env)
    self._planner = PredictiveSampler(
      model,
      goal.planning_cost,
      spec.minimum,
      spec.maximum,
      n_substeps=n_substeps,
      samples=self.samples,
      horizon=horizon,
      noise=self.noise,
      knots=self.knots,
      seed=self.seed,
    )
    return Preparation(
      offline_transitions=0,
      online_steps_per_control_step=self.samples * horizon * n_substeps,
      settings={
        "samples": self.samples,
        "horizon_s": self.horizon_s,
        "horizon_steps": horizon,
        "noise": self.noise,
        "knots": self.knots,
        "planning_cost": goal.description,
      },
    )

  def reset(self) -> None:
    if self._planner is not None:
      self._planner.reset()

  def __call__(self, state: np.ndarray) -> np.ndarray:
    if self._planner is None:
      raise RuntimeError("prepare(env) must run before the controller acts")
    return self._planner.plan(state)


def make(problem: Problem, options: EntryOptions) -> SamplingMPC:
  """The entry `mpc`: the tuned sampler, ranking by the problem's planning cost."""
  del options
  return SamplingMPC(goal=problem.goal)
