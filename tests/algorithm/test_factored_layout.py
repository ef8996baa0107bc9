"""The factored model layout: D lower cores and D degrees a transition, the CSR's bits."""

import numpy as np
import pytest

from fqi_mujoco import problems
from fqi_mujoco.algorithm import builder, fixed_point, memory, q_iteration, relabel, sweeps
from fqi_mujoco.algorithm.fuzzy_model import factored
from fqi_mujoco.errors import ValidationError
from support import reference
from support.problems import arm_env, small_model, small_partition

_GAMMA = 0.98


@pytest.mark.parametrize("name", ["two_link_arm/stabilize", "cartpole/balance"])
def test_expanded_factored_memberships_are_the_memberships_bit_for_bit(name):
  problem = problems.get(*name.split("/"))
  partition = problem.partition(problem.environment())
  lo = np.array([d.cores[0] for d in partition.dimensions])
  hi = np.array([d.cores[-1] for d in partition.dimensions])
  rng = np.random.default_rng(0)
  states = rng.uniform(lo - 1.0, hi + 1.0, (5000, partition.ndim))  # Outside the bounds too.
  states[:200] = partition.cores[rng.integers(0, partition.n_sets, 200)]  # On cores.
  lower, upper = partition.factored_memberships(states)
  assert lower.dtype == np.int32 and upper.dtype == np.float64
  dense, expanded = partition.memberships(states), partition.expand(lower, upper)
  np.testing.assert_array_equal(expanded.indices, dense.indices)
  np.testing.assert_array_equal(expanded.degrees, dense.degrees)


def test_a_factored_build_is_the_csr_build_factored():
  csr = small_model()
  env = arm_env()
  built = builder.build_model(
    env, small_partition(), csr.actions, layout="factored", chunk_size=1000
  )
  converted = factored(csr)
  assert built.layout == converted.layout == "factored" and built.next_states is None
  np.testing.assert_array_equal(built.lower, converted.lower)
  np.testing.assert_array_equal(built.upper, converted.upper)
  np.testing.assert_array_equal(built.rewards, csr.rewards)
  np.testing.assert_array_equal(built.clipped, csr.clipped)


@pytest.mark.slow  # Among the slowest of the fast loop's: the whole suite runs it.
def test_factored_sweeps_equal_the_csr_sweeps_and_the_reference_exactly():
  csr = small_model()
  compact = factored(csr)
  # Both angles wrap: their last interval's upper core, (lower + 1) mod n, is core 0, so
  # the kernels' wrap is exercised beside the reference's.
  for d in (0, 1):
    wraps = (compact.lower[:, d] == csr.partition.shape[d] - 1) & (compact.upper[:, d] > 0)
    assert wraps.sum() > 100
  serial, parallel = sweeps.kernels(csr.n_actions)
  serial_f, parallel_f = sweeps.kernels(csr.n_actions, "factored", csr.partition.ndim)
  rng = np.random.default_rng(2)
  theta = rng.normal(0, 10, (csr.n_sets, csr.n_actions))
  for _ in range(3):
    a, b, slow = theta.copy(), theta.copy(), theta.copy()
    delta = serial(a, csr.rewards, _GAMMA, *csr.sweep_arrays())
    delta_f = serial_f(b, csr.rewards, _GAMMA, *compact.sweep_arrays())
    delta_slow = reference.serial_sweep(compact, slow, _GAMMA)
    np.testing.assert_array_equal(b, a)
    np.testing.assert_array_equal(b, slow)
    assert delta_f == delta == delta_slow
    out, out_f = np.empty_like(theta), np.empty_like(theta)
    parallel(theta, out, csr.rewards, _GAMMA, *csr.sweep_arrays(), csr.sweep_order())
    parallel_f(theta, out_f, csr.rewards, _GAMMA, *compact.sweep_arrays(), compact.sweep_order())
    np.testing.assert_array_equal(out_f, out)
    theta = out


def test_the_solvers_and_the_fixed_point_give_the_same_bits_on_either_layout():
  csr = small_model()
  compact = factored(csr)
  for algorithm in ("serial", "parallel"):
    one = q_iteration.q_iteration(csr, algorithm=algorithm, gamma=_GAMMA)
    two = q_iteration.q_iteration(compact, algorithm=algorithm, gamma=_GAMMA)
    np.testing.assert_array_equal(two.theta, one.theta)
    assert two.iterations == one.iterations
  star = fixed_point.fixed_point(compact, gamma=_GAMMA)
  assert fixed_point.bellman_residual(csr, star.theta, gamma=_GAMMA) == star.residual


def test_the_paper_model_keeps_56_bytes_a_transition_factored():
  env = arm_env()
  problem = problems.get("two_link_arm", "stabilize")
  model = builder.build_model(env, problem.partition(env), problem.actions(env), layout="factored")
  assert model.nbytes / model.n_transitions == 8 + 12 * 4 == 56  # At most 64, the target.
  estimate = memory.model_bytes(model.n_sets, model.n_actions, 4, layout="factored")
  assert estimate >= model.nbytes


def test_a_factored_model_refuses_relabelling_and_unknown_layouts_are_refused():
  compact = factored(small_model())
  with pytest.raises(ValidationError, match="keeps no next states"):
    relabel.relabel_rewards(compact, arm_env())
  with pytest.raises(ValidationError, match="already factored"):
    factored(compact)
  with pytest.raises(ValidationError, match="layout must be one of csr, factored, got 'coo'"):
    builder.build_model(arm_env(), small_partition(), compact.actions, layout="coo")
  with pytest.raises(ValidationError, match="layout must be one of"):
    sweeps.kernels(9, "coo")


def test_a_solve_builds_the_factored_layout_where_csr_would_crowd_the_memory(monkeypatch):
  from fqi_mujoco.algorithm import builder, memory

  csr = memory.model_bytes(10**6, 9, 4, layout="csr")
  monkeypatch.setattr(memory, "available_bytes", lambda: int(csr / builder.CSR_SHARE_MAX))
  assert builder.choose_layout(10**6, 9, 4) == "csr"  # Exactly at the share: CSR.
  monkeypatch.setattr(memory, "available_bytes", lambda: int(csr / builder.CSR_SHARE_MAX) - 1)
  assert builder.choose_layout(10**6, 9, 4) == "factored"
