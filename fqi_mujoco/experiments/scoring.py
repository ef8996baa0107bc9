"""Scoring a controller: one protocol for every entry of the benchmark.

- Suite tasks: episode k in a fresh environment seeded `random = seed + k`, from the task's
  own start, at its own control rate, scored by the undiscounted sum of its rewards.
- The arm: the paper's x0 and the study's 30 rest starts, 10 s each, scored by the
  discounted box return sum_k 0.98^k r_{k+1} (eq. 14); success is being in the goal box
  for the whole final second. Beside them, Real AI Gym's criteria of each run.
- Every score reports the mean, the minimum and the interquartile mean with its 95%
  bootstrap interval (rliable's statistic on one task, where the stratified bootstrap is
  the plain one over episodes: `scipy.stats.bootstrap`, percentile method, 2,000
  resamples, seed 0).
- Compute: the preparation's wall seconds, its simulator transitions and the process's
  peak memory after it, and each control step's wall time (median, 99th percentile).
- Every action is checked by the control loop (`algorithm.action_check`): one that is not
  a finite array of the actuators' shape stops the run with an error naming the entry,
  the problem, the episode or start and the control step; one outside the actuators'
  range is clipped to it, as the actuator would, and counted (`clipped_steps`).

The controller sees the observed (qpos, qvel), read by this runner from the plant's
physics after each step, as a sensor would report it; it never reads the plant itself.
"""

from collections.abc import Callable
import dataclasses
import resource
import time
from typing import Any

import numpy as np
import scipy.stats

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import closed_loop, state
from fqi_mujoco.experiments import paper_setup, study
from fqi_mujoco.experiments.controllers.contract import Checked, in_context
from fqi_mujoco.experiments.controllers.entries import Entry, as_entry
from fqi_mujoco.experiments.controllers.interface import EntryOptions, Preparation
from fqi_mujoco.experiments.problems import Problem
from fqi_mujoco.experiments.success import Success

__all__ = [
  "score",
  "score_controller",
  "iqm_interval",
  "torque_criteria",
  "ARM_SECONDS",
  "ARM_STARTS",
  "FINAL_SECOND",
]

ARM_SECONDS = 10.0
ARM_STARTS = len(study.starts())  # The paper's x0 and the study's 30 rest states.
FINAL_SECOND = 1.0  # The arm's success: in the goal box for the whole last second.
_BOOTSTRAP_RESAMPLES = 2000


def iqm_interval(returns: np.ndarray) -> tuple[float, tuple[float, float]]:
  """The interquartile mean of the returns and its 95% percentile-bootstrap interval."""
  returns = np.asarray(returns, dtype=float)
  iqm = float(scipy.stats.trim_mean(returns, 0.25))
  if np.ptp(returns) == 0.0 or len(returns) < 2:
    return iqm, (iqm, iqm)  # No spread to resample.
  result = scipy.stats.bootstrap(
    (returns,),
    lambda x, axis: scipy.stats.trim_mean(x, 0.25, axis=axis),
    n_resamples=_BOOTSTRAP_RESAMPLES,
    confidence_level=0.95,
    method="percentile",
    random_state=np.random.default_rng(0),
  )
  interval = result.confidence_interval
  return iqm, (float(interval.low), float(interval.high))


def torque_criteria(trajectory: closed_loop.Trajectory, n_qpos: int) -> dict[str, float]:
  """Real AI Gym's per-run criteria of a trajectory (actuators on the joints, gear 1).

  max |tau|; integrated torque sum_k |tau_k| dt; torque cost sum_k tau_k' tau_k; torque
  smoothness, the standard deviation of tau_{k+1} - tau_k; velocity cost
  sum_k qdot_k' qdot_k over the visited states; and energy, sum_k |tau_k . qdot_k| dt
  with qdot_k the mean of the step's end velocities: the mechanical work the motors did,
  whichever its sign.
  """
  tau = trajectory.actions
  dt = float(trajectory.times[1] - trajectory.times[0])
  qdot = trajectory.states[:, n_qpos:]
  mid = (qdot[:-1] + qdot[1:]) / 2
  return {
    "max_torque": float(np.abs(tau).max()),
    "integrated_torque": float(np.abs(tau).sum() * dt),
    "torque_cost": float((tau**2).sum()),
    "torque_smoothness": float(np.std(np.diff(tau, axis=0))) if len(tau) > 1 else 0.0,
    "velocity_cost": float((qdot**2).sum()),
    "energy": float(np.abs((tau * mid).sum(axis=1)).sum() * dt),
  }


class _Timed:
  """The controller with the wall time of each call recorded, ms."""

  def __init__(self, controller: Checked):
    self.controller = controller
    self.ms: list[float] = []

  def __call__(self, x: np.ndarray) -> np.ndarray:
    start = time.perf_counter()
    action = self.controller(x)
    self.ms.append((time.perf_counter() - start) * 1e3)
    return action


@dataclasses.dataclass(frozen=True)
class _Sensor:
  """What the runner hands the controller each step: the plant's (qpos, qvel), read."""

  physics: Any
  controller: Callable[[np.ndarray], np.ndarray]

  def __call__(self, time_step: Any) -> np.ndarray:
    del time_step  # The controller sees the state, not the task's observation.
    return self.controller(state.physics_state(self.physics))


@dataclasses.dataclass(frozen=True)
class _Runs:
  returns: list[float]
  first: closed_loop.Trajectory
  starts: list[dict[str, Any]]
  clipped_steps: int


def _suite_runs(timed: _Timed, problem: Problem, episodes: int, seed: int) -> _Runs:
  returns, first, clipped = [], None, 0
  for k in range(episodes):
    with in_context(timed.controller.name, f"{problem.name}, episode {k} (seed {seed + k})"):
      env = problem.environment(random=seed + k)
      timed.controller.reset()
      time_step = env.reset()
      sensor = _Sensor(env.physics, timed)
      trajectory = closed_loop.run_steps(env, sensor, time_step=time_step)
    returns.append(trajectory.total_reward)
    clipped += trajectory.clipped_steps
    first = trajectory if first is None else first
  assert first is not None
  return _Runs(returns, first, [], clipped)


def _arm_runs(timed: _Timed, problem: Problem, x0s: np.ndarray) -> _Runs:
  returns, records, first, clipped = [], [], None, 0
  kwargs = {**dict(problem.task_kwargs), "time_limit": ARM_SECONDS}
  env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK, task_kwargs=kwargs)
  success = problem.success or Success("goal_box", final_s=FINAL_SECOND)
  for i, x0 in enumerate(x0s):
    with in_context(timed.controller.name, f"{problem.name}, start {i}"):
      timed.controller.reset()
      trajectory = closed_loop.closed_loop(
        env, timed, x0, seconds=ARM_SECONDS, gamma=paper_setup.GAMMA
      )
    assert trajectory.in_goal is not None
    returns.append(trajectory.discounted_return)
    clipped += trajectory.clipped_steps
    records.append(
      {
        "x0": [float(v) for v in x0],
        "success": success.holds(trajectory.states, env),
        "time_to_goal_s": trajectory.time_to_goal_s,
        "discounted_return": trajectory.discounted_return,
        "clipped_steps": trajectory.clipped_steps,
        **torque_criteria(trajectory, 2),
      }
    )
    first = trajectory if first is None else first
  assert first is not None
  return _Runs(returns, first, records, clipped)


def score(
  controller: "str | Callable[..., Any] | Entry",
  problem: Problem,
  *,
  episodes: int = 10,
  seed: int = 100,
  starts: int = ARM_STARTS,
  start_states: np.ndarray | None = None,
  options: EntryOptions = EntryOptions(),
) -> tuple[dict[str, Any], closed_loop.Trajectory]:
  """Makes a fresh controller, prepares it on the problem's nominal environment, scores it.

  Args:
    controller: the entry: a registered name ("lqr"), "package.module:factory", or the
      factory itself (`make()` or `make(problem, options)`: `controllers.interface`).
    problem: what it is scored on (`problems.get`).
    episodes: suite tasks: the episodes.
    seed: suite tasks: the first episode's seed.
    starts: the arm: how many of its ARM_STARTS starts (x0 first).
    start_states: the arm: (n, 4) other start states instead (the tuning's, which are
      not among the ones it is scored on).
    options: what a learned entry is told (its budget, seed, models folder).

  Returns:
    (row, the first episode's trajectory): the row holds the scores and the compute.

  Raises:
    EntryError: the entry broke its contract (a bad action, a factory that returned no
      controller, settings JSON cannot hold) or its own code raised: one line naming the
      entry, the problem, the episode or start and the control step.
  """
  entry = as_entry(controller)
  with in_context(entry.name, problem.name):
    made = entry.make(problem, options)
  return score_controller(
    made, problem, episodes=episodes, seed=seed, starts=starts, start_states=start_states
  )


def score_controller(
  controller: Checked,
  problem: Problem,
  *,
  episodes: int,
  seed: int,
  starts: int = ARM_STARTS,
  start_states: np.ndarray | None = None,
) -> tuple[dict[str, Any], closed_loop.Trajectory]:
  """`score` of a controller already made (`Entry.make`), not yet prepared."""
  start = time.perf_counter()
  with in_context(controller.name, problem.name):
    prepared: Preparation = controller.prepare(problem.environment())
  offline_s = time.perf_counter() - start + prepared.earlier_offline_s
  peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
  timed = _Timed(controller)
  arm = problem.domain == paper_setup.DOMAIN
  if arm:
    x0s = study.starts()[:starts] if start_states is None else np.asarray(start_states)
    runs = _arm_runs(timed, problem, x0s)
  else:
    runs = _suite_runs(timed, problem, episodes, seed)
  iqm, interval = iqm_interval(np.array(runs.returns))
  row: dict[str, Any] = {
    "problem": problem.name,
    "seeds": [] if arm else list(range(seed, seed + episodes)),
    "returns": runs.returns,
    "mean": float(np.mean(runs.returns)),
    "min": float(np.min(runs.returns)),
    "iqm": iqm,
    "ci95": list(interval),
    "offline_s": offline_s,
    "offline_transitions": prepared.offline_transitions,
    "online_ms_median": float(np.median(timed.ms)),
    "online_ms_p99": float(np.percentile(timed.ms, 99)),
    "online_steps_per_control_step": prepared.online_steps_per_control_step,
    "control_steps": len(timed.ms),
    "clipped_steps": runs.clipped_steps,
    "peak_mb": peak_mb,
    "settings": prepared.settings,
  }
  if arm:
    row["starts"] = runs.starts
    row["successes"] = sum(s["success"] for s in runs.starts)
  return row, runs.first
