"""The sweep loops of Algorithms 1 and 2, as ordinary source.

Both compute, for every core i and action j (i outer, j inner),

    theta[i, j] <- rho[i, j] + gamma * max_j' sum_p degrees[p] * theta[indices[p], j']

over the next state's memberships p of transition r = i * M + j: the maximum of the
interpolated Q-value at f(x_i, u_j), taken after the sum.

`fqi_mujoco.algorithm.sweeps` compiles these loops with numba, beside a `backup` unrolled
for the action count M: the module it generates holds that backup and then the source of
`serial_sweep` and `parallel_sweep` below, copied verbatim. The `backup` here is the same
computation with a loop over the actions, and `prange` is plain `range`: they keep this
module runnable as plain Python without importing numba (the generated module imports
numba's prange instead).
"""

import numpy as np

prange = range


def backup(
  theta: np.ndarray,
  rewards: np.ndarray,
  gamma: float,
  indptr: np.ndarray,
  indices: np.ndarray,
  degrees: np.ndarray,
  i: int,
  j: int,
) -> float:
  r = i * theta.shape[1] + j
  q = np.zeros(theta.shape[1])
  for p in range(indptr[r], indptr[r + 1]):
    for a in range(theta.shape[1]):
      q[a] += degrees[p] * theta[indices[p], a]
  return rewards[i, j] + gamma * q.max()


def serial_sweep(
  theta: np.ndarray,
  rewards: np.ndarray,
  gamma: float,
  indptr: np.ndarray,
  indices: np.ndarray,
  degrees: np.ndarray,
) -> float:
  delta = 0.0
  for i in range(theta.shape[0]):
    for j in range(theta.shape[1]):
      new = backup(theta, rewards, gamma, indptr, indices, degrees, i, j)
      change = abs(new - theta[i, j])
      if change > delta:
        delta = change
      theta[i, j] = new
  return delta


def parallel_sweep(
  theta: np.ndarray,
  out: np.ndarray,
  rewards: np.ndarray,
  gamma: float,
  indptr: np.ndarray,
  indices: np.ndarray,
  degrees: np.ndarray,
) -> float:
  n_sets = theta.shape[0]
  row_delta = np.empty(n_sets)
  for i in prange(n_sets):
    d = 0.0
    for j in range(theta.shape[1]):
      new = backup(theta, rewards, gamma, indptr, indices, degrees, i, j)
      change = abs(new - theta[i, j])
      if change > d:
        d = change
      out[i, j] = new
    row_delta[i] = d
  return row_delta.max()
