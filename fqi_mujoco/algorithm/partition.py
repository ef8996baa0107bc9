"""Triangular fuzzy partitions: 1-D ones from core coordinates, and their products (eq. 15)."""

from collections.abc import Sequence
import dataclasses

import numpy as np

from fqi_mujoco.algorithm import memory
from fqi_mujoco.errors import ValidationError

__all__ = ["TriangularPartition", "ProductPartition", "Memberships"]


@dataclasses.dataclass(frozen=True, eq=False)
class TriangularPartition:
  """A 1-D triangular partition: each set peaks (=1) at its core, reaches 0 at its neighbours.

  Normal and normalized (Assumptions 1-2). A bounded dimension saturates: below the first
  core only the first set is active, above the last only the last. A cyclic dimension
  (`period` given, e.g. 2 pi for an angle) wraps: the last core's neighbour to the right is
  the first core plus one period.

  Attributes:
    cores: (n,) strictly increasing core coordinates, n >= 2.
    period: None for a bounded dimension, else the period of a cyclic one; the cores must
      then fit in one period: cores[-1] < cores[0] + period.
    name: used in error messages.
  """

  cores: np.ndarray
  period: float | None = None
  name: str = "dimension"

  def __post_init__(self) -> None:
    cores = np.array(self.cores, dtype=float)
    where = f"{self.name}: cores"
    if cores.ndim != 1 or cores.size < 2:
      raise ValidationError(
        f"{where} must be a 1-D array of at least two values, got shape {cores.shape}"
      )
    if not np.isfinite(cores).all():
      raise ValidationError(f"{where} must be finite, got {cores}")
    if np.any(np.diff(cores) <= 0):
      raise ValidationError(f"{where} must be strictly increasing, got {cores}")
    if self.period is not None:
      if not (np.isfinite(self.period) and self.period > 0):
        raise ValidationError(
          f"{self.name}: period must be a positive finite number, got {self.period}"
        )
      if not cores[-1] < cores[0] + self.period:
        raise ValidationError(
          f"{where} of a cyclic dimension must fit in one period "
          f"[{cores[0]}, {cores[0] + self.period}), got {cores}"
        )
    cores.setflags(write=False)
    object.__setattr__(self, "cores", cores)

  @property
  def size(self) -> int:
    return self.cores.size

  @property
  def cyclic(self) -> bool:
    return self.period is not None

  def memberships(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two (possibly) non-zero sets at each point.

    Args:
      x: (n,) coordinates.

    Returns:
      indices: (n, 2) int64 set indices [left, right].
      degrees: (n, 2) float memberships of those sets; a point exactly on a core gets
        degree exactly 1 there and 0 at its neighbour.
    """
    x = np.asarray(x, dtype=float)
    cores, n = self.cores, self.size
    if self.period is not None:
      start, end = cores[0], cores[0] + self.period
      outside = (x < start) | (x >= end)
      # Only points outside one period are shifted, so a point on a core stays on it.
      shifted = start + np.mod(x - start, self.period)
      x = np.where(outside, np.where(shifted >= end, start, shifted), x)
      left = np.searchsorted(cores, x, side="right") - 1
      right_core = np.where(left < n - 1, cores[np.minimum(left + 1, n - 1)], end)
      right = (left + 1) % n
    else:
      x = np.clip(x, cores[0], cores[-1])  # Saturation, the partition's definition.
      left = np.minimum(np.searchsorted(cores, x, side="right") - 1, n - 2)
      right_core = cores[left + 1]
      right = left + 1
    t = (x - cores[left]) / (right_core - cores[left])
    return np.stack([left, right], -1), np.stack([1.0 - t, t], -1)


@dataclasses.dataclass(frozen=True)
class Memberships:
  """Sparse memberships of a batch of n states in a D-dimensional product partition.

  Attributes:
    indices: (n, 2**D) int64 set indices.
    degrees: (n, 2**D) float degrees; entries that are 0 may be present, each row sums to 1.
  """

  indices: np.ndarray
  degrees: np.ndarray


class ProductPartition:
  """The product of 1-D triangular partitions (eq. 15): multilinear interpolation.

  Set order: the first dimension varies fastest, as in the authors' toolbox. Set i has the
  per-dimension core indices (k_1, ..., k_D) with i = k_1 + n_1 (k_2 + n_2 (k_3 + ...)).
  Its membership is the product of the 1-D memberships, so at most 2**D sets are non-zero.
  """

  def __init__(self, dimensions: Sequence[TriangularPartition]):
    """Args: dimensions: one `TriangularPartition` per state dimension (D >= 1)."""
    dimensions = tuple(dimensions)
    if not dimensions or not all(isinstance(d, TriangularPartition) for d in dimensions):
      raise ValidationError(
        f"dimensions must be a non-empty sequence of TriangularPartition, got {dimensions!r}"
      )
    self.dimensions = dimensions
    self.shape = tuple(d.size for d in dimensions)
    n_sets = int(np.prod(self.shape, dtype=object))
    # The cores and the meshgrid they come from: two (N, D) float64 arrays.
    memory.check_fits(
      2 * 8 * n_sets * len(dimensions),
      what=f"a partition of {n_sets:,} sets over {len(dimensions)} dimensions",
      advice="use fewer cores per dimension",
    )
    self.strides = np.cumprod((1,) + self.shape[:-1]).astype(np.int64)
    grids = np.meshgrid(*[d.cores for d in dimensions], indexing="ij")
    # Fortran order puts the first dimension fastest.
    self.cores = np.stack([g.ravel(order="F") for g in grids], -1)
    self.cores.setflags(write=False)

  @property
  def ndim(self) -> int:
    return len(self.dimensions)

  @property
  def n_sets(self) -> int:
    return int(np.prod(self.shape))

  def __repr__(self) -> str:
    dims = ", ".join(f"{d.name}: {d.size}{' cyclic' if d.cyclic else ''}" for d in self.dimensions)
    return f"ProductPartition({dims}; {self.n_sets} sets)"

  def _check_states(self, states: np.ndarray) -> np.ndarray:
    states = np.asarray(states, dtype=float)
    if states.ndim != 2 or states.shape[1] != self.ndim:
      raise ValidationError(f"states must have shape (n, {self.ndim}), got {states.shape}")
    if not np.isfinite(states).all():
      bad = np.argwhere(~np.isfinite(states))[0]
      raise ValidationError(
        f"states must be finite; state {bad[0]} has "
        f"{self.dimensions[bad[1]].name} = {states[tuple(bad)]}"
      )
    return states

  def memberships(self, states: np.ndarray) -> Memberships:
    """Sparse memberships of (n, D) states: (n, 2**D) indices and degrees."""
    states = self._check_states(states)
    n = len(states)
    indices = np.zeros((n, 2**self.ndim), dtype=np.int64)
    degrees = np.ones((n, 2**self.ndim))
    for d, (dimension, stride) in enumerate(zip(self.dimensions, self.strides)):
      idx, deg = dimension.memberships(states[:, d])
      bit = (np.arange(2**self.ndim) >> d) & 1  # Which of the two 1-D sets each corner takes.
      indices += idx[:, bit] * stride
      degrees *= deg[:, bit]
    return Memberships(indices, degrees)

  def factored_memberships(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The memberships of (n, D) states, by dimension: what `memberships` multiplies out.

    Returns:
      lower: (n, D) int32, each dimension's lower (left) core; the upper one is
        (lower + 1) % n_d (on a bounded dimension lower <= n_d - 2, so that is lower + 1).
      upper: (n, D) float64, the upper core's 1-D degree t; the lower core's is 1.0 - t.
    The degree of corner c (bit d of c: the upper core in dimension d) is the product over
    d = 0, 1, ... of t_d or 1.0 - t_d, starting from 1.0: the same operations in the same
    order as `memberships`, so `expand` gives its degrees bit for bit.
    """
    states = self._check_states(states)
    lower = np.empty(states.shape, dtype=np.int32)
    upper = np.empty(states.shape)
    for d, dimension in enumerate(self.dimensions):
      idx, deg = dimension.memberships(states[:, d])
      lower[:, d], upper[:, d] = idx[:, 0], deg[:, 1]
    return lower, upper

  def expand(self, lower: np.ndarray, upper: np.ndarray) -> Memberships:
    """The (n, 2**D) memberships of factored ones (`factored_memberships`)."""
    n = len(lower)
    indices = np.zeros((n, 2**self.ndim), dtype=np.int64)
    degrees = np.ones((n, 2**self.ndim))
    for d, (size, stride) in enumerate(zip(self.shape, self.strides)):
      idx = np.stack([lower[:, d], (lower[:, d] + 1) % size], -1).astype(np.int64)
      deg = np.stack([1.0 - upper[:, d], upper[:, d]], -1)
      bit = (np.arange(2**self.ndim) >> d) & 1
      indices += idx[:, bit] * stride
      degrees *= deg[:, bit]
    return Memberships(indices, degrees)

  def set_index(self, multi_index: Sequence[int]) -> int:
    """The flat set index of per-dimension core indices (k_1, ..., k_D)."""
    return int(np.dot(multi_index, self.strides))
