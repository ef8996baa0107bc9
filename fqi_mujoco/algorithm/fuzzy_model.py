"""The model fuzzy Q-iteration needs: f(x_i, u_j) and rho(x_i, u_j) at every core and action.

`FuzzyModel` is the type; `assemble` makes one from the blocks of transitions that
`transitions.build_block` rolls out (`builder.build_model` is the checked way to do both).
"""

import dataclasses
import warnings

import numpy as np

from fqi_mujoco.algorithm import sweep_order
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.algorithm.transitions import Block, concatenate_compressed
from fqi_mujoco.errors import ValidationError

__all__ = ["FuzzyModel", "ClippedStatesWarning", "factored"]

CLIP_WARNING_FRACTION = 0.1  # Warn when more next states than this leave a dimension's bounds.


@dataclasses.dataclass(frozen=True, eq=False)
class FuzzyModel:
  """All N x M transitions from the cores, with their rewards and next-state memberships.

  Transition r = i * M + j is core i under action j. The memberships are kept in one of two
  layouts (`transitions.LAYOUTS`), which the sweeps read to the same bits:

  - "csr": `next_states`, and the non-zero memberships as CSR (`indptr`, `indices`,
    `degrees`); about 227 bytes a transition at D = 4.
  - "factored": per dimension only the lower core and the upper core's degree (`lower`,
    `upper`), multiplied out in the sweep; no next states (so no relabelling of its
    rewards); 8 + 12 D bytes a transition, 56 at D = 4.

  Attributes:
    partition: the fuzzy partition, N sets over D state dimensions.
    actions: (M, n_actuators) the discrete actions.
    rewards: (N, M) rho(x_i, u_j).
    next_states: "csr": (N * M, D) f(x_i, u_j), normalised by the task.
    indptr: "csr": (N * M + 1,) int64; transition r's non-zero memberships are the entries
      indptr[r]:indptr[r + 1] of `indices` and `degrees` (at most 2**D, summing to 1).
    indices: "csr": (nnz,) int32 set indices.
    degrees: "csr": (nnz,) float64 membership degrees mu_i'(f(x_i, u_j)).
    lower: "factored": (N * M, D) int32 each dimension's lower core of f(x_i, u_j).
    upper: "factored": (N * M, D) float64 the upper core's 1-D degree.
    n_substeps: physics steps per control period used to build it.
    action_repeat: control steps of the environment per control period of the model.
    clipped: (D,) per dimension, the fraction of next states outside the partition's
      bounds, which the memberships saturate (0 for cyclic dimensions).
  """

  partition: ProductPartition
  actions: np.ndarray
  rewards: np.ndarray
  next_states: np.ndarray | None
  indptr: np.ndarray | None
  indices: np.ndarray | None
  degrees: np.ndarray | None
  n_substeps: int
  action_repeat: int = 1
  clipped: np.ndarray | None = None
  lower: np.ndarray | None = None
  upper: np.ndarray | None = None

  @property
  def n_sets(self) -> int:
    return self.partition.n_sets

  @property
  def n_actions(self) -> int:
    return len(self.actions)

  @property
  def n_transitions(self) -> int:
    return self.n_sets * self.n_actions

  @property
  def layout(self) -> str:
    """ "factored" or "csr" (see the class docstring)."""
    return "factored" if self.lower is not None else "csr"

  def sweep_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The three arrays the layout's sweep kernels take after (rewards, gamma).

    "csr": (indptr, indices, degrees); "factored": (lower, upper, geometry), geometry the
    (2, D) int64 core counts and set-index strides of the partition.
    """
    if self.lower is not None and self.upper is not None:
      geometry = np.array([self.partition.shape, self.partition.strides], dtype=np.int64)
      return self.lower, self.upper, geometry
    assert self.indptr is not None and self.indices is not None and self.degrees is not None
    return self.indptr, self.indices, self.degrees

  def sweep_order(self) -> np.ndarray:
    """(N,) int64 the order the parallel sweep visits the sets in: the partition's own,
    which the benchmark measured faster than tile by tile (`sweep_order` says where)."""
    return sweep_order.partition_order(self.n_sets)

  @property
  def nbytes(self) -> int:
    arrays = (
      self.rewards,
      self.next_states,
      self.indptr,
      self.indices,
      self.degrees,
      self.lower,
      self.upper,
    )
    return sum(a.nbytes for a in arrays if a is not None)


class ClippedStatesWarning(UserWarning):
  """Many next states fall outside the partition's bounds, where memberships saturate."""


def assemble(
  partition: ProductPartition,
  actions: np.ndarray,
  blocks: list[Block],
  *,
  n_substeps: int,
  action_repeat: int = 1,
) -> FuzzyModel:
  """The model from blocks that cover every transition once, in order.

  Reports the clipped fractions (a `ClippedStatesWarning` above `CLIP_WARNING_FRACTION`).
  """
  n_sets, n_actions = partition.n_sets, len(actions)
  edges = [(b.start, b.stop) for b in blocks]
  if (
    not blocks
    or edges[0][0] != 0
    or edges[-1][1] != n_sets * n_actions
    or any(a[1] != b[0] for a, b in zip(edges, edges[1:]))
  ):
    raise ValidationError(
      f"blocks must cover transitions 0..{n_sets * n_actions} in order, got {edges}"
    )
  factored = blocks[0].lower is not None
  if any((b.lower is not None) != factored for b in blocks):
    raise ValidationError("blocks must all have the same layout")
  arrays: dict[str, np.ndarray | None] = {}
  if len(blocks) == 1:  # A local build: its arrays as they are, not a second copy.
    (b,) = blocks
    reward = b.rewards
    arrays = {k: getattr(b, k) for k in ("next_states", "indptr", "indices", "degrees")}
    arrays |= {"lower": b.lower, "upper": b.upper}
  elif factored:
    reward = np.concatenate([b.rewards for b in blocks])
    arrays = dict.fromkeys(("next_states", "indptr", "indices", "degrees"))
    arrays["lower"] = np.concatenate([b.lower for b in blocks if b.lower is not None])
    arrays["upper"] = np.concatenate([b.upper for b in blocks if b.upper is not None])
  else:
    csr = [(b.indptr, b.indices, b.degrees) for b in blocks]
    indptr, indices, degrees = concatenate_compressed(csr)  # type: ignore[arg-type]
    reward = np.concatenate([b.rewards for b in blocks])
    next_states = np.concatenate([b.next_states for b in blocks if b.next_states is not None])
    arrays = {"next_states": next_states, "indptr": indptr, "indices": indices}
    arrays |= {"degrees": degrees, "lower": None, "upper": None}
  # The fraction of next states outside each bounded dimension (counted as they were built).
  clipped = np.sum([b.outside for b in blocks], axis=0) / (n_sets * n_actions)
  worst = int(np.argmax(clipped))
  if clipped[worst] > CLIP_WARNING_FRACTION:
    shown = ", ".join(f"{d.name} {c:.1%}" for d, c in zip(partition.dimensions, clipped) if c > 0)
    warnings.warn(
      f"next states outside the partition's bounds, clipped: {shown}; widen the bounds of "
      f"{partition.dimensions[worst].name}",
      ClippedStatesWarning,
      stacklevel=3,
    )
  return FuzzyModel(
    partition=partition,
    actions=actions,
    rewards=reward.reshape(n_sets, n_actions),
    n_substeps=n_substeps,
    action_repeat=action_repeat,
    clipped=clipped,
    **arrays,
  )


_FACTOR_CHUNK = 1 << 20  # Next states factored at a time: bounds the intermediates' memory.


def factored(model: FuzzyModel) -> FuzzyModel:
  """The same model in the "factored" layout, from its next states ("csr" models only).

  Its sweeps give the CSR model's bits (tested); building with `layout="factored"` gives
  the same arrays without ever holding the next states.

  Raises:
    ValidationError: the model is already factored (it keeps no next states).
  """
  if model.next_states is None:
    raise ValidationError("model is already factored: it keeps no next states to factor")
  n, d = model.next_states.shape
  lower = np.empty((n, d), dtype=np.int32)
  upper = np.empty((n, d))
  for start in range(0, n, _FACTOR_CHUNK):
    rows = slice(start, start + _FACTOR_CHUNK)
    lower[rows], upper[rows] = model.partition.factored_memberships(model.next_states[rows])
  return dataclasses.replace(
    model, next_states=None, indptr=None, indices=None, degrees=None, lower=lower, upper=upper
  )
