"""Fuzzy Q-iteration's value as a planner's terminal value: V(x) = max_u Q(x, u) with the
interpolated Q(x, u_j) = sum_i phi_i(x) theta*_{i,j}, for a whole batch of states at once.

A receding-horizon planner that sees only H control steps ahead ranks its roll-outs by
their running cost; with this, by their running cost minus `weight` x V at the state each
ends in, so a short horizon is scored as if it went on under the fixed point's values
(the value is in the problem's reward units, discounted per model period: the weight puts
it against the planner's running cost, and a sweep chooses it).
"""

import numpy as np

from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.errors import ValidationError

__all__ = ["FuzzyValue"]


class FuzzyValue:
  """V(x) of a solved partition: the greedy policy's interpolated Q, maximised.

  Args:
    partition: the partition theta was solved on (N sets over D state dimensions).
    theta: (N, M) the solution (theta*).
  """

  def __init__(self, partition: ProductPartition, theta: np.ndarray):
    theta = np.asarray(theta, dtype=float)
    if theta.ndim != 2 or theta.shape[0] != partition.n_sets:
      raise ValidationError(
        f"theta must have shape ({partition.n_sets}, M) (sets x actions), got {theta.shape}"
      )
    self.partition, self.theta = partition, theta

  def __call__(self, states: np.ndarray) -> np.ndarray:
    """(n,) V of (n, D) states x = (qpos, qvel); states past the bounds saturate, as the
    memberships do."""
    m = self.partition.memberships(np.atleast_2d(states))
    q = np.einsum("nk,nkm->nm", m.degrees, self.theta[m.indices])
    return q.max(axis=1)
