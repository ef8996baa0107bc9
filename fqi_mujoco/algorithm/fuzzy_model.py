"""The model fuzzy Q-iteration needs: f(x_i, u_j) and rho(x_i, u_j) at every core and action.

`FuzzyModel` is the type; `assemble` makes one from the blocks of transitions that
`transitions.build_block` rolls out (`builder.build_model` is the checked way to do both).
"""

import dataclasses
import warnings

import numpy as np

from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.algorithm.transitions import Block, concatenate_compressed
from fqi_mujoco.errors import ValidationError

__all__ = ["FuzzyModel", "ClippedStatesWarning"]

CLIP_WARNING_FRACTION = 0.1  # Warn when more next states than this leave a dimension's bounds.


@dataclasses.dataclass(frozen=True, eq=False)
class FuzzyModel:
  """All N x M transitions from the cores, with their rewards and next-state memberships.

  Transition r = i * M + j is core i under action j.

  Attributes:
    partition: the fuzzy partition, N sets over D state dimensions.
    actions: (M, n_actuators) the discrete actions.
    rewards: (N, M) rho(x_i, u_j).
    next_states: (N * M, D) f(x_i, u_j), normalised by the task.
    indptr: (N * M + 1,) int64; transition r's non-zero memberships are the entries
      indptr[r]:indptr[r + 1] of `indices` and `degrees` (at most 2**D, summing to 1).
    indices: (nnz,) int32 set indices.
    degrees: (nnz,) float64 membership degrees mu_i'(f(x_i, u_j)).
    n_substeps: physics steps per control period used to build it.
    action_repeat: control steps of the environment per control period of the model.
    clipped: (D,) per dimension, the fraction of next states outside the partition's
      bounds, which the memberships saturate (0 for cyclic dimensions).
  """

  partition: ProductPartition
  actions: np.ndarray
  rewards: np.ndarray
  next_states: np.ndarray
  indptr: np.ndarray
  indices: np.ndarray
  degrees: np.ndarray
  n_substeps: int
  action_repeat: int = 1
  clipped: np.ndarray | None = None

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
  def nbytes(self) -> int:
    return sum(
      a.nbytes for a in (self.rewards, self.next_states, self.indptr, self.indices, self.degrees)
    )


class ClippedStatesWarning(UserWarning):
  """Many next states fall outside the partition's bounds, where memberships saturate."""


def clipped_fractions(partition: ProductPartition, next_states: np.ndarray) -> np.ndarray:
  """(D,) the fraction of (n, D) states outside each bounded dimension's outer cores."""
  out = np.zeros(partition.ndim)
  for d, dim in enumerate(partition.dimensions):
    if not dim.cyclic:
      x = next_states[:, d]
      out[d] = float(np.mean((x < dim.cores[0]) | (x > dim.cores[-1])))
  return out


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
  if len(blocks) == 1:  # A local build: its arrays as they are, not a second copy.
    (b,) = blocks
    indptr, indices, degrees, next_states, reward = (
      b.indptr,
      b.indices,
      b.degrees,
      b.next_states,
      b.rewards,
    )
  else:
    indptr, indices, degrees = concatenate_compressed(
      [(b.indptr, b.indices, b.degrees) for b in blocks]
    )
    next_states = np.concatenate([b.next_states for b in blocks])
    reward = np.concatenate([b.rewards for b in blocks])
  clipped = clipped_fractions(partition, next_states)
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
    next_states=next_states,
    indptr=indptr,
    indices=indices,
    degrees=degrees,
    n_substeps=n_substeps,
    action_repeat=action_repeat,
    clipped=clipped,
  )
