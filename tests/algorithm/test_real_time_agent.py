"""The real-time agent on a fake clock: a planner slower than the period still has its newest
plan applied at the current step (never a held action), a faster one replans from the same
observed state, and the plan-age record follows the schedule; then the agent through the
scoring protocol, with the planners' whole plans."""

import numpy as np
import pytest

from fqi_mujoco import problems
from fqi_mujoco.algorithm.planners import planning
from fqi_mujoco.algorithm.planners.real_time_agent import RealTimeAgent
from fqi_mujoco.controllers import mpc
from fqi_mujoco.controllers.contract import Checked
from fqi_mujoco.controllers.mpc import SamplingMPC
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.scoring import score as scoring

_PERIOD = 0.01
_LOW, _HIGH = np.array([-100.0]), np.array([100.0])


class _Clock:
  def __init__(self):
    self.now = 0.0

  def __call__(self) -> float:
    return self.now


class _Scripted:
  """Plan n's control at step i is 10 n + i; each plan takes `periods` periods."""

  def __init__(self, clock: _Clock, periods: float):
    self.clock, self.periods = clock, periods
    self.made_from: list[float] = []  # The state each plan was made from (its x[0]).
    self.advanced: list[int] = []

  def whole_plan(self, x):
    n = len(self.made_from)
    self.made_from.append(float(x[0]))
    self.clock.now += self.periods * _PERIOD
    return planning.Plan((10.0 * n + np.arange(20.0))[:, None], _LOW, _HIGH)

  def advance(self, steps):
    self.advanced.append(steps)


def _drive(agent, steps):
  """The agent at each control step, the observed state's x[0] being the step's index."""
  return np.array([agent(np.array([float(k), 0.0]))[0] for k in range(steps)])


def test_a_planner_three_periods_slow_applies_its_newest_plan_at_the_current_step():
  clock = _Clock()
  planner = _Scripted(clock, 3.0)
  agent = RealTimeAgent(planner, period=_PERIOD, low=_LOW, high=_HIGH, clock=clock)
  applied = _drive(agent, 12)
  # Plan n is made from step 3n's state and published at 3(n + 1): steps 3 to 5 apply plan 0
  # at 3, 4 and 5 steps from its state, steps 6 to 8 plan 1 likewise; none is held.
  np.testing.assert_array_equal(applied, [0, 0, 0, 3, 4, 5, 13, 14, 15, 23, 24, 25])
  assert planner.made_from == [0.0, 3.0, 6.0, 9.0]
  assert planner.advanced == [3, 3, 3]  # Each warm start moved on by the steps between.
  assert agent.record.ages == [3, 4, 5] * 3
  assert agent.record.no_plan_steps == 3
  assert agent.record.plan_s == pytest.approx([3 * _PERIOD] * 4)


def test_a_planner_faster_than_the_period_replans_from_the_same_state():
  clock = _Clock()
  planner = _Scripted(clock, 0.25)
  agent = RealTimeAgent(planner, period=_PERIOD, low=_LOW, high=_HIGH, clock=clock)
  applied = _drive(agent, 4)
  # Four plans a period; step k applies the one published at k Ts, made at (k - 1/4) Ts
  # from step k - 1's state: one step after it.
  assert planner.made_from[:5] == [0.0, 0.0, 0.0, 0.0, 1.0]
  assert planner.advanced[:4] == [0, 0, 0, 1]
  np.testing.assert_array_equal(applied, [0, 31, 71, 111])
  assert agent.record.ages == [1, 1, 1]


class _Catching:
  """Holds the plant at the steps whose state's x[0] is in `at`, with control -1; each check
  takes `periods` periods on the clock."""

  def __init__(self, clock: _Clock, at: set[int], periods: float):
    self.clock, self.at, self.periods = clock, at, periods

  def captures(self, x):
    self.clock.now += self.periods * _PERIOD
    return int(x[0]) in self.at

  def action(self, x):
    return np.array([-1.0])


def test_a_catch_acts_where_it_captures_and_its_checks_push_the_planner_back():
  clock = _Clock()
  planner = _Scripted(clock, 3.0)
  agent = RealTimeAgent(
    planner, period=_PERIOD, low=_LOW, high=_HIGH, clock=clock, catch=_Catching(clock, {4, 5}, 0.5)
  )
  applied = _drive(agent, 9)
  # Plan 0 is published at step 3 as before; the six checks until then, half a period
  # each, move the planner's next start from step 3 to step 6. Steps 4 and 5 apply the
  # catch's control, the others plan 0 at its age.
  np.testing.assert_array_equal(applied, [0, 0, 0, 3, -1, -1, 6, 7, 8])
  assert planner.made_from == [0.0, 6.0]
  assert agent.record.ages == [3, 6, 7, 8]
  assert agent.record.caught_steps == 2 and agent.record.no_plan_steps == 3
  assert agent.record.catch_s == pytest.approx([0.5 * _PERIOD] * 9)


def test_a_plan_applies_its_feedback_and_holds_its_last_control_past_the_horizon():
  plan = planning.Plan(
    np.array([[0.1], [0.2]]),
    np.array([-1.0]),
    np.array([1.0]),
    states=np.zeros((3, 2)),
    gains=np.array([[[2.0, 0.0]], [[0.0, -1.0]]]),
  )
  assert plan.action(0, np.array([0.3, 9.0]))[0] == pytest.approx(0.7)
  assert plan.action(1, np.array([0.0, 0.5]))[0] == pytest.approx(-0.3)
  assert plan.action(5, np.array([0.0, 5.0]))[0] == -1.0  # Clipped to the bound.
  with pytest.raises(ValidationError, match="steps"):
    plan.action(-1, np.zeros(2))


def test_a_clock_that_does_not_advance_is_refused():
  clock = _Clock()
  agent = RealTimeAgent(_Scripted(clock, 0.0), period=_PERIOD, low=_LOW, high=_HIGH, clock=clock)
  with pytest.raises(ValidationError, match="clock must advance"):
    agent(np.zeros(2))
  with pytest.raises(ValidationError, match="period"):
    RealTimeAgent(_Scripted(clock, 1.0), period=0.0, low=_LOW, high=_HIGH)


class _TickingClock:
  """Each reading a fixed step later: every plan then takes that step."""

  def __init__(self, step: float):
    self.now, self.step = 0.0, step

  def __call__(self) -> float:
    self.now += self.step
    return self.now


def _scored(problem, clock_step):
  planner = SamplingMPC(mpc.Settings(samples=4, horizon_s=0.2), goal=problem.goal)
  checked = Checked(planner, "mpc", own=True)
  row, first = scoring.score_controller(
    checked,
    problem,
    episodes=1,
    seed=100,
    real_time="agent",
    clock=_TickingClock(clock_step),
  )
  checked.controller.close()
  return row, first


def test_the_agent_scores_a_planner_entry_and_the_same_clock_gives_the_same_actions():
  problem = problems.get("pendulum", "swingup")
  period = problem.environment().control_timestep()
  row, first = _scored(problem, 3 * period)  # A plan takes three periods.
  again, first_again = _scored(problem, 3 * period)
  np.testing.assert_array_equal(first.actions, first_again.actions)
  assert row["returns"] == again["returns"]
  rt = row["real_time"]
  assert rt["mode"] == "agent" and rt["factor"] == pytest.approx(1 / 3)
  assert rt["no_plan_steps"] == 3 and rt["plans"] == -(-len(first.actions) // 3)
  # Ages 3, 4 and 5 periods, in turn.
  assert rt["plan_age_ms_median"] == pytest.approx(4 * period * 1e3)
  assert rt["plan_age_ms_p99"] == pytest.approx(5 * period * 1e3)
  assert row["control_steps"] == len(first.actions)


def test_the_agent_refuses_an_entry_without_a_planner():
  problem = problems.get("pendulum", "swingup")

  class Still:
    def prepare(self, env):
      return None

    def reset(self):
      pass

    def __call__(self, x):
      return np.zeros(1)

  with pytest.raises(ValidationError, match="real_time 'agent' runs a planner entry"):
    scoring.score_controller(
      Checked(Still(), "still", own=False), problem, episodes=1, seed=100, real_time="agent"
    )
  with pytest.raises(ValidationError, match="real_time must be"):
    scoring.real_time_mode("sometimes")
