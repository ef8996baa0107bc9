"""Fuzzy Q-iteration's value as the planners' terminal cost, against slow obvious twins."""

import numpy as np
import pytest

from fqi_mujoco import controllers, problems
from fqi_mujoco.algorithm.planners import planning
from fqi_mujoco.algorithm.planners.terminal_value import FuzzyValue
from fqi_mujoco.algorithm.policy import GreedyPolicy
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import solving


def _twin_value(partition, theta, x):
  """V(x) one state at a time: the dense membership vector phi(x) over all N sets, then
  max_u phi(x) . theta[:, u]."""
  m = partition.memberships(x[None])
  phi = np.zeros(partition.n_sets)
  np.add.at(phi, m.indices[0], m.degrees[0])
  return float((phi @ theta).max())


def test_the_batch_value_equals_the_policys_interpolation_state_by_state():
  arm = problems.named("two_link_arm/stabilize")
  solution, _ = solving.fixed_point(arm)
  value = FuzzyValue(solution.partition, solution.theta)
  rng = np.random.default_rng(0)
  # States inside and past the bounds (the velocities' memberships saturate there).
  states = rng.uniform(-1, 1, size=(200, 4)) * np.array([np.pi, np.pi, 12.0, 12.0])
  batch = value(states)
  greedy = GreedyPolicy(solution.partition, solution.theta, solution.actions)
  np.testing.assert_array_equal(batch, greedy.q_values(states).max(axis=1))
  for x, v in zip(states, batch):
    assert v == pytest.approx(_twin_value(solution.partition, solution.theta, x), rel=1e-12)


def test_a_terminal_cost_adds_to_each_plans_running_cost_at_its_last_state():
  rng = np.random.default_rng(1)
  x, controls, after = rng.normal(size=3), rng.normal(size=(5, 4, 1)), rng.normal(size=(5, 4, 3))

  def cost(before, u, reached):
    return (reached**2).sum(axis=1) + (u**2).sum(axis=1)

  def terminal(states):
    return -states[:, 0]

  plain = planning.plan_costs(cost, x, controls, after)
  with_end = planning.plan_costs(cost, x, controls, after, terminal)
  np.testing.assert_array_equal(with_end, plain + -after[:, -1, 0])


def test_mpc_with_the_terminal_value_prepares_on_the_problems_fixed_point():
  arm = problems.named("two_link_arm/stabilize")
  solution, _ = solving.fixed_point(arm)
  made = controllers.entry("mpc[terminal='fqi',terminal_weight=0.5,samples=4]").make(arm)
  prepared = made.prepare(arm.environment())
  assert prepared.settings["terminal"] == "fqi" and prepared.settings["terminal_weight"] == 0.5
  assert prepared.settings["terminal_sets"] == arm.n_sets
  # Solved once per process: this preparation found it solved, and reports what it cost.
  assert prepared.offline_transitions == solution.offline_transitions
  assert prepared.earlier_offline_s == solution.offline_s > 0
  planner = made.controller.planner
  ends = np.zeros((3, 4))
  np.testing.assert_array_equal(
    planner.terminal(ends), -0.5 * FuzzyValue(solution.partition, solution.theta)(ends)
  )
  made.controller.close()


def test_terminal_fqi_takes_the_value_of_another_grid_and_discount():
  arm = problems.named("two_link_arm/stabilize")
  made = controllers.entry(
    "mpc[terminal=fqi,terminal_fqi={'sizes':(5,5,3,3),'gamma':0.9},samples=4]"
  ).make(arm)
  prepared = made.prepare(arm.environment())
  assert prepared.settings["terminal_sets"] == 5 * 5 * 3 * 3
  assert prepared.settings["terminal_fqi"] == {"sizes": [5, 5, 3, 3], "gamma": 0.9}
  # The fixed point of the problem with those settings, as the `fqi` entry solves it.
  solution, _ = solving.fixed_point(arm.with_overrides(sizes=(5, 5, 3, 3), gamma=0.9))
  assert prepared.offline_transitions == solution.offline_transitions
  ends = np.random.default_rng(2).normal(size=(6, 4))
  np.testing.assert_array_equal(
    made.controller.planner.terminal(ends), -FuzzyValue(solution.partition, solution.theta)(ends)
  )
  made.controller.close()


@pytest.mark.parametrize(
  "name, message",
  [
    ("mpc[terminal_fqi={'gamma':0.9}]", "terminal_fqi is given, but terminal is 'none', not"),
    ("mpc[terminal=fqi,terminal_fqi=0.9]", "terminal_fqi must be a dict of fqi's settings, got"),
    (
      "mpc[terminal=fqi,terminal_fqi={'grid':3}]",
      "terminal_fqi takes no setting 'grid'; its settings: ['sizes'",
    ),
    ("cem[terminal=fqi,terminal_fqi={'sizes':(3,3)}]", "terminal_fqi: sizes of two_link_arm"),
    ("ilqg[terminal='fqi']", "ilqg takes no terminal value: its backward pass needs"),
    ("mpc[terminal='lqr']", "terminal must be one of ['none', 'fqi'], got 'lqr'"),
    ("cem[terminal='fqi',terminal_weight=-1]", "terminal_weight must be a number >= 0, got -1"),
  ],
)
def test_a_bad_terminal_is_refused_naming_it(name, message):
  arm = problems.named("two_link_arm/stabilize")
  with pytest.raises(ValidationError, match=message.replace("[", r"\[")):
    controllers.entry(name).make(arm)
