"""Slow, obviously correct twins of the fast paths, for tests to assert equality against.

Test support, not part of the installed library: each twin writes out a definition from
the paper in the plainest form (a triangle per set, a loop per transition, the env's own
step machinery) so that the fast path's result can be asserted equal to it.
"""

import numpy as np

from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm.fuzzy_model import FuzzyModel
from fqi_mujoco.algorithm.partition import ProductPartition, TriangularPartition

__all__ = [
  "triangle",
  "dense_memberships",
  "transitions",
  "serial_sweep",
  "parallel_sweep",
  "protocol_returns",
]


def triangle(dimension: TriangularPartition, k: int, x: float) -> float:
  """Membership of x in set k of a 1-D partition, from the triangle's definition."""
  cores, n = dimension.cores, dimension.size
  if dimension.cyclic:
    period = dimension.period
    left = cores[k - 1] - (period if k == 0 else 0.0)
    right = cores[k + 1] if k < n - 1 else cores[0] + period
    # Try x and its images one period away; the triangle is narrower than a period.
    return max(_hat(left, cores[k], right, x + s) for s in (-period, 0.0, period))
  if k == 0 and x <= cores[0] or k == n - 1 and x >= cores[-1]:
    return 1.0
  left = cores[k - 1] if k > 0 else cores[0]
  right = cores[k + 1] if k < n - 1 else cores[-1]
  return _hat(left, cores[k], right, x)


def _hat(left: float, peak: float, right: float, x: float) -> float:
  if left < x <= peak:
    return (x - left) / (peak - left)
  if peak < x < right:
    return (right - x) / (right - peak)
  return 1.0 if x == peak else 0.0


def dense_memberships(partition: ProductPartition, states: np.ndarray) -> np.ndarray:
  """(n, N): eq. (15) for every set, the product over dimensions of the 1-D triangles."""
  states = np.atleast_2d(np.asarray(states, dtype=float))
  out = np.zeros((len(states), partition.n_sets))
  for i in range(partition.n_sets):
    multi = np.unravel_index(i, partition.shape, order="F")
    for s, x in enumerate(states):
      out[s, i] = np.prod(
        [triangle(dim, k, v) for dim, k, v in zip(partition.dimensions, multi, x)]
      )
  return out


def transitions(
  env, partition: ProductPartition, actions: np.ndarray, action_repeat: int = 1, rows=None
):
  """f and rho at every core and action through the environment's own step machinery.

  For each transition: reset the physics to the core, then, action_repeat times, exactly
  what `control.Environment.step` does: task.before_step, physics.step(n_substeps),
  task.after_step; then task.get_reward (the reward of the last of those steps).

  Args:
    rows: transition indices r = i * M + j to compute (default all).

  Returns:
    next_states: (len(rows), D), rewards: (len(rows),); all of them: (N * M, D), (N, M).
  """
  physics, task = env.physics, env.task
  actions = actions_lib.check_actions(actions, env.action_spec())
  nq = physics.model.nq
  ratio = env.control_timestep() / physics.timestep()
  nstep = int(round(ratio))
  assert abs(ratio - nstep) < 1e-9
  m = len(actions)
  every = rows is None
  rows = np.arange(partition.n_sets * m) if every else np.asarray(rows)
  next_states = np.empty((len(rows), partition.ndim))
  rewards = np.empty(len(rows))
  for k, r in enumerate(rows):
    core, action = partition.cores[r // m], actions[r % m]
    with physics.reset_context():
      physics.data.qpos[:] = core[:nq]
      physics.data.qvel[:] = core[nq:]
    for _ in range(action_repeat):
      task.before_step(action, physics)
      physics.step(nstep)
      task.after_step(physics)
    rewards[k] = task.get_reward(physics)
    next_states[k] = np.concatenate([physics.data.qpos, physics.data.qvel])
  if every:
    return next_states, rewards.reshape(partition.n_sets, m)
  return next_states, rewards


def _backup(model: FuzzyModel, theta: np.ndarray, gamma: float, i: int, j: int) -> float:
  r = i * model.n_actions + j
  q = [0.0] * model.n_actions
  for p in range(model.indptr[r], model.indptr[r + 1]):
    for a in range(model.n_actions):
      q[a] += model.degrees[p] * theta[model.indices[p], a]
  return model.rewards[i, j] + gamma * max(q)


def _factored_backup(model: FuzzyModel, theta: np.ndarray, gamma: float, i: int, j: int) -> float:
  """The backup of a factored model, its 2**D memberships multiplied out one by one."""
  r = i * model.n_actions + j
  shape, strides = model.partition.shape, model.partition.strides
  q = [0.0] * model.n_actions
  for corner in range(2 ** len(shape)):
    weight, index = 1.0, 0
    for d in range(len(shape)):
      low, t = int(model.lower[r, d]), float(model.upper[r, d])
      upper = (corner >> d) & 1
      weight *= t if upper else 1.0 - t
      index += ((low + 1) % shape[d] if upper else low) * int(strides[d])
    if weight != 0.0:  # The CSR keeps only the non-zero memberships.
      for a in range(model.n_actions):
        q[a] += weight * theta[index, a]
  return model.rewards[i, j] + gamma * max(q)


def _any_backup(model, theta, gamma, i, j):
  if model.layout == "factored":
    return _factored_backup(model, theta, gamma, i, j)
  return _backup(model, theta, gamma, i, j)


def serial_sweep(model: FuzzyModel, theta: np.ndarray, gamma: float) -> float:
  """Algorithm 2, one sweep in place; returns the inf-norm change."""
  delta = 0.0
  for i in range(model.n_sets):
    for j in range(model.n_actions):
      new = _any_backup(model, theta, gamma, i, j)
      delta = max(delta, abs(new - theta[i, j]))
      theta[i, j] = new
  return delta


def parallel_sweep(model: FuzzyModel, theta: np.ndarray, gamma: float) -> np.ndarray:
  """Algorithm 1, one sweep: returns T(theta) as a new array."""
  return np.array(
    [
      [_any_backup(model, theta, gamma, i, j) for j in range(model.n_actions)]
      for i in range(model.n_sets)
    ]
  )


def protocol_returns(saved, kind: str, seeds) -> list[tuple[float, int]]:
  """The evaluation protocol written out: (return, control steps) of one episode per seed.

  A fresh environment per seed (task_kwargs random = seed), the policy on (qpos, qvel) read
  from the physics at every one of the environment's own control steps, and the
  undiscounted sum of its rewards to the episode's end (summed as numpy sums an array).
  """
  from fqi_mujoco.problems import environments

  policy = saved.policy(kind)
  out = []
  for seed in seeds:
    env = environments.load(
      saved.domain, saved.task, task_kwargs={**saved.task_kwargs, "random": seed}
    )
    time_step, rewards = env.reset(), []
    while not time_step.last():
      x = np.concatenate([env.physics.data.qpos, env.physics.data.qvel])
      time_step = env.step(policy(x))
      rewards.append(time_step.reward)
    # Summed as numpy sums an array (pairwise), as the library's Trajectory does.
    out.append((float(np.sum(rewards)), len(rewards)))
  return out


class DistanceRecorder:
  """The slow twin of `convergence.StepRecorder`: a q_iteration callback that records
  ||theta_l - theta*||_inf in float64 for a known theta*."""

  def __init__(self, theta_star: np.ndarray):
    self._theta_star = np.asarray(theta_star, dtype=np.float64)
    self.distances: list[float] = []

  def __call__(self, iteration: int, theta: np.ndarray) -> None:
    del iteration
    self.distances.append(float(np.abs(theta - self._theta_star).max()))
