"""The planners against their rules and their slow twins: roll-outs and splines, predictive
sampling's argmin and MPPI's average, the cross-entropy method's elite mean, iLQG's
derivatives against per-state differences and its backward pass against the DARE, and
each planner's physics steps against its budget."""

import numpy as np
import pytest
from scipy import linalg

from fqi_mujoco import problems, tasks
from fqi_mujoco.algorithm import durations, lqr
from fqi_mujoco.algorithm.planners import control_spline, finite_differences, ilqg
from fqi_mujoco.algorithm.planners.cross_entropy import CrossEntropyPlanner, CrossEntropySettings
from fqi_mujoco.algorithm.planners.predictive_sampling import PredictiveSampler, SamplingSettings
from fqi_mujoco.algorithm.planners.rollouts import Rollouts
from fqi_mujoco.controllers import cem, mpc
from fqi_mujoco.controllers import ilqg as ilqg_entry
from fqi_mujoco.controllers.cem import CrossEntropyMPC
from fqi_mujoco.controllers.ilqg import ILQGMPC
from fqi_mujoco.controllers.interface import own_model
from fqi_mujoco.controllers.mpc import SamplingMPC
from fqi_mujoco.controllers.planner_entry import goal_cost
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import goals

_X = np.array([0.4, -0.3, 0.2, 0.0])


def _arm():
  env = tasks.load("two_link_arm", "stabilize")
  model, data = own_model(env)
  spec = env.action_spec()
  return env, model, data, spec, durations.n_substeps(env)


def _cost():
  return goal_cost(goals.ARM)


def _twin_cost(model, data, n, x, plan):
  """The slow twin of a plan's cost: stepped one control period at a time on one MjData."""
  goal, total = goals.ARM, 0.0
  for u in plan:
    x = lqr.period_step(model, data, x, u, n)
    total += float(goal.planning_cost(x[None], u[None])[0])
  return total


def test_rollouts_equal_stepping_one_mjdata_and_count_their_physics_steps():
  _, model, data, spec, n = _arm()
  rollouts = Rollouts(model, n_substeps=n, threads=2)
  controls = np.random.default_rng(0).uniform(spec.minimum, spec.maximum, (3, 4, 2))
  after = rollouts.run(_X, controls)
  for k in range(3):
    x = _X
    for t in range(4):
      x = lqr.period_step(model, data, x, controls[k, t], n)
      np.testing.assert_allclose(after[k, t], x, rtol=0, atol=1e-12)
  assert rollouts.physics_steps == 3 * 4 * n


def test_splines_pass_through_their_knots():
  knots = np.random.default_rng(1).normal(size=(2, 4, 3))  # K = 2, 4 knots, nu = 3.
  at = control_spline.knot_steps(10, 4)  # 0, 3, 6, 9.
  for order in control_spline.ORDERS:
    values = control_spline.interpolate(knots, 10, order)
    assert values.shape == (2, 10, 3)
    np.testing.assert_allclose(values[:, at.astype(int)], knots, atol=1e-12)
  linear = control_spline.interpolate(knots, 10, "linear")
  np.testing.assert_allclose(linear[:, 1], (2 * knots[:, 0] + knots[:, 1]) / 3)
  zero = control_spline.interpolate(knots, 10, "zero")
  np.testing.assert_array_equal(zero[:, 2], knots[:, 0])  # Held until the next knot.
  with pytest.raises(ValidationError, match="spline must be one of"):
    control_spline.interpolate(knots, 10, "quintic")
  plan = np.arange(5.0)[:, None]
  np.testing.assert_array_equal(control_spline.shifted(plan)[:, 0], [1, 2, 3, 4, 4])


def _sampler(seed=0, **kw):
  _, model, _, spec, n = _arm()
  settings = SamplingSettings(**{**dict(samples=8, noise=0.05, knots=3, seed=seed), **kw})
  return PredictiveSampler(
    model, _cost(), spec.minimum, spec.maximum, n_substeps=n, horizon=6, settings=settings
  )


def test_predictive_sampling_applies_the_argmin_and_keeps_the_whole_plan():
  planner, twin = _sampler(), _sampler()
  candidates = twin.candidates()  # The same seed draws the same candidates.
  costs = twin.costs(_X, candidates)
  assert candidates.shape == (8, 6, 2) and np.array_equal(candidates[0], np.zeros((6, 2)))
  best = int(np.argmin(costs))
  np.testing.assert_allclose(planner.plan(_X), candidates[best, 0])
  # The whole plan moved one step on, its last step held.
  np.testing.assert_allclose(planner.nominal[:5], candidates[best, 1:])
  np.testing.assert_allclose(planner.nominal[5], candidates[best, 5])
  _, model, data, _, n = _arm()
  for k in (0, best):  # Each candidate's cost is its own roll-out's, stepped one by one.
    assert costs[k] == pytest.approx(_twin_cost(model, data, n, _X, candidates[k]), rel=1e-12)


def test_mppi_averages_the_candidates_by_their_weights():
  planner, twin = _sampler(temperature=0.5), _sampler()
  candidates = twin.candidates()
  costs = twin.costs(_X, candidates)
  weights = np.exp(-(costs - costs.min()) / (0.5 * (costs.max() - costs.min())))
  expected = (weights[:, None, None] * candidates).sum(axis=0) / weights.sum()
  np.testing.assert_allclose(planner.plan(_X), expected[0], rtol=1e-12)


def test_predictive_sampling_is_reproducible_from_its_seed():
  one, two, other = _sampler(3), _sampler(3), _sampler(4)
  plans = [[p.plan(_X) for _ in range(3)] for p in (one, two, other)]
  np.testing.assert_array_equal(plans[0], plans[1])
  assert not np.array_equal(plans[0], plans[2])
  one.reset()
  np.testing.assert_array_equal([one.plan(_X) for _ in range(3)], plans[0])


def _cem(seed=0):
  _, model, _, spec, n = _arm()
  return CrossEntropyPlanner(
    model,
    _cost(),
    spec.minimum,
    spec.maximum,
    n_substeps=n,
    horizon=6,
    settings=CrossEntropySettings(
      samples=10, noise=0.3, min_noise=0.05, elite_fraction=0.3, knots=3, seed=seed
    ),
  )


def test_the_cross_entropy_method_applies_its_elites_mean():
  planner, twin = _cem(), _cem()
  candidates, costs, elites = twin.iterate(_X)
  assert len(elites) == 3 and set(elites) == set(np.argsort(costs)[:3])
  np.testing.assert_allclose(planner.plan(_X), candidates[elites].mean(axis=0)[0], rtol=1e-12)
  # The deviation is the elites' knot deviation, floored at 0.05 of the range.
  floor = 0.05 * (planner.high - planner.low)
  assert planner.deviation.shape == (3, 2) and np.all(planner.deviation >= floor - 1e-12)


def test_the_cross_entropy_method_is_reproducible_from_its_seed():
  one, two = _cem(7), _cem(7)
  np.testing.assert_array_equal([one.plan(_X) for _ in range(3)], [two.plan(_X) for _ in range(3)])


def test_transition_jacobians_equal_per_state_central_differences():
  _, model, _, spec, n = _arm()
  rollouts = Rollouts(model, n_substeps=n)
  rng = np.random.default_rng(2)
  states = rng.uniform(-0.5, 0.5, (3, 4))
  controls = rng.uniform(spec.minimum, spec.maximum, (3, 2)) * 0.5
  a, b = finite_differences.transition_jacobians(rollouts, states, controls)
  assert rollouts.physics_steps == 3 * 2 * (4 + 2) * n
  for t in range(3):
    a_ref, b_ref = lqr.linearize(model, states[t], controls[t], n_substeps=n)
    np.testing.assert_allclose(a[t], a_ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b[t], b_ref, rtol=1e-9, atol=1e-9)


def test_cost_derivatives_of_a_quadratic_are_its_weights():
  q, r, n = np.diag([1.0, 2.0, 3.0]), np.array([[0.5]]), np.array([[0.3, 0.0, -0.2]])

  def cost(x, u):
    return (
      np.einsum("ni,ij,nj->n", x, q, x)
      + np.einsum("ni,ij,nj->n", u, r, u)
      + 2 * np.einsum("ni,ij,nj->n", u, n, x)
    )

  x, u = np.random.default_rng(3).normal(size=(4, 3)), np.random.default_rng(4).normal(size=(4, 1))
  lx, lu, lxx, luu, lux = finite_differences.cost_derivatives(cost, x, u)
  np.testing.assert_allclose(lx, 2 * x @ q + 2 * u @ n, atol=1e-7)
  np.testing.assert_allclose(lu, 2 * u @ r + 2 * x @ n.T, atol=1e-7)
  np.testing.assert_allclose(lxx, np.broadcast_to(2 * q, (4, 3, 3)), atol=1e-6)
  np.testing.assert_allclose(luu, np.broadcast_to(2 * r, (4, 1, 1)), atol=1e-6)
  np.testing.assert_allclose(lux, np.broadcast_to(2 * n, (4, 1, 3)), atol=1e-6)


def test_the_backward_pass_of_a_linear_quadratic_problem_is_the_dare_gain():
  rng = np.random.default_rng(5)
  a = np.eye(3) + 0.1 * rng.normal(size=(3, 3))
  b = rng.normal(size=(3, 2)) * 0.2
  q, r = np.diag([1.0, 0.5, 2.0]), np.diag([0.1, 0.3])
  h = 400  # Long enough for the first gain to reach the stationary one.
  lxx, luu = np.broadcast_to(2 * q, (h, 3, 3)), np.broadcast_to(2 * r, (h, 2, 2))
  gains = ilqg.backward_pass(
    np.broadcast_to(a, (h, 3, 3)),
    np.broadcast_to(b, (h, 3, 2)),
    np.zeros((h, 3)),
    np.zeros((h, 2)),
    lxx,
    luu,
    np.zeros((h, 2, 3)),
    np.zeros(3),
    2 * q,
  )
  assert gains is not None
  k_open, k_gain = gains
  p = linalg.solve_discrete_are(a, b, q, r)
  dare = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
  np.testing.assert_allclose(k_gain[0], -dare, rtol=1e-8, atol=1e-10)
  np.testing.assert_allclose(k_open, 0.0, atol=1e-12)


def test_the_convex_part_drops_only_negative_curvature():
  lxx = np.array([[[2.0, 0.0], [0.0, -1.0]]])
  luu, lux = np.array([[[1.0]]]), np.zeros((1, 1, 2))
  xx, uu, ux = ilqg.convex_part(lxx, luu, lux)
  np.testing.assert_allclose(xx[0], np.diag([2.0, 0.0]), atol=1e-12)
  np.testing.assert_allclose(uu, luu) and np.testing.assert_allclose(ux, lux, atol=1e-12)


def _ilqg(**kw):
  _, model, _, spec, n = _arm()
  settings = ilqg.ILQGSettings(**kw)
  return ilqg.ILQG(
    model, _cost(), spec.minimum, spec.maximum, n_substeps=n, horizon=8, settings=settings
  )


def test_ilqg_takes_the_cheapest_line_searched_step_that_improves():
  planner = _ilqg()
  planner.states = planner.nominal(_X)
  before = planner.total_costs(planner.states[None], planner.controls[None])[0]
  twin = _ilqg()
  twin.states = twin.nominal(_X)
  assert planner.iterate(_X)
  after = planner.total_costs(planner.states[None], planner.controls[None])[0]
  assert after < before
  # The twin's own line search, every alpha, gives no cheaper step.
  xs, us = twin.states[:-1], twin.controls
  a, b = finite_differences.transition_jacobians(twin.rollouts, xs, us)
  lx, lu, lxx, luu, lux = finite_differences.cost_derivatives(twin.state_cost, xs, us)
  lxx, luu, lux = ilqg.convex_part(lxx, luu, lux)
  zero = np.zeros((1, 2))
  fx, _, fxx, fuu, fux = finite_differences.cost_derivatives(
    twin.state_cost, twin.states[-1:], zero
  )
  mu, gains = ilqg.MU_MIN, None
  while gains is None:  # The planner's rule: the smallest mu, raised until Q_uu is definite.
    gains = ilqg.backward_pass(
      a, b, lx, lu, lxx, luu, lux, fx[0], ilqg.convex_part(fxx, fuu, fux)[0][0], mu=mu
    )
    mu *= ilqg.MU_FACTOR
  twin.gains = gains[1]
  states, controls = twin.forward(_X, gains[0])
  costs = twin.total_costs(states, controls)
  assert after == pytest.approx(costs.min(), rel=1e-12)
  # Its plan's trajectory is its controls' own roll-out, re-simulated step by step.
  _, model, data, _, n = _arm()
  x = _X
  for t, u in enumerate(planner.controls):
    x = lqr.period_step(model, data, x, u, n)
    np.testing.assert_allclose(planner.states[t + 1], x, atol=1e-12)


def test_ilqg_plans_the_same_from_the_same_state():
  one, two = _ilqg(), _ilqg()
  np.testing.assert_array_equal([one.plan(_X) for _ in range(3)], [two.plan(_X) for _ in range(3)])


def test_ilqg_applies_its_feedback_between_replans():
  planner = _ilqg(replan_every=3)
  planner.plan(_X)
  t1 = planner.states[1]
  nudged = t1 + np.array([0.01, 0.0, 0.0, 0.0])
  expected = np.clip(planner.controls[1] + planner.gains[1] @ (nudged - t1), -2, 2)
  np.testing.assert_allclose(planner.plan(nudged), expected)


@pytest.mark.parametrize(
  "make, budget",
  [
    (lambda p, b: SamplingMPC(mpc.Settings(horizon_s=0.5, budget=b), goal=p.goal), 5_000),
    (lambda p, b: CrossEntropyMPC(cem.Settings(horizon_s=0.5, budget=b), goal=p.goal), 5_000),
    (lambda p, b: ILQGMPC(ilqg_entry.Settings(horizon_s=0.5, budget=b), goal=p.goal), 60_000),
  ],
  ids=["mpc", "cem", "ilqg"],
)
def test_a_budget_is_the_physics_steps_a_planner_simulates(make, budget):
  arm = problems.get("two_link_arm", "stabilize")
  controller = make(arm, budget)
  env = arm.environment()
  prepared = controller.prepare(env)
  planner = controller._planner
  before = planner.rollouts.physics_steps
  controller(_X)
  used = planner.rollouts.physics_steps - before
  assert prepared.online_steps_per_control_step == planner.physics_steps_per_plan
  if isinstance(controller, ILQGMPC):  # Its iterations stop early where the plan converged.
    assert used <= planner.physics_steps_per_plan <= budget
    assert budget - planner.physics_steps_per_plan < planner.physics_steps_per_plan
  else:  # Roll-outs of 10 x 5 physics steps divide 5,000: exactly the budget.
    assert used == planner.physics_steps_per_plan == budget


def test_a_budget_below_two_rollouts_is_refused_with_what_it_needs():
  arm = problems.get("two_link_arm", "stabilize")
  with pytest.raises(ValidationError, match="budget 60 holds 1 roll-outs of 50 physics"):
    SamplingMPC(mpc.Settings(horizon_s=0.5, budget=60), goal=arm.goal).prepare(arm.environment())
  with pytest.raises(ValidationError, match="below one iLQG iteration"):
    ILQGMPC(ilqg_entry.Settings(horizon_s=0.5, budget=600), goal=arm.goal).prepare(
      arm.environment()
    )


def test_the_lqr_cost_is_the_tuned_lqrs_quadratic_and_acrobots_is_its_reward():
  from fqi_mujoco.controllers.planner_entry import lqr_cost
  from fqi_mujoco.problems import suite_rewards

  goal = goals.ARM
  x, u = np.array([[0.5, -3.5, 0.2, 0.1]]), np.array([[0.3, -0.1]])
  wrapped = np.array([0.5, -3.5 + 2 * np.pi, 0.2, 0.1])
  expected = (10 * np.array(goal.q) * wrapped**2).sum() + (0.1 * np.array(goal.r) * u[0] ** 2).sum()
  assert lqr_cost(goal)(x, u, x)[0] == pytest.approx(expected, rel=1e-12)
  acrobot = problems.get("acrobot", "swingup")
  env = acrobot.environment()
  reward = suite_rewards.acrobot(env)
  states = np.random.default_rng(6).uniform(-4, 4, (200, 4))
  controls = np.zeros((200, 1))
  np.testing.assert_allclose(
    goals.ACROBOT.planning_cost(states, controls),
    -reward(states, controls, states),
    atol=1e-12,
  )
