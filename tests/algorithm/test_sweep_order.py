"""The parallel sweep's visiting order: tile by tile, against a slow twin written with loops,
and the same out to the last bit in any order, on either layout."""

import itertools

import numpy as np
import pytest

from fqi_mujoco.algorithm import sweep_order, sweeps
from fqi_mujoco.algorithm.fuzzy_model import factored
from fqi_mujoco.errors import ValidationError
from support import reference
from support.problems import small_model

_GAMMA = 0.98


def _tiled_by_loops(shape, tile):
  """The slow obvious twin: walk the tiles, first dimension fastest, then each tile's cores
  the same way, and write down each core's set index (first dimension fastest)."""
  strides = np.cumprod((1,) + tuple(shape[:-1]))
  starts = [range(0, s, tile) for s in shape]
  order = []
  for corner in itertools.product(*reversed(starts)):  # The last dimension slowest.
    corner = corner[::-1]
    spans = [range(c, min(c + tile, s)) for c, s in zip(corner, shape)]
    for core in itertools.product(*reversed(spans)):
      order.append(int(np.dot(core[::-1], strides)))
  return np.array(order)


@pytest.mark.parametrize(("shape", "tile"), [((5, 3, 6), 2), ((7, 7), 4), ((4, 5, 3, 6), 4)])
def test_tiled_order_is_the_loops_twin(shape, tile):
  order = sweep_order.tiled(shape, tile=tile)
  np.testing.assert_array_equal(order, _tiled_by_loops(shape, tile))
  assert sorted(order) == list(range(int(np.prod(shape))))  # A permutation.
  assert not order.flags.writeable  # Cached: nobody may change it under another caller.


def test_a_tile_of_one_is_the_partitions_own_order():
  np.testing.assert_array_equal(sweep_order.tiled((3, 4, 5), tile=1), np.arange(60))
  np.testing.assert_array_equal(sweep_order.partition_order(60), np.arange(60))
  assert not sweep_order.partition_order(60).flags.writeable


@pytest.mark.parametrize(("shape", "tile", "needle"), [((3, 0), 2, "shape"), ((3, 4), 0, "tile")])
def test_bad_shape_or_tile_is_refused_by_name(shape, tile, needle):
  with pytest.raises(ValidationError, match=needle):
    sweep_order.tiled(shape, tile=tile)


@pytest.mark.parametrize("layout", ["csr", "factored"])
def test_any_order_gives_the_same_sweep_to_the_last_bit(layout):
  model = small_model() if layout == "csr" else factored(small_model())
  _, parallel = sweeps.kernels(model.n_actions, layout, model.partition.ndim)
  rng = np.random.default_rng(3)
  theta = rng.normal(0, 10, (model.n_sets, model.n_actions))
  args = (model.rewards, _GAMMA, *model.sweep_arrays())
  expected = reference.parallel_sweep(model, theta, _GAMMA)
  orders = [
    model.sweep_order(),  # The solver's: the partition's own.
    sweep_order.tiled(tuple(model.partition.shape)),
    rng.permutation(model.n_sets).astype(np.int64),
  ]
  np.testing.assert_array_equal(orders[0], np.arange(model.n_sets))
  assert not np.array_equal(orders[0], orders[1])  # The tiled order is another order.
  deltas = []
  for order in orders:
    out = np.full_like(theta, np.nan)
    deltas.append(parallel(theta, out, *args, order))
    np.testing.assert_array_equal(out, expected)
  assert deltas[0] == deltas[1] == deltas[2] == np.abs(expected - theta).max()
