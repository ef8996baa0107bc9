"""The real-time mode of the control loop, on a fake clock: a controller that overruns its
period leaves the previous action applied for the periods it overran."""

import numpy as np

from fqi_mujoco import problems
from fqi_mujoco.algorithm import closed_loop
from fqi_mujoco.algorithm.real_time import RealTime, periods_overrun


class _FakeClock:
  def __init__(self):
    self.now = 0.0

  def __call__(self) -> float:
    return self.now


def test_periods_overrun_counts_whole_missed_periods():
  assert [periods_overrun(t, 0.01) for t in (0.005, 0.01, 0.0100001, 0.02, 0.025, 0.031)] == [
    0,
    0,
    1,
    1,
    2,
    3,
  ]


def test_an_overrunning_controller_holds_its_previous_action():
  env = problems.get("cartpole", "balance").environment(random=0)
  period = env.control_timestep()
  clock = _FakeClock()
  calls = []

  def sleepy(_):
    k = len(calls)
    calls.append(k)
    # Call 2 "sleeps" 2.5 periods: it misses two, so its action comes after two held ones.
    clock.now += 2.5 * period if k == 2 else 0.5 * period
    return np.array([0.1 * (k + 1)])

  trajectory = closed_loop.run_steps(
    env, sleepy, time_step=env.reset(), steps=8, real_time=RealTime(clock)
  )
  applied = trajectory.actions[:, 0]
  np.testing.assert_allclose(applied, [0.1, 0.2, 0.2, 0.2, 0.3, 0.4, 0.5, 0.6])
  np.testing.assert_array_equal(trajectory.held, [0, 0, 1, 1, 0, 0, 0, 0])
  assert trajectory.held_steps == 2 and trajectory.missed_deadlines == 1
  assert len(calls) == 6  # The plant took 8 steps; the controller was asked 6 times.


def test_the_first_call_overrunning_holds_zero():
  env = problems.get("cartpole", "balance").environment(random=0)
  clock = _FakeClock()

  def slow(_):
    clock.now += 1.5 * env.control_timestep()
    return np.array([0.5])

  trajectory = closed_loop.run_steps(
    env, slow, time_step=env.reset(), steps=4, real_time=RealTime(clock)
  )
  np.testing.assert_allclose(trajectory.actions[:, 0], [0.0, 0.5, 0.5, 0.5])
  assert trajectory.missed_deadlines == 2


def test_without_real_time_nothing_is_held():
  env = problems.get("cartpole", "balance").environment(random=0)
  trajectory = closed_loop.run_steps(env, lambda _: np.array([0.3]), time_step=env.reset(), steps=3)
  assert trajectory.held is None and trajectory.held_steps == 0
