"""The benchmark's entries: the contract, and LQR against the Riccati equation."""

import numpy as np
import pytest

from fqi_mujoco import controllers, problems, tasks
from fqi_mujoco.algorithm import durations, lqr
from fqi_mujoco.controllers.interface import Controller, model_name, own_model
from fqi_mujoco.controllers.lqr import LQR
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import goals
from fqi_mujoco.scoring import score as scoring
from fqi_mujoco.storage.results_dir import check_listed_files
from fqi_mujoco.studies.benchmark import study as benchmark


def _riccati_by_iteration(a, b, q, r, sweeps=20_000):
  """The slow twin: P_{k+1} = Q + A'P_k A - A'P_k B (R + B'P_k B)^-1 B'P_k A from P_0 = 0."""
  p = np.zeros_like(q)
  for _ in range(sweeps):
    gain = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
    p = q + a.T @ p @ a - a.T @ p @ b @ gain
  return p, np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


def test_lqr_gain_of_a_double_integrator_is_the_riccati_fixed_point():
  dt = 0.05
  a = np.array([[1.0, dt], [0.0, 1.0]])
  b = np.array([[dt**2 / 2], [dt]])
  q, r = np.diag([1.0, 0.1]), np.array([[0.01]])
  k, p = lqr.discrete_lqr_gain(a, b, q, r)
  p_ref, k_ref = _riccati_by_iteration(a, b, q, r)
  np.testing.assert_allclose(p, p_ref, rtol=1e-9)
  np.testing.assert_allclose(k, k_ref, rtol=1e-9)
  assert np.all(np.abs(np.linalg.eigvals(a - b @ k)) < 1)  # The closed loop is stable.


def test_lqr_gain_of_a_scalar_system_is_the_closed_form():
  # x+ = a x + b u: P solves b^2 P^2 + (r - a^2 r - q b^2) P - q r = 0 (the positive root).
  a, b, q, r = 1.2, 0.5, 2.0, 0.3
  c1, c0 = r - a**2 * r - q * b**2, -q * r
  p = (-c1 + np.sqrt(c1**2 - 4 * b**2 * c0)) / (2 * b**2)
  k, p_found = lqr.discrete_lqr_gain(
    np.array([[a]]), np.array([[b]]), np.array([[q]]), np.array([[r]])
  )
  assert p_found[0, 0] == pytest.approx(p, rel=1e-12)
  assert k[0, 0] == pytest.approx(a * b * p / (r + b**2 * p), rel=1e-12)


def test_linearisation_predicts_a_small_step_of_the_arm():
  env = tasks.load("two_link_arm", "stabilize")
  model, data = own_model(env)
  n = durations.n_substeps(env)
  a, b = lqr.linearize(model, np.zeros(4), np.zeros(2), n_substeps=n)
  dx, du = np.array([1e-4, -2e-4, 3e-4, 1e-4]), np.array([1e-3, -1e-3])
  after = lqr.period_step(model, data, dx, du, n)
  np.testing.assert_allclose(after, a @ dx + b @ du, atol=1e-9)


def test_a_goal_is_the_problems_and_its_absence_is_refused_by_name():
  # The goal travels on the registration; nothing looks it up by the MJCF model's name.
  assert problems.get("acrobot", "swingup").goal is goals.ACROBOT
  with pytest.raises(ValidationError, match="goal: LQR regulates to a goal"):
    LQR()
  bare = problems.ad_hoc("cartpole", "balance", sizes=(3, 3, 3, 3), velocity_bounds=1.0)
  with pytest.raises(ValidationError, match="goal: cost 'goal' ranks by a goal.*cartpole/balance"):
    controllers.entry("mpc[cost='goal']").make(bare)
  controllers.entry("mpc[cost='reward']").make(bare)  # The task's reward needs no goal.


def test_the_old_lookups_by_name_warn_and_still_answer():
  with pytest.warns(DeprecationWarning, match="Problem.goal"):
    assert goals.goal_of("cart-pole") is goals.CARTPOLE
  with pytest.warns(DeprecationWarning), pytest.raises(ValidationError, match="'cheetah'"):
    goals.goal_of("cheetah")
  with pytest.warns(DeprecationWarning, match="goals.GOALS is deprecated"):
    assert goals.GOALS["acrobot"] is goals.ACROBOT
  from fqi_mujoco.problems import suite_rewards

  env = problems.get("acrobot", "swingup").environment()
  with pytest.warns(DeprecationWarning, match="Problem.batch_rewards"):
    assert suite_rewards.batch_rewards("acrobot", "swingup", env) is not None


def test_lqr_entry_keeps_its_own_model():
  env = tasks.load("two_link_arm", "stabilize")
  controller = controllers.entry("lqr").make(problems.get("two_link_arm", "stabilize")).controller
  assert isinstance(controller, Controller)
  controller.prepare(env)
  before = controller(np.array([0.3, -0.2, 0.0, 0.0]))
  env.physics.model.body_mass[:] *= 3.0  # The plant changes; the controller must not see it.
  np.testing.assert_array_equal(controller(np.array([0.3, -0.2, 0.0, 0.0])), before)
  assert model_name(env.physics.model) == "two_link_arm"


@pytest.mark.slow  # Among the slowest of the fast loop's: the whole suite runs it.
def test_a_user_entry_from_a_module_path_is_scored_like_a_built_in(tmp_path):
  arm = problems.get("two_link_arm", "stabilize")
  payload = benchmark.run(
    tmp_path / "b",
    controllers=["lqr", "support.user_entry:make"],
    problems=[arm],
    starts=2,
    videos=False,
  )
  rows = {r["controller"]: r for r in payload["rows"]}
  assert set(rows) == {"lqr", "support.user_entry:make"}
  assert set(rows["lqr"]) == set(rows["support.user_entry:make"])
  user = rows["support.user_entry:make"]
  assert user["settings"] == {"kp": 3.0, "kd": 1.0} and len(user["starts"]) == 2
  # Its returns are the protocol's: x0 first, 10 s, the discounted box return.
  row, _ = scoring.score("support.user_entry:make", arm, episodes=1, seed=0, starts=2)
  assert row["returns"] == user["returns"]
  assert check_listed_files(tmp_path / "b", manifest="benchmark.json") == []


def test_unknown_entries_are_refused_before_any_work(tmp_path):
  arm = [problems.get("two_link_arm", "stabilize")]
  for name, match in (("sac2", "must be one of"), ("no.such.module:make", "cannot import")):
    with pytest.raises(ValidationError, match=match):
      benchmark.run(tmp_path / "b", controllers=[name], problems=arm, videos=False)
  assert not (tmp_path / "b").exists()


def test_iqm_and_its_interval():
  returns = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 100.0, -100.0])
  iqm, (low, high) = scoring.iqm_interval(returns)
  middle = np.sort(returns)[2:8]  # The middle 50%: 2 of 10 trimmed at each end (floor 25%).
  assert iqm == pytest.approx(middle.mean())
  assert low <= iqm <= high
  assert scoring.iqm_interval(np.full(5, 3.0)) == (3.0, (3.0, 3.0))
