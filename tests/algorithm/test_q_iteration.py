"""Fuzzy Q-iteration against the theory: contraction, closed-form fixed point, Props. 1-3."""

import numpy as np
import pytest

from fqi_mujoco.algorithm import q_iteration, sweeps
from fqi_mujoco.algorithm.fuzzy_model import FuzzyModel
from fqi_mujoco.algorithm.partition import ProductPartition, TriangularPartition
from fqi_mujoco.algorithm.transitions import compress_memberships
from support import reference
from support.problems import paper_model, small_model

_GAMMA = 0.98


def _chain_model(n: int = 9, goal: int = 4) -> FuzzyModel:
  """A 1-D chain on cores 0..n-1 with actions left, stay, right, landing exactly on cores.

  Reward 0 for arriving at the goal, -1 otherwise. Q* is exactly representable (every next
  state is a core), so by Prop. 3 theta* = Q* at the cores, in closed form below.
  """
  partition = ProductPartition([TriangularPartition(np.arange(n, dtype=float), None, "x")])
  moves = np.array([-1, 0, 1])
  next_states = np.clip(np.arange(n)[:, None] + moves[None, :], 0, n - 1).reshape(-1, 1)
  m = partition.memberships(next_states.astype(float))
  indptr, indices, degrees = compress_memberships(m.indices, m.degrees)
  rewards = np.where(next_states.reshape(n, 3) == goal, 0.0, -1.0)
  return FuzzyModel(
    partition,
    moves[:, None].astype(float),
    rewards,
    next_states.astype(float),
    indptr,
    indices,
    degrees,
    1,
  )


def _chain_q_star(n: int = 9, goal: int = 4) -> np.ndarray:
  """Q* of the chain: from d >= 1 steps away, d - 1 rewards of -1 precede the 0 on arrival."""
  distance = np.abs(np.arange(n) - goal)
  v = np.where(distance > 0, -(1 - _GAMMA ** (distance - 1.0)) / (1 - _GAMMA), 0.0)
  q = np.empty((n, 3))
  for x in range(n):
    for a, move in enumerate((-1, 0, 1)):
      nxt = min(max(x + move, 0), n - 1)
      q[x, a] = (0.0 if nxt == goal else -1.0) + _GAMMA * v[nxt]
  return q


@pytest.mark.parametrize("algorithm", ["parallel", "serial"])
def test_closed_form_fixed_point_is_reached(algorithm):
  result = q_iteration.q_iteration(_chain_model(), algorithm=algorithm, gamma=_GAMMA, eps=1e-12)
  assert result.converged
  # ||theta_L - theta*|| <= gamma eps / (1 - gamma) once the change is <= eps.
  np.testing.assert_allclose(result.theta, _chain_q_star(), rtol=0, atol=1e-9)


def test_composite_mapping_is_a_gamma_contraction():
  model = paper_model()
  _, parallel_sweep = sweeps.kernels(model.n_actions)
  rng = np.random.default_rng(0)
  args = (model.rewards, _GAMMA, model.indptr, model.indices, model.degrees)
  for _ in range(20):
    a, b = rng.normal(0, 20, (2, model.n_sets, model.n_actions))
    ta, tb = np.empty_like(a), np.empty_like(b)
    parallel_sweep(a, ta, *args, model.sweep_order())
    parallel_sweep(b, tb, *args, model.sweep_order())
    assert np.abs(ta - tb).max() <= _GAMMA * np.abs(a - b).max() * (1 + 1e-12)


def test_compiled_sweeps_equal_the_reference_exactly():
  model = small_model()
  serial, parallel = sweeps.kernels(model.n_actions)
  rng = np.random.default_rng(1)
  args = (model.rewards, _GAMMA, model.indptr, model.indices, model.degrees)
  theta = rng.normal(0, 10, (model.n_sets, model.n_actions))
  for _ in range(3):
    fast, slow = theta.copy(), theta.copy()
    fast_delta = serial(fast, *args)
    slow_delta = reference.serial_sweep(model, slow, _GAMMA)
    np.testing.assert_array_equal(fast, slow)
    assert fast_delta == slow_delta
    out = np.empty_like(theta)
    parallel(theta, out, *args, model.sweep_order())
    np.testing.assert_array_equal(out, reference.parallel_sweep(model, theta, _GAMMA))
    theta = out


def test_serial_uses_new_values_within_the_sweep():
  # On the chain, one serial sweep from zeros already sees the goal's update downstream,
  # parallel does not: they must differ after one sweep and agree at the fixed point.
  model = _chain_model()
  one_serial = q_iteration.serial_q_iteration(model, gamma=_GAMMA, max_iterations=1).theta
  one_parallel = q_iteration.parallel_q_iteration(model, gamma=_GAMMA, max_iterations=1).theta
  # Against the twins written from Algorithms 2 (in place) and 1 (from the old theta).
  in_place = np.zeros((model.n_sets, model.n_actions))
  reference.serial_sweep(model, in_place, _GAMMA)
  jacobi = reference.parallel_sweep(model, np.zeros_like(in_place), _GAMMA)
  np.testing.assert_array_equal(one_serial, in_place)
  np.testing.assert_array_equal(one_parallel, jacobi)
  assert not np.array_equal(in_place, jacobi)  # The chain tells the two apart.


@pytest.fixture(scope="module")
def paper_results():
  model = paper_model()
  eps = 1e-6
  return (
    eps,
    q_iteration.parallel_q_iteration(model, gamma=_GAMMA, eps=eps),
    q_iteration.serial_q_iteration(model, gamma=_GAMMA, eps=eps),
  )


def test_parallel_and_serial_reach_the_same_fixed_point(paper_results):
  eps, parallel, serial = paper_results
  assert parallel.converged and serial.converged
  # Each final iterate lies within gamma eps / (1 - gamma) of theta*.
  bound = 2 * _GAMMA * eps / (1 - _GAMMA)
  assert np.abs(parallel.theta - serial.theta).max() <= bound
  assert serial.iterations <= parallel.iterations
  assert len(serial.log) == serial.iterations and serial.log[-1].delta <= eps
  assert all(b.elapsed_s >= a.elapsed_s for a, b in zip(serial.log, serial.log[1:]))


def test_bit_identical_reruns(paper_results):
  _, parallel, serial = paper_results
  model = paper_model()
  kwargs = dict(gamma=_GAMMA, eps=1e-6)
  np.testing.assert_array_equal(q_iteration.serial_q_iteration(model, **kwargs).theta, serial.theta)
  np.testing.assert_array_equal(
    q_iteration.parallel_q_iteration(model, **kwargs).theta, parallel.theta
  )


def test_not_converging_is_reported():
  result = q_iteration.serial_q_iteration(_chain_model(), gamma=_GAMMA, eps=1e-12, max_iterations=3)
  assert result.status is q_iteration.Status.MAX_ITERATIONS and not result.converged
  assert result.iterations == 3


def test_initial_theta_and_callback():
  model = _chain_model()
  seen = []
  theta0 = np.full((9, 3), -10.0)
  result = q_iteration.parallel_q_iteration(
    model,
    gamma=_GAMMA,
    eps=1e-10,
    theta0=theta0,
    callback=lambda l, th: seen.append((l, th.copy())),
  )
  assert [l for l, _ in seen] == list(range(1, result.iterations + 1))
  np.testing.assert_array_equal(seen[-1][1], result.theta)
  np.testing.assert_array_equal(theta0, -10.0)  # Not modified.


@pytest.mark.parametrize(
  "kwargs, match",
  [
    (dict(gamma=1.0), "gamma"),
    (dict(gamma=-0.1), "gamma"),
    (dict(gamma=0.9, eps=0), "eps"),
    (dict(gamma=0.9, max_iterations=0), "max_iterations"),
    (dict(gamma=0.9, theta0=np.zeros((2, 2))), "theta0"),
    (dict(gamma=0.9, algorithm="async"), "async"),
  ],
)
def test_bad_arguments(kwargs, match):
  kwargs.setdefault("algorithm", "serial")
  with pytest.raises(ValueError, match=match):
    q_iteration.q_iteration(_chain_model(), **kwargs)
