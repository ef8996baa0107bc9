"""theta* as the fixed point itself, and the distances of Fig. 4 measured against it."""

import numpy as np
import pytest

from fqi_mujoco.algorithm import fixed_point, q_iteration
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.studies import convergence, reproduce
from support import reference
from support.problems import paper_model, small_model

_GAMMA = 0.98


@pytest.fixture(scope="module")
def paper_star():
  return fixed_point.fixed_point(paper_model(), gamma=_GAMMA)


def test_certified_residual_and_independent_of_the_start(paper_star):
  model = paper_model()
  assert paper_star.residual <= 1e-9
  assert paper_star.residual == fixed_point.bellman_residual(model, paper_star.theta, gamma=_GAMMA)
  # From a five-sweep iterate (what --max-iterations 5 leaves) it reaches the same point.
  five = q_iteration.serial_q_iteration(model, gamma=_GAMMA, max_iterations=5)
  assert not five.converged
  again = fixed_point.fixed_point(model, gamma=_GAMMA, theta0=five.theta)
  bound = (paper_star.residual + again.residual) / (1 - _GAMMA)
  assert np.abs(again.theta - paper_star.theta).max() <= bound


def test_solver_results_lie_within_their_bound_of_theta_star(paper_star):
  model = paper_model()
  eps = 1e-6
  for algorithm in ("serial", "parallel"):
    result = q_iteration.q_iteration(model, algorithm=algorithm, gamma=_GAMMA, eps=eps)
    distance = np.abs(result.theta - paper_star.theta).max()
    assert 0 < distance <= _GAMMA * eps / (1 - _GAMMA) + paper_star.distance_bound


def test_iterations_to_fig4_tolerance_are_the_papers(paper_star):
  # Fig. 4: serial within the tolerance in under 200 iterations, parallel in about 300.
  model = paper_model()
  counts = {}
  for algorithm in ("serial", "parallel"):
    recorder = reference.DistanceRecorder(paper_star.theta)
    q_iteration.q_iteration(
      model, algorithm=algorithm, gamma=_GAMMA, eps=q_iteration.DEFAULT_EPS, callback=recorder
    )
    counts[algorithm] = reproduce.iterations_to_tolerance(np.array(recorder.distances), 1e-5)
  assert counts["serial"] < 200
  assert 250 <= counts["parallel"] <= 350
  assert counts["serial"] < counts["parallel"]


def test_default_eps_guarantees_fig4_tolerance(paper_star):
  # Both solvers stopped by the default eps end within gamma eps / (1 - gamma) of theta*,
  # measured, and so inside Fig. 4's 1e-5.
  model = paper_model()
  bound = _GAMMA * q_iteration.DEFAULT_EPS / (1 - _GAMMA) + paper_star.residual / (1 - _GAMMA)
  for algorithm in ("serial", "parallel"):
    result = q_iteration.q_iteration(model, algorithm=algorithm, gamma=_GAMMA)
    assert result.converged and result.eps == q_iteration.DEFAULT_EPS
    distance = np.abs(result.theta - paper_star.theta).max()
    assert distance <= bound < 1e-5, (algorithm, distance)


def test_step_recorder_distances_to_one_millionth(paper_star):
  # StepRecorder promises 1e-6 relative accuracy from float32 steps; check it against
  # exact float64 iterates (float16 steps would miss by orders of magnitude).
  model = small_model()
  star = fixed_point.fixed_point(model, gamma=_GAMMA)
  iterates = []
  steps = convergence.StepRecorder(np.zeros((model.n_sets, model.n_actions)))

  def record(l, theta):
    steps(l, theta)
    iterates.append(theta.copy())

  q_iteration.serial_q_iteration(model, gamma=_GAMMA, eps=1e-7, callback=record)
  exact = np.array([np.abs(t - star.theta).max() for t in iterates])
  recorded = steps.distances_to(star.theta)
  np.testing.assert_allclose(recorded, exact, rtol=1e-6, atol=1e-12)


def test_iterations_to_tolerance_is_the_first_crossing():
  d = np.array([1.0, 1e-3, 2e-5, 9e-6, 1e-6])
  assert reproduce.iterations_to_tolerance(d, 1e-5) == 4
  assert reproduce.iterations_to_tolerance(d, 1e-9) is None


@pytest.mark.parametrize(
  "kwargs, match",
  [
    (dict(gamma=1.0), "gamma"),
    (dict(gamma=0.9, residual_tol=0.0), "residual_tol"),
    (dict(gamma=0.9, theta0=np.zeros((2, 2))), "theta0"),
  ],
)
def test_bad_arguments(kwargs, match):
  with pytest.raises(ValidationError, match=match):
    fixed_point.fixed_point(small_model(), **kwargs)


def test_unreached_residual_is_an_error_not_a_result():
  with pytest.raises(fixed_point.FixedPointError, match="max_sweeps 3"):
    fixed_point.fixed_point(small_model(), gamma=_GAMMA, max_sweeps=3)
