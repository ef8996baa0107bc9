"""f(x_i, u_j) and rho(x_i, u_j) for a block of transitions, rolled out with `mujoco.rollout`.

The rollouts do what `control.Environment.step` does, control step by control step: the
action held for the environment's physics steps, then the task's post-step normalisation
(`BatchTask.normalize_states`, the arm's angle wrap and velocity saturation), `action_repeat`
times, then the reward of the last step.
"""

from collections.abc import Callable
import dataclasses
import os

from dm_control.rl import control
import mujoco
from mujoco import rollout
import numpy as np

from fqi_mujoco.algorithm import durations, state
from fqi_mujoco.algorithm.batch_task import BatchTask
from fqi_mujoco.algorithm.model_rewards import RewardFunction, batch_rewards
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.errors import ValidationError

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

DEFAULT_CHUNK = 1 << 16  # Transitions per rollout call: bounds the intermediates' memory.


# How a model keeps its next states' memberships: "csr", every non-zero (set, degree) pair
# and the next states themselves; "factored", per dimension only the lower core and the
# upper core's degree (the memberships multiplied out as they are used), no next states.
LAYOUTS = ("csr", "factored")


def check_layout(layout: str) -> str:
  """Refuses an unknown layout.

  Raises:
    ValidationError: layout is not one of LAYOUTS.
  """
  if layout not in LAYOUTS:
    raise ValidationError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
  return layout


@dataclasses.dataclass(frozen=True, eq=False)
class Block:
  """Transitions start..stop-1 of a model: their rewards and next states' memberships.

  A "csr" block holds next_states, indptr, indices and degrees; a "factored" one lower
  and upper (`ProductPartition.factored_memberships`). `outside` counts, per dimension,
  the next states outside the bounds (saturated by the memberships).
  """

  start: int
  stop: int
  rewards: np.ndarray
  outside: np.ndarray
  next_states: np.ndarray | None = None
  indptr: np.ndarray | None = None
  indices: np.ndarray | None = None
  degrees: np.ndarray | None = None
  lower: np.ndarray | None = None
  upper: np.ndarray | None = None


def outside_counts(partition: ProductPartition, states: np.ndarray) -> np.ndarray:
  """(D,) int64: per bounded dimension, how many of the (n, D) states leave its cores."""
  out = np.zeros(partition.ndim, dtype=np.int64)
  for d, dim in enumerate(partition.dimensions):
    if not dim.cyclic:
      x = states[:, d]
      out[d] = int(np.count_nonzero((x < dim.cores[0]) | (x > dim.cores[-1])))
  return out


def compress_memberships(
  indices: np.ndarray, degrees: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """Drops zero degrees of (n, K) sparse memberships: returns indptr, indices, degrees (CSR)."""
  keep = degrees != 0.0
  indptr = np.zeros(len(degrees) + 1, dtype=np.int64)
  np.cumsum(keep.sum(axis=1), out=indptr[1:])
  return indptr, indices[keep].astype(np.int32), degrees[keep]


def concatenate_compressed(
  parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """One CSR from consecutive CSRs."""
  counts = np.concatenate([np.diff(p[0]) for p in parts])
  indptr = np.zeros(len(counts) + 1, dtype=np.int64)
  np.cumsum(counts, out=indptr[1:])
  return indptr, np.concatenate([p[1] for p in parts]), np.concatenate([p[2] for p in parts])


def build_block(
  env: control.Environment,
  partition: ProductPartition,
  actions: np.ndarray,
  start: int,
  stop: int,
  *,
  action_repeat: int = 1,
  rewards: RewardFunction | None = None,
  n_threads: int | None = None,
  chunk_size: int = DEFAULT_CHUNK,
  layout: str = "csr",
  progress: Callable[[int, int], object] | None = None,
) -> Block:
  """Transitions start..stop-1 (r = i * M + j), in chunks of chunk_size from `start`.

  The part of `builder.build_model` that a distributed build runs on each worker: blocks
  whose bounds are multiples of chunk_size see exactly the chunks a local build does, so
  their assembly is bit-identical to it. env must already be reset for building
  (`representable.reset_for_building`), and the arguments checked (`builder.check_build`).
  """
  physics, task = env.physics, env.task
  n_threads = n_threads or len(os.sched_getaffinity(0))
  model = state.raw_model(physics.model)
  n_actions = len(actions)
  factored = check_layout(layout) == "factored"
  reward = np.empty(stop - start)
  outside = np.zeros(partition.ndim, dtype=np.int64)
  if factored:
    lower = np.empty((stop - start, partition.ndim), dtype=np.int32)
    upper = np.empty((stop - start, partition.ndim))
  else:
    next_states = np.empty((stop - start, partition.ndim))
  parts = []  # Compressed memberships of each chunk, so the (n, 2**D) arrays stay small.
  datas = [mujoco.MjData(model) for _ in range(n_threads)]
  # A task that normalises after each step (BatchTask) is rolled out one control step at a
  # time, normalised in between. Any other task's after_step changes nothing, so its
  # repeats are one rollout, which keeps MuJoCo's warm start across them exactly as env.step
  # does (each rollout call starts from a zero warm start, which matters only where
  # constraints are active; the arm has none).
  normalises = isinstance(task, BatchTask)
  calls, steps = (action_repeat, 1) if normalises else (1, action_repeat)
  with rollout.Rollout(nthread=n_threads) as pool:
    for first in range(start, stop, chunk_size):
      rows = np.arange(first, min(first + chunk_size, stop))
      states = partition.cores[rows // n_actions]
      controls = actions[rows % n_actions]
      nxt = states
      for _ in range(calls):
        nxt = _control_steps(env, pool, datas, nxt, controls, steps, rows, partition, actions)
      local = rows - start
      reward[local] = batch_rewards(physics, task, rewards, states, controls, nxt)
      outside += outside_counts(partition, nxt)
      if factored:
        lower[local], upper[local] = partition.factored_memberships(nxt)
      else:
        next_states[local] = nxt
        memberships = partition.memberships(nxt)
        parts.append(compress_memberships(memberships.indices, memberships.degrees))
      if progress is not None:
        progress(int(rows[-1]) + 1, stop)
  if factored:
    return Block(start, stop, reward, outside, lower=lower, upper=upper)
  indptr, indices, degrees = concatenate_compressed(parts)
  return Block(start, stop, reward, outside, next_states, indptr, indices, degrees)


def _control_steps(
  env: control.Environment,
  pool: rollout.Rollout,
  datas: list[mujoco.MjData],
  states: np.ndarray,
  controls: np.ndarray,
  n_control_steps: int,
  rows: np.ndarray,
  partition: ProductPartition,
  actions: np.ndarray,
) -> np.ndarray:
  """(n, D) states after n control steps of env under (n, nu) controls, as env.step leaves them.

  The steps are one rollout, so MuJoCo's warm start carries over between their physics
  steps as in `physics.step(n)`; then the task's normalisation, as its after_step does.
  """
  model = state.raw_model(env.physics.model)
  nstep = durations.n_substeps(env) * n_control_steps
  period = nstep * env.physics.timestep()
  time_slice = state.component_slice(model, state.FULL_PHYSICS, int(mujoco.mjtState.mjSTATE_TIME))
  initial = state.full_states(model, states)
  out, _ = pool.rollout(model, datas, initial, controls[:, None, :], nstep=nstep)
  raw = state.qpos_qvel_of(model, out[:, -1])
  # MuJoCo resets a diverging simulation (bad qacc) to its initial state, time 0: a
  # trajectory whose clock did not advance over the whole period diverged.
  elapsed = out[:, -1, time_slice][:, 0]
  bad = ~np.isfinite(raw).all(axis=1) | (np.abs(elapsed - period) > 1e-9 * period)
  if bad.any():
    k = int(np.argmax(bad))
    r = int(rows[k])
    raise ValidationError(
      f"diverged (non-finite or reset by MuJoCo) next state from core {r // len(actions)} "
      f"{partition.cores[r // len(actions)]} under action {r % len(actions)} "
      f"{actions[r % len(actions)]}: {raw[k]}"
    )
  if isinstance(env.task, BatchTask):
    return np.asarray(env.task.normalize_states(raw), dtype=float)
  return raw
