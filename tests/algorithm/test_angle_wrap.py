"""iLQG's cost derivatives on their own side of an angle's wrap (`finite_differences`)."""

import numpy as np
import pytest

import fqi_mujoco
from fqi_mujoco import problems
from fqi_mujoco.algorithm.angles import wrap_angle
from fqi_mujoco.algorithm.planners import finite_differences
from fqi_mujoco.algorithm.planners.finite_differences import AngleWrap
from fqi_mujoco.controllers import ilqg as ilqg_entry
from fqi_mujoco.controllers.ilqg import ILQGMPC
from fqi_mujoco.controllers.planner_entry import LQR_Q_SCALE, lqr_cost
from fqi_mujoco.problems import goals

_X0 = np.array([-np.pi, -np.pi, 0.0, 0.0])  # The paper's x0: both links folded back.


def _twin_inside_wrap(states, wrap, margin):
  """The slow twin: entry by entry, the same rule."""
  out = np.array(states, dtype=float)
  for n in range(len(out)):
    for i in wrap.angles:
      error = float(wrap_angle(out[n, i] - wrap.centre[i]))
      if error < -np.pi + margin:
        out[n, i] += (-np.pi + margin) - error
      elif error > np.pi - margin:
        out[n, i] += (np.pi - margin) - error
  return out


def test_inside_wrap_moves_only_errors_near_the_wrap_as_its_twin_does():
  wrap = AngleWrap((0, 2), np.array([0.5, 0.0, -1.0]))
  rng = np.random.default_rng(11)
  states = rng.uniform(-7, 7, (50, 3))
  # Errors at the wrap and just either side of it, on both angles, and one far inside.
  states[:4, 0] = 0.5 + np.array([-np.pi, np.pi - 1e-5, -np.pi + 1e-5, 3 * np.pi])
  states[4:6, 2] = -1.0 + np.array([np.pi, -np.pi - 2e-4])
  margin = 3e-4
  moved = finite_differences.inside_wrap(states, wrap, margin=margin)
  np.testing.assert_array_equal(moved, _twin_inside_wrap(states, wrap, margin))
  errors = wrap_angle(moved[:, [0, 2]] - wrap.centre[[0, 2]])
  assert (np.abs(errors) <= np.pi - margin + 1e-12).all()
  assert errors[0, 0] == pytest.approx(-np.pi + margin)  # -pi is on the negative side.
  near = (np.abs(wrap_angle(states[:, [0, 2]] - wrap.centre[[0, 2]])) > np.pi - margin).any(1)
  np.testing.assert_array_equal(moved[~near], states[~near])  # The rest, to the last bit.
  np.testing.assert_array_equal(moved[:, 1], states[:, 1])  # Not an angle.
  inside = states[~near]
  assert finite_differences.inside_wrap(inside, wrap, margin=margin) is inside


def test_the_cost_gradient_at_the_folded_back_arm_is_its_own_sides():
  goal = goals.ARM
  lqr = lqr_cost(goal)

  def cost(x, u):
    return lqr(x, u, x)

  x, u = _X0[None], np.zeros((1, 2))
  straddled = finite_differences.cost_derivatives(cost, x, u)[0]
  np.testing.assert_allclose(straddled[0, :2], 0.0, atol=1e-6)  # The two sides cancel.
  wrap = AngleWrap(goal.angles, np.asarray(goal.state))
  lx = finite_differences.cost_derivatives(cost, x, u, wrap=wrap)[0]
  at = -np.pi + 3 * finite_differences.COST_STEP  # Where it is taken, inside the wrap.
  q = LQR_Q_SCALE * np.asarray(goal.q)  # The tuned LQR's Q.
  np.testing.assert_allclose(lx[0, :2], 2 * q[:2] * at, rtol=1e-7)


def test_the_entry_differentiates_by_the_angles_its_cost_wraps():
  arm, pendulum = problems.get("two_link_arm", "stabilize"), problems.get("pendulum", "swingup")
  for cost, problem, wraps in [("lqr", arm, True), ("goal", arm, True), ("goal", pendulum, False)]:
    entry = ILQGMPC(ilqg_entry.Settings(horizon_s=0.5, cost=cost), goal=problem.goal)
    entry.prepare(problem.environment())
    assert (entry.planner.wrap is not None) == wraps, (cost, problem.name)
    if wraps:
      assert entry.planner.wrap.angles == problem.goal.angles
    entry.close()


def test_ilqg_leaves_the_folded_back_arm_and_holds_the_goal_box():
  arm = problems.get("two_link_arm", "stabilize")
  entry = ILQGMPC(ilqg_entry.Settings(horizon_s=0.5, cost="lqr"), goal=arm.goal)
  entry.prepare(arm.environment())
  assert np.abs(entry(_X0)).max() > 0.1  # Its first torques push the links round.
  entry.close()
  _, trajectory = fqi_mujoco.score("ilqg", arm, starts=1)  # From x0, the preset.
  assert trajectory.stays_in_goal
