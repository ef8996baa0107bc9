"""The real-time agent, as MuJoCo MPC runs one: the planner replans continuously from the
newest observed state, the plant never waits for it, and at every control step the newest
finished plan is evaluated at that step (its control there, plus iLQG's feedback on the
state's deviation), never a held stale action.

The agent is simulated on one timeline, the plant's: control step k happens at k Ts. The
planner's work is timed on `clock`, and each plan takes, on the timeline, the seconds its
computation took. A plan started at time s is made from the state observed at the last
control step b at or before s, warm-started from the previous plan moved on by the steps
between their states (`advance`); it is published at s + elapsed, and the planner starts
its next plan at once (MuJoCo MPC's planner loop). Control step k applies the newest plan
published at or before k Ts, k - b steps after its state (the plan's age); before the
first plan is published, zero (clipped to the bounds), counted as a step without a plan.
With a catch (`lqr_catch`), each control step first asks it, on the state observed then,
whether it holds the plant; where it does, its control is applied instead of the plan's.
Its check runs on the planner's cores: its seconds on the clock push the planner's next
plan back on the timeline.

The plant stands for the world, so it costs no time on the timeline, and the planner has
the process to itself, as it has its own thread and cores beside a real plant: MuJoCo MPC
runs it in its own thread beside a physics thread; here one process plays both, in the
order the timeline gives, which makes a run repeatable given the clock's readings (a fake
clock makes the schedule exact: the tests). A planner faster than the period replans
several times from the same observed state, each from the last, as MuJoCo MPC's does
between two physics steps; the episode then takes its real duration.
"""

from collections.abc import Callable
import dataclasses
import math
import time
from typing import Protocol

import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm.planners.planning import Plan
from fqi_mujoco.errors import ValidationError

__all__ = ["AgentRecord", "RealTimeAgent"]

_TOLERANCE = 1e-9  # Of a period: times this close are the same instant.


class WholePlanner(Protocol):
  """What the agent needs of a planner (`predictive_sampling`, `cross_entropy`, `ilqg`)."""

  def whole_plan(self, x: np.ndarray) -> Plan: ...

  def advance(self, steps: int) -> None: ...


class Catch(Protocol):
  """What the agent needs of a catch (`lqr_catch.LqrCatch`)."""

  def captures(self, x: np.ndarray) -> bool: ...

  def action(self, x: np.ndarray) -> np.ndarray: ...


@dataclasses.dataclass
class AgentRecord:
  """What one run of the agent did.

  Attributes:
    plan_s: each plan's computation, s (the clock's), published or not by the run's end.
    ages: the age of the plan each control step applied, in control steps (the steps
      since the state it was made from); none for a step without a plan.
    no_plan_steps: the control steps before the first plan was published.
    catch_s: each control step's check of the catch, s (the clock's); none without one.
    caught_steps: the control steps whose control was the catch's.
  """

  plan_s: list[float] = dataclasses.field(default_factory=list)
  ages: list[int] = dataclasses.field(default_factory=list)
  no_plan_steps: int = 0
  catch_s: list[float] = dataclasses.field(default_factory=list)
  caught_steps: int = 0

  @classmethod
  def pooled(cls, records: list["AgentRecord"]) -> "AgentRecord":
    """The records of several runs as one."""
    return cls(
      [s for r in records for s in r.plan_s],
      [a for r in records for a in r.ages],
      sum(r.no_plan_steps for r in records),
      [s for r in records for s in r.catch_s],
      sum(r.caught_steps for r in records),
    )


class RealTimeAgent:
  """A planner run as a real-time agent (the module docstring): called with the observed
  state at each control step, in order, it returns the control to apply.

  Args:
    planner: has `whole_plan(x) -> Plan` and `advance(steps)`; reset by the caller.
    period: Ts, the control period, s.
    low, high: (nu,) the control bounds (the zero action before the first plan is clipped).
    clock: seconds, monotonic, read around each plan's computation (a fake one in tests).
    catch: asked at each control step whether its control is applied instead (None: never).

  Raises:
    ValidationError: a period that is not positive, or bounds of different shapes.
  """

  def __init__(
    self,
    planner: WholePlanner,
    *,
    period: float,
    low: np.ndarray,
    high: np.ndarray,
    clock: Callable[[], float] = time.perf_counter,
    catch: Catch | None = None,
  ):
    validation.number("period", period, above=0, finite=True, unit="seconds")
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    if low.shape != high.shape or low.ndim != 1:
      raise ValidationError(f"low and high must be (nu,) arrays, got {low.shape}, {high.shape}")
    self.planner, self.period, self.clock = planner, float(period), clock
    self.catch = catch
    self.idle = np.clip(np.zeros(low.shape), low, high)
    self.record = AgentRecord()
    self._observed: list[np.ndarray] = []  # The state at each control step so far.
    self._free_at = 0.0  # When the planner starts its next plan, s on the timeline.
    self._last_state_step: int | None = None  # The state step of the last plan started.
    self._pending: list[tuple[float, int, Plan]] = []  # (published at, state step, plan).
    self._newest: tuple[int, Plan] | None = None

  def _plan_until(self, now: float) -> None:
    """Makes every plan the planner starts at or before `now`."""
    while self._free_at <= now + _TOLERANCE * self.period:
      step = min(len(self._observed) - 1, math.floor(self._free_at / self.period + _TOLERANCE))
      if self._last_state_step is not None:
        self.planner.advance(step - self._last_state_step)
      began = self.clock()
      plan = self.planner.whole_plan(self._observed[step])
      elapsed = self.clock() - began
      if not elapsed > 0:
        raise ValidationError(f"clock must advance while a plan is made, it read {elapsed!r} s")
      self._last_state_step = step
      self.record.plan_s.append(elapsed)
      self._free_at += elapsed
      self._pending.append((self._free_at, step, plan))

  def __call__(self, x: np.ndarray) -> np.ndarray:
    """(nu,) the control at this control step, from its observed (D,) state x."""
    k = len(self._observed)
    self._observed.append(np.array(x, dtype=float))
    now = k * self.period
    self._plan_until(now)
    while self._pending and self._pending[0][0] <= now + _TOLERANCE * self.period:
      _, step, plan = self._pending.pop(0)
      self._newest = (step, plan)
    if self.catch is not None:
      began = self.clock()
      caught = self.catch.captures(self._observed[k])
      elapsed = self.clock() - began
      self.record.catch_s.append(elapsed)
      self._free_at += elapsed  # The check ran on the planner's cores.
      if caught:
        self.record.caught_steps += 1
        return np.asarray(self.catch.action(self._observed[k]), dtype=float)
    if self._newest is None:
      self.record.no_plan_steps += 1
      return self.idle.copy()
    step, plan = self._newest
    self.record.ages.append(k - step)
    return plan.action(k - step, self._observed[k])
