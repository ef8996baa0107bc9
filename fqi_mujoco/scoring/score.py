"""Scoring a controller: one protocol for every entry of the benchmark.

- The runs are the problem's protocol's (`problems.protocol`): on a suite task episode k
  in a fresh environment seeded `random = seed + k`, from the task's own start, at its own
  control rate, scored by the undiscounted sum of its rewards; on the arm the paper's x0
  and the study's 30 rest starts, 10 s each, scored by the discounted box return
  sum_k 0.98^k r_{k+1} (eq. 14), success being in the goal box for the whole final
  second, with Real AI Gym's criteria of each run beside it.
- Every score reports the mean, the minimum and the interquartile mean with its 95%
  bootstrap interval (rliable's statistic on one task, where the stratified bootstrap is
  the plain one over episodes: `scipy.stats.bootstrap`, percentile method, 2,000
  resamples, seed 0).
- Real time (`real_time=True`, `benchmark --real-time`): the plant does not wait. A
  control step whose computation overruns the control period leaves the previous action
  applied for the periods it overran (`algorithm.real_time`); the row records the missed
  deadlines, the steps held, and the real-time factor, the control period over the mean
  computation of a call (at least 1: it keeps up on average).
- The real-time agent (`real_time="agent"`, `benchmark --real-time agent`), for a
  planner entry: the planner replans continuously and each control step applies the
  newest plan evaluated at that step (`algorithm.planners.real_time_agent`); the row records the
  real-time factor (the period over a plan's mean computation), the replans per second,
  the plan's age when applied (median, 99th percentile) and the steps without a plan;
  with an LQR catch (`catch=lqr`), the steps it held and its check's milliseconds.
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

from fqi_mujoco.algorithm import closed_loop, state
from fqi_mujoco.algorithm.planners.real_time_agent import AgentRecord, RealTimeAgent
from fqi_mujoco.algorithm.real_time import RealTime
from fqi_mujoco.controllers.contract import Checked, in_context
from fqi_mujoco.controllers.entries import Entry, as_entry
from fqi_mujoco.controllers.interface import EntryOptions, Preparation
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem
from fqi_mujoco.problems.protocol import Run, play

__all__ = ["score", "score_controller", "iqm_interval", "torque_criteria"]

_BOOTSTRAP_RESAMPLES = 2000


def iqm_interval(returns: np.ndarray) -> tuple[float, tuple[float, float]]:
  """The interquartile mean of the returns and its 95% percentile-bootstrap interval."""
  # scipy.stats takes about a second to import: only a command that scores pays for it
  # (every subcommand's parser imports this module for its defaults).
  import scipy.stats  # noqa: PLC0415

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


REAL_TIME_MODES = ("off", "hold", "agent")


def real_time_mode(real_time: "bool | str") -> str:
  """ "off", "hold" or "agent" from a `real_time` argument (False, True for "hold", or a
  mode's name).

  Raises:
    ValidationError: anything else.
  """
  if isinstance(real_time, bool):
    return "hold" if real_time else "off"
  if real_time not in REAL_TIME_MODES:
    raise ValidationError(
      f"real_time must be True, False or one of {list(REAL_TIME_MODES)}, got {real_time!r}"
    )
  return str(real_time)


@dataclasses.dataclass(frozen=True)
class _Runs:
  returns: list[float]
  first: closed_loop.Trajectory
  starts: list[dict[str, Any]]
  clipped_steps: int
  steps: int = 0
  held_steps: int = 0
  missed_deadlines: int = 0
  agent: AgentRecord | None = None  # The agent's runs, pooled.


def _agent_of(timed: _Timed, env: Any, clock: Callable[[], float]) -> RealTimeAgent:
  """The real-time agent around the entry's planner, which `prepare` made.

  Raises:
    ValidationError: an entry that is not a planner entry.
  """
  planner: Any = getattr(timed.controller.controller, "planner", None)
  if not callable(getattr(planner, "whole_plan", None)):
    raise ValidationError(
      f"real_time 'agent' runs a planner entry (mpc, cem, ilqg, or a PlannerEntry of "
      f"your own); {timed.controller.name} has no planner with whole_plan and advance"
    )
  spec = env.action_spec()
  return RealTimeAgent(
    planner,
    period=env.control_timestep(),
    low=spec.minimum,
    high=spec.maximum,
    clock=clock,
    catch=getattr(timed.controller.controller, "catch", None),
  )


def _runs(
  timed: _Timed,
  problem: Problem,
  runs: list[Run],
  real_time: RealTime | None = None,
  agent_clock: Callable[[], float] | None = None,
) -> _Runs:
  """The protocol's runs of the controller; with fixed starts, a record of each. With
  `agent_clock`, each run is the real-time agent's (on that clock)."""
  protocol = problem.protocol
  returns, records, first, clipped = [], [], None, 0
  total_steps = held = missed = 0
  agents: list[AgentRecord] = []
  for run in runs:
    with in_context(timed.controller.name, f"{problem.name}, {run.label()}"):
      env = problem.run_environment(run)
      timed.controller.reset()
      act: Callable[[Any], np.ndarray] = _Sensor(env.physics, timed)
      if agent_clock is not None:
        agent = _agent_of(timed, env, agent_clock)
        agents.append(agent.record)
        act = _Sensor(env.physics, agent)
      trajectory = play(env, protocol, run, act, real_time=real_time)
    returns.append(protocol.score(trajectory))
    clipped += trajectory.clipped_steps
    total_steps += len(trajectory.actions)
    held += trajectory.held_steps
    missed += trajectory.missed_deadlines
    first = trajectory if first is None else first
    if run.start is not None:
      records.append(_start_record(problem, env, run, trajectory))
  assert first is not None
  pooled = None if agent_clock is None else AgentRecord.pooled(agents)
  return _Runs(returns, first, records, clipped, total_steps, held, missed, pooled)


def _start_record(
  problem: Problem, env: Any, run: Run, trajectory: closed_loop.Trajectory
) -> dict[str, Any]:
  """A fixed start's record: its success, when it reached the goal for good, its return,
  its clipped steps and Real AI Gym's criteria."""
  assert run.start is not None
  return {
    "x0": list(run.start),
    "success": None
    if problem.success is None
    else problem.success.holds(trajectory.states, env, rewards=trajectory.rewards),
    "time_to_goal_s": trajectory.time_to_goal_s,
    "discounted_return": trajectory.discounted_return,
    "clipped_steps": trajectory.clipped_steps,
    **torque_criteria(trajectory, env.physics.model.nq),
  }


def _agent_report(record: AgentRecord, period: float) -> dict[str, Any]:
  """The agent's row: its real-time factor (the period over a plan's mean computation),
  replans a second, the plan's age when applied (ms) and the steps without a plan."""
  ages_ms = np.array(record.ages, dtype=float) * period * 1e3
  mean_s = float(np.mean(record.plan_s))  # The agent makes its first plan at step 0.
  return {
    "mode": "agent",
    "factor": period / mean_s,
    "replans_per_s": 1.0 / mean_s,
    "plans": len(record.plan_s),
    "plan_age_ms_median": float(np.median(ages_ms)) if ages_ms.size else None,
    "plan_age_ms_p99": float(np.percentile(ages_ms, 99)) if ages_ms.size else None,
    "no_plan_steps": record.no_plan_steps,
    "caught_steps": record.caught_steps,
    "catch_ms_median": float(np.median(record.catch_s)) * 1e3 if record.catch_s else None,
    "catch_ms_p99": float(np.percentile(record.catch_s, 99)) * 1e3 if record.catch_s else None,
    "missed_deadlines": 0,
    "held_steps": 0,
  }


def score(
  controller: "str | Callable[..., Any] | Entry",
  problem: Problem,
  *,
  episodes: int = 10,
  seed: int = 100,
  starts: int | None = None,
  tuning: bool = False,
  options: EntryOptions = EntryOptions(),
  real_time: bool | str = False,
  call_timeout_s: float | None = None,
) -> tuple[dict[str, Any], closed_loop.Trajectory]:
  """Makes a fresh controller, prepares it on the problem's nominal environment, scores it.

  Args:
    controller: the entry: a registered name ("lqr"), "package.module:factory", or the
      factory itself (`make()` or `make(problem, options)`: `controllers.interface`).
    problem: what it is scored on (`problems.get`).
    episodes: suite tasks: the episodes.
    seed: suite tasks: the first episode's seed.
    starts: with fixed starts (the arm): how many, first first (None: all of them).
    tuning: run the protocol's tuning starts instead (none is among those it is scored
      on); on a suite task the seeds say what is tuned on.
    options: what a learned entry is told (its budget, seed, models folder).
    real_time: True (or "hold"): the plant does not wait for a controller that overruns
      its period; "agent": a planner entry run as the real-time agent (the module
      docstring); False (or "off"): the plant waits.
    call_timeout_s: a control step's call still running after this many seconds is ended
      as the entry's error (`controllers.watchdog`); None: never.

  Returns:
    (row, the first episode's trajectory): the row holds the scores and the compute.

  Raises:
    EntryError: the entry broke its contract (a bad action, a factory that returned no
      controller, settings JSON cannot hold) or its own code raised: one line naming the
      entry, the problem, the episode or start and the control step.
  """
  entry = as_entry(controller)
  with in_context(entry.name, problem.name):
    made = entry.make(problem, options, call_timeout_s=call_timeout_s)
  return score_controller(
    made,
    problem,
    episodes=episodes,
    seed=seed,
    starts=starts,
    tuning=tuning,
    real_time=real_time,
  )


def score_controller(
  controller: Checked,
  problem: Problem,
  *,
  episodes: int,
  seed: int,
  starts: int | None = None,
  tuning: bool = False,
  real_time: bool | str = False,
  clock: Callable[[], float] = time.perf_counter,
) -> tuple[dict[str, Any], closed_loop.Trajectory]:
  """`score` of a controller already made (`Entry.make`), not yet prepared; the real-time
  modes' controller or planner is timed on `clock`."""
  mode = real_time_mode(real_time)
  protocol = problem.protocol
  pool = protocol.tuning_starts if tuning else protocol.starts
  count = (len(pool) if starts is None else starts) if protocol.fixed else episodes
  runs = protocol.runs(count=count, seed=seed, tuning=tuning)
  start = time.perf_counter()
  with in_context(controller.name, problem.name):
    prepared: Preparation = controller.prepare(problem.environment())
  offline_s = time.perf_counter() - start + prepared.earlier_offline_s
  peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
  timed = _Timed(controller)
  done = _runs(
    timed,
    problem,
    runs,
    RealTime(clock) if mode == "hold" else None,
    clock if mode == "agent" else None,
  )
  iqm, interval = iqm_interval(np.array(done.returns))
  # The agent's online cost is its plans' computation (a control step's call holds the
  # plans that fell due in it, none or several).
  online_ms = timed.ms if done.agent is None else [1e3 * s for s in done.agent.plan_s]
  row: dict[str, Any] = {
    "problem": problem.name,
    "seeds": [] if protocol.fixed else [run.random for run in runs],
    "returns": done.returns,
    "mean": float(np.mean(done.returns)),
    "min": float(np.min(done.returns)),
    "iqm": iqm,
    "ci95": list(interval),
    "offline_s": offline_s,
    "offline_transitions": prepared.offline_transitions,
    "online_ms_median": float(np.median(online_ms)),
    "online_ms_p99": float(np.percentile(online_ms, 99)),
    "online_steps_per_control_step": prepared.online_steps_per_control_step,
    "control_steps": len(timed.ms) if done.agent is None else done.steps,
    "clipped_steps": done.clipped_steps,
    "peak_mb": peak_mb,
    "settings": prepared.settings,
  }
  period = problem.environment().control_timestep() if mode != "off" else 0.0
  if mode == "hold":
    # The control period over a call's mean computation: below 1, slower than real time
    # (the held steps are not calls, so they do not flatter it).
    row["real_time"] = {
      "factor": len(timed.ms) * period / max(sum(timed.ms) / 1e3, 1e-12),
      "missed_deadlines": done.missed_deadlines,
      "held_steps": done.held_steps,
    }
  if done.agent is not None:
    row["real_time"] = _agent_report(done.agent, period)
  if protocol.fixed:
    row["starts"] = done.starts
    # None without a success rule: no start succeeds or fails then, and none is counted.
    row["successes"] = (
      None if problem.success is None else sum(bool(s["success"]) for s in done.starts)
    )
  return row, done.first
