"""Fuzzy partitions: Assumptions 1-2, eq. (15) against brute force, validation."""

import numpy as np
import pytest

from fqi_mujoco.algorithm.partition import ProductPartition, TriangularPartition
from fqi_mujoco.problems import paper_setup
from support import reference


def _small_partition():
  return ProductPartition(
    [
      TriangularPartition(np.deg2rad([-180, -60, 0, 5, 90]), 2 * np.pi, "angle"),
      TriangularPartition([-2.0, 0.0, 0.5, 3.0], None, "velocity"),
      TriangularPartition([-1.0, 1.0], None, "z"),
    ]
  )


def _random_states(partition, n, seed):
  rng = np.random.default_rng(seed)
  return np.stack([rng.uniform(-4, 4, n) for _ in range(partition.ndim)], -1)


def test_paper_partition_has_7056_sets_and_documented_order():
  partition = paper_setup.arm_partition()
  assert partition.n_sets == 12 * 12 * 7 * 7 == 7056
  assert partition.cores.shape == (7056, 4)
  # First dimension fastest.
  np.testing.assert_allclose(
    partition.cores[1] - partition.cores[0], [np.deg2rad(50), 0, 0, 0], rtol=0, atol=1e-15
  )
  multi = (3, 5, 2, 6)
  np.testing.assert_array_equal(
    partition.cores[partition.set_index(multi)],
    [partition.dimensions[d].cores[k] for d, k in enumerate(multi)],
  )


def test_normalized_and_normal():
  partition = _small_partition()
  m = partition.memberships(_random_states(partition, 2000, 0))
  np.testing.assert_allclose(m.degrees.sum(1), 1.0, rtol=0, atol=1e-14)  # Assumption 1.
  assert np.all(m.degrees >= 0) and m.indices.shape == (2000, 8)
  at_cores = partition.memberships(partition.cores)  # Assumption 2, exactly.
  for i in range(partition.n_sets):
    nonzero = at_cores.degrees[i] != 0
    np.testing.assert_array_equal(at_cores.indices[i][nonzero], [i])
    np.testing.assert_array_equal(at_cores.degrees[i][nonzero], [1.0])


def test_sparse_equals_dense_eq_15():
  partition = _small_partition()
  states = np.concatenate(
    [
      _random_states(partition, 300, 1),
      partition.cores,
      [[np.pi, -2.0, -1.0], [-np.pi - 0.1, 3.5, 2.0], [7.0, 0.5, 0.0]],
    ]
  )
  dense = reference.dense_memberships(partition, states)
  m = partition.memberships(states)
  sparse = np.zeros_like(dense)
  np.add.at(sparse, (np.arange(len(states))[:, None], m.indices), m.degrees)
  np.testing.assert_allclose(sparse, dense, rtol=0, atol=1e-14)


def test_cyclic_wraps_and_bounded_saturates():
  angle = TriangularPartition(np.deg2rad([-180, 0, 90]), 2 * np.pi)
  idx, deg = angle.memberships(np.deg2rad([135.0, 135.0 + 360, 180.0]))
  np.testing.assert_array_equal(idx[0], [2, 0])  # Between 90 and 180 = -180.
  np.testing.assert_allclose(deg[0], [0.5, 0.5])
  np.testing.assert_allclose(deg[1], deg[0])
  np.testing.assert_allclose(deg[2][idx[2] == 0].sum(), 1.0)
  bounded = TriangularPartition([0.0, 1.0, 2.0])
  idx, deg = bounded.memberships(np.array([-5.0, 9.0]))
  assert deg[0][idx[0] == 0].sum() == 1.0 and deg[1][idx[1] == 2].sum() == 1.0


@pytest.mark.parametrize(
  "kwargs, match",
  [
    (dict(cores=[1.0]), "at least two"),
    (dict(cores=[0.0, 0.0, 1.0]), "strictly increasing"),
    (dict(cores=[0.0, np.nan]), "finite"),
    (dict(cores=[[0.0, 1.0]]), "1-D"),
    (dict(cores=[0.0, 7.0], period=2 * np.pi), "one period"),
    (dict(cores=[0.0, 1.0], period=-1.0), "period"),
  ],
)
def test_bad_partitions_name_the_dimension(kwargs, match):
  with pytest.raises(ValueError, match=match) as error:
    TriangularPartition(name="a2", **kwargs)
  assert "a2" in str(error.value)


def test_bad_states():
  partition = _small_partition()
  with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
    partition.memberships(np.zeros((4, 2)))
  with pytest.raises(ValueError, match="velocity"):
    partition.memberships(np.array([[0.0, np.inf, 0.0]]))
  with pytest.raises(ValueError, match="TriangularPartition"):
    ProductPartition([])
