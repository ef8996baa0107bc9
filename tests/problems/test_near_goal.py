"""A problem started near its goal: its starts, its runs' length and scale, its refusals,
and a real run that starts where it says."""

import numpy as np
import pytest

from fqi_mujoco import problems
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.scoring import score as scoring


def test_each_angle_is_moved_both_ways_for_each_offset_in_order():
  acrobot = problems.named("acrobot/swingup")
  starts = problems.near_goal_starts(acrobot, [0.05, 0.1])
  assert starts.tolist() == [
    [-0.05, 0.0, 0.0, 0.0],
    [0.05, 0.0, 0.0, 0.0],
    [0.0, -0.05, 0.0, 0.0],
    [0.0, 0.05, 0.0, 0.0],
    [-0.1, 0.0, 0.0, 0.0],
    [0.1, 0.0, 0.0, 0.0],
    [0.0, -0.1, 0.0, 0.0],
    [0.0, 0.1, 0.0, 0.0],
  ]
  # Cartpole's goal has one angle, the pole's (its cart's position is not moved).
  cartpole = problems.named("cartpole/swingup")
  assert problems.near_goal_starts(cartpole, [0.2]).tolist() == [
    [0.0, -0.2, 0.0, 0.0],
    [0.0, 0.2, 0.0, 0.0],
  ]


def test_a_run_lasts_one_of_the_problems_own_and_is_scored_on_its_scale():
  acrobot = problems.named("acrobot/swingup")
  near = problems.near_goal(acrobot, [0.05])
  assert near.name == acrobot.name and near.sizes == acrobot.sizes
  assert near.protocol.fixed and len(near.protocol.starts) == 4
  # The suite's acrobot runs 10 s at 100 Hz, scored by the undiscounted sum of rewards.
  assert near.protocol.seconds == pytest.approx(10.0) and near.protocol.gamma == 1.0
  env = near.environment()
  assert near.steps_per_run(env) == acrobot.steps_per_run(acrobot.environment()) == 1000
  # The arm keeps its own protocol's duration and discount.
  arm = problems.named("two_link_arm/stabilize")
  near_arm = problems.near_goal(arm, [0.1])
  assert (near_arm.protocol.seconds, near_arm.protocol.gamma) == (
    arm.protocol.seconds,
    arm.protocol.gamma,
  )
  # A result is keyed on the starts: the problem's settings hold them.
  assert near.settings()["protocol"]["starts"][0] == [-0.05, 0.0, 0.0, 0.0]
  assert near.settings() != acrobot.settings()


@pytest.mark.parametrize(
  "offsets, needle",
  [
    ([], "non-empty list"),
    ("0.1", "non-empty list"),
    ([0.0], "> 0 and <= 3.14159, got 0.0"),
    ([-0.1], "> 0 and <= 3.14159, got -0.1"),
    ([3.2], "> 0 and <= 3.14159, got 3.2"),
    ([float("nan")], "got nan"),
    ([0.1, 0.1], "once each"),
    ([True], "got True"),
  ],
)
def test_bad_offsets_are_refused_by_name(offsets, needle):
  with pytest.raises(ValidationError, match="offsets") as raised:
    problems.near_goal(problems.named("acrobot/swingup"), offsets)
  assert needle in str(raised.value)


def test_a_problem_without_a_goal_angle_is_refused():
  with pytest.raises(ValidationError, match="point_mass/easy has no goal with an angle"):
    problems.near_goal(problems.named("point_mass/easy"), [0.1])


def test_the_runs_start_where_the_starts_say_and_lqr_holds_the_cartpole_from_there():
  # LQR, linearised about the upright, holds the pole from 0.01 rad off it: the runs are
  # the task's (1000 steps, the smooth reward near 1 a step upright), from the stated
  # states. (On acrobot, whose torque is +-1, LQR saturates from there and falls.)
  near = problems.near_goal(problems.named("cartpole/swingup"), [0.01])
  row, first = scoring.score("lqr", near, starts=2)
  assert [s["x0"] for s in row["starts"]] == [[0.0, -0.01, 0.0, 0.0], [0.0, 0.01, 0.0, 0.0]]
  np.testing.assert_array_equal(first.states[0], [0.0, -0.01, 0.0, 0.0])
  assert len(first.actions) == 1000
  assert min(row["returns"]) > 999.0


def test_starts_without_a_success_rule_count_no_successes():
  # Acrobot has no success rule: from fixed starts, no run succeeds or fails, so the row's
  # successes are None and its table's cell is empty; the arm's rule still counts.
  from fqi_mujoco.studies.benchmark import tables

  near = problems.near_goal(problems.named("acrobot/swingup"), [0.01])
  assert near.success is None
  row, _ = scoring.score("lqr", near, starts=1)
  assert row["successes"] is None and row["starts"][0]["success"] is None
  assert tables.success_cell({**row, "controller": "lqr", "problem": near.name}) == ""
  # A file written before this rule said 0 there: the cell is still empty.
  assert tables.success_cell({**row, "successes": 0}) == ""
  arm, _ = scoring.score("lqr", problems.named("two_link_arm/stabilize"), starts=2)
  assert tables.success_cell(arm) == f"{arm['successes']}/2"
