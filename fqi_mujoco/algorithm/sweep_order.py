"""The order in which Algorithm 1's sweep visits the cores: the partition's own, or tile
by tile of the grid.

A backup of core i reads the rows of theta at the corners of f(x_i, u_j), which lie near
core i in the grid. In the partition's own order (the first dimension fastest) two cores
that are neighbours in the last dimension are a whole slab of the grid apart, so by the
time the sweep comes back to a row it may have left every cache. Visiting the cores tile
by tile (`TILE` cores a side) keeps each tile's corner rows, about (TILE + 2)**D of them,
in cache while the tile is swept; but it reads the model's own arrays out of order, which
the memory's prefetching no longer follows.

The parallel sweep computes every row from the last iteration's theta alone, so the order
it visits them in changes no bit of the result (tested). `fqi-mujoco bench` times both
orders side by side at each growth point. Two runs of 2026-12-22 on the arm's grids
disagreed: in the quieter one the tiled order took 0.86 (CSR) and 0.88 (factored) of the
partition order's time at 2,965,284 sets and 1.00 to 1.14 of it up to 176,400 sets; in
the other it was slower up to 944,784 sets, and at 2,965,284 sets faster on CSR only. So
the sweep keeps the partition's order (`FuzzyModel.sweep_order`), and the tiled one stays
measured beside it (the Performance page has both runs).
The serial sweep (Algorithm 2) always keeps the partition's order: there each update reads
the ones before it, so its order is part of the algorithm.
"""

import functools

import numpy as np

from fqi_mujoco import validation

__all__ = ["TILE", "partition_order", "tiled"]

TILE = 4  # 4**4 = 256 cores a tile at D = 4: about 95 KB of theta rows, inside L2.


@functools.lru_cache(maxsize=8)
def partition_order(n_sets: int) -> np.ndarray:
  """(n_sets,) int64 0, 1, ..., n_sets - 1, read-only: the partition's own order.

  Raises:
    ValidationError: n_sets is not a positive integer.
  """
  order = np.arange(validation.integer("n_sets", n_sets, low=1), dtype=np.int64)
  order.flags.writeable = False
  return order


@functools.lru_cache(maxsize=8)
def tiled(shape: tuple[int, ...], *, tile: int = TILE) -> np.ndarray:
  """Every set index of a grid of `shape` (first dimension fastest), tile by tile.

  Tiles of `tile` cores a side (smaller at the grid's far edges) come in the grid's own
  order, first dimension fastest, and so do the cores inside each tile.

  Args:
    shape: (D,) the cores per dimension, as `ProductPartition.shape`.
    tile: cores a side of a tile, >= 1 (1 gives the partition's own order).

  Returns:
    (N,) int64, a permutation of 0..N-1, read-only (it is cached per shape).

  Raises:
    ValidationError: a size or the tile that is not a positive integer.
  """
  sizes = tuple(validation.integer("shape", s, low=1, note="each size") for s in shape)
  tile = validation.integer("tile", tile, low=1)
  index = np.arange(int(np.prod(sizes)), dtype=np.int64)
  coords = np.unravel_index(index, sizes, order="F")
  # np.lexsort's last key is its first: tiles' coordinates, last dimension slowest, then
  # the coordinates inside the tile, in the same order.
  keys = [c % tile for c in coords] + [c // tile for c in coords]
  order = index[np.lexsort(keys)]
  order.flags.writeable = False
  return order
