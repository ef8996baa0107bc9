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

Where theta is larger than HINT_FROM_BYTES, each loop asks, PREFETCH_AHEAD rows before a
row's backups, for the rows of theta they will read (`prefetch_corners`): the generated
factored module's does it with `fqi_mujoco.algorithm.prefetch`, the CSR module's and the
one here do nothing. A hint changes no value.

The loops are untyped on purpose: numba infers their types from the arrays it is called
with, and `sweeps.kernels` is the typed interface to them.
"""

import numpy as np

prange = range

# Rows of the sweep between asking for a row's corners and backing it up: far enough that
# the memory has answered, near enough that the lines are still in the caches. Timed by hand
# at the arm's 2,965,284 sets, 2 to 8 rows ahead were 1.5 to 2.5 times as fast as no hints,
# 3 to 8 level within the machine's noise; the committed bench run measured 0.97 of the
# time without at 4 (the Performance page).
PREFETCH_AHEAD = 4
# Below this size theta stays in the caches and the hints only cost: 1.07 to 1.30 times the
# factored parallel sweep's time at 0.5 to 12 MB of theta here, against 0.43 to 0.97 at
# 213 MB (timed alternately). 32 MiB is this machine's last-level cache.
HINT_FROM_BYTES = 32 << 20


def prefetch_corners(theta, a, b, c, i):
  """A hint that row i's backups will read some rows of theta soon; here, none."""


def backup(theta, rewards, gamma, indptr, indices, degrees, i, j):
  r = i * theta.shape[1] + j
  q = np.zeros(theta.shape[1])
  for p in range(indptr[r], indptr[r + 1]):
    for a in range(theta.shape[1]):
      q[a] += degrees[p] * theta[indices[p], a]
  return rewards[i, j] + gamma * q.max()


def update_row(theta, out, rewards, gamma, indptr, indices, degrees, i):
  """Backs up core i under every action into out[i]; returns the row's largest change.

  With out = theta (the serial sweep) each new value is used at once by the backups after
  it; with a separate out (the parallel sweep) every backup reads the old theta.
  """
  change = 0.0
  for j in range(theta.shape[1]):
    new = backup(theta, rewards, gamma, indptr, indices, degrees, i, j)
    d = abs(new - theta[i, j])
    if d > change:
      change = d
    out[i, j] = new
  return change


def serial_sweep(theta, rewards, gamma, indptr, indices, degrees):
  delta = 0.0
  n_sets = theta.shape[0]
  ahead = PREFETCH_AHEAD if theta.nbytes > HINT_FROM_BYTES else n_sets  # n_sets: no hints.
  for i in range(n_sets):
    if i + ahead < n_sets:
      prefetch_corners(theta, indptr, indices, degrees, i + ahead)
    delta = max(delta, update_row(theta, theta, rewards, gamma, indptr, indices, degrees, i))
  return delta


def parallel_sweep(theta, out, rewards, gamma, indptr, indices, degrees, order):
  """Every row from theta alone, visited in `order` (`FuzzyModel.sweep_order()`, or
  `sweep_order.tiled`): each thread takes a contiguous run of it, and no row's value
  depends on when it is visited."""
  n_sets = theta.shape[0]
  row_delta = np.empty(n_sets)
  ahead = PREFETCH_AHEAD if theta.nbytes > HINT_FROM_BYTES else n_sets
  for t in prange(n_sets):
    if t + ahead < n_sets:
      prefetch_corners(theta, indptr, indices, degrees, order[t + ahead])
    i = order[t]
    row_delta[i] = update_row(theta, out, rewards, gamma, indptr, indices, degrees, i)
  return row_delta.max()


def block_sweep(theta, out, rewards, gamma, indptr, indices, degrees, first):
  """Algorithm 1's sweep of the rows first..first + len(out) - 1 only: out = those rows of
  T(theta). rewards and the memberships are the block's own (its transition r' = i' * M + j
  is row first + i'), and each backup reads the whole theta, so the blocks of one
  iteration, put side by side, are the full parallel sweep's out to the last bit."""
  n_rows = out.shape[0]
  row_delta = np.zeros(max(n_rows, 1))
  ahead = PREFETCH_AHEAD if theta.nbytes > HINT_FROM_BYTES else n_rows
  for i in prange(n_rows):
    if i + ahead < n_rows:
      prefetch_corners(theta, indptr, indices, degrees, i + ahead)
    change = 0.0
    for j in range(theta.shape[1]):
      new = backup(theta, rewards, gamma, indptr, indices, degrees, i, j)
      d = abs(new - theta[first + i, j])
      if d > change:
        change = d
      out[i, j] = new
    row_delta[i] = change
  return row_delta.max()
