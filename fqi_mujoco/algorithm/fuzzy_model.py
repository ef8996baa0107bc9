"""The model fuzzy Q-iteration needs: f(x_i, u_j) and rho(x_i, u_j) at every core and action.

Built by setting MuJoCo's state to each partition core and stepping each discrete action for
one control period of the environment, in batches through `mujoco.rollout`. The solver
knows only the dm_control and MuJoCo interfaces; the task supplies its own post-step
normalisation and reward through the optional `BatchTask` methods.
"""

from collections.abc import Callable
import dataclasses
import os
from typing import Any
import warnings

from dm_control.rl import control
import mujoco
from mujoco import rollout
import numpy as np

from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm import memory, representable, state
from fqi_mujoco.algorithm.batch_task import BatchTask
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.errors import ValidationError

__all__ = [
  "FuzzyModel",
  "build_model",
  "compress_memberships",
  "clipped_fractions",
  "ClippedStatesWarning",
  "CLIP_WARNING_FRACTION",
  "RewardFunction",
  "relabel_rewards",
  "Block",
  "build_block",
  "assemble",
]

CLIP_WARNING_FRACTION = 0.1  # Warn when more next states than this leave a dimension's bounds.

# rewards(states, actions, next_states) -> (n,): a task's reward for a batch of transitions.
RewardFunction = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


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


def compress_memberships(
  indices: np.ndarray, degrees: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """Drops zero degrees of (n, K) sparse memberships: returns indptr, indices, degrees (CSR)."""
  keep = degrees != 0.0
  indptr = np.zeros(len(degrees) + 1, dtype=np.int64)
  np.cumsum(keep.sum(axis=1), out=indptr[1:])
  return indptr, indices[keep].astype(np.int32), degrees[keep]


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


def build_model(
  env: control.Environment,
  partition: ProductPartition,
  actions: np.ndarray,
  *,
  n_threads: int | None = None,
  chunk_size: int = 1 << 16,
  action_repeat: int = 1,
  rewards: RewardFunction | None = None,
  progress: Callable[[int, int], object] | None = None,
) -> FuzzyModel:
  """Builds the fuzzy Q-iteration model of a dm_control environment.

  The environment is reset first, twice: an episode's set-up may change the model (finger's
  sets its hinge damping), so a model built before any reset would be wrong, and set-ups
  that change the model differently each episode are refused (see `representable`).

  Args:
    env: a dm_control environment whose state is (qpos, qvel): no free or ball joints, no
      activation state, no mocap bodies, the same model every episode; its task sets
      actions as controls (`base.Task.before_step`). It is reset.
    partition: a partition of the D = nq + nv dimensional state.
    actions: (M, n_actuators) discrete actions within env's action spec.
    n_threads: rollout threads, default the usable cores.
    chunk_size: transitions per rollout call; bounds the memory of the intermediates.
    action_repeat: the model's control period in control steps of env: each transition
      holds its action this many of env's periods, and its reward is the task's at the end.
    rewards: rewards(states, actions, next_states) -> (n,), the task's reward for a batch
      of transitions, used instead of the task's own (it must equal get_reward; see
      `fqi_mujoco.experiments.suite_rewards`).
    progress: called as progress(done, total) after each chunk.

  Returns:
    The model, with the fraction of next states clipped at each dimension's bounds (a
    `ClippedStatesWarning` is issued when one exceeds `CLIP_WARNING_FRACTION`).
    Transitions go through `mujoco.rollout`; the task's `normalize_states` and
    `transition_rewards` (see `BatchTask`) are used when it has them, else the state is
    left as is and rewards come from the task's get_reward, one transition at a time.

  Raises:
    ValidationError: bad arguments, a task whose state is more than (qpos, qvel), a model
      too large for this machine's memory, or a non-finite next state (naming the core and
      action).
  """
  physics = env.physics
  representable.check_state_is_qpos_qvel(env)
  if isinstance(action_repeat, bool) or not isinstance(action_repeat, int) or action_repeat < 1:
    raise ValidationError(f"action_repeat must be a positive integer, got {action_repeat!r}")
  dim = state.state_size(physics.model)
  if partition.ndim != dim:
    raise ValidationError(
      f"partition must cover the {dim} state dimensions (nq + nv), got {partition.ndim}"
    )
  actions = actions_lib.check_actions(actions, env.action_spec())
  n_threads = n_threads or len(os.sched_getaffinity(0))
  if not isinstance(chunk_size, int) or chunk_size < 1:
    raise ValidationError(f"chunk_size must be a positive integer, got {chunk_size!r}")
  memory.check_fits(
    memory.model_bytes(partition.n_sets, len(actions), dim),
    what=f"a model of {partition.n_sets:,} sets x {len(actions)} actions",
  )
  representable.reset_for_building(env)
  nstep = state.n_substeps(env) * action_repeat
  total = partition.n_sets * len(actions)
  block = build_block(
    env,
    partition,
    actions,
    0,
    total,
    n_substeps=nstep,
    rewards=rewards,
    n_threads=n_threads,
    chunk_size=chunk_size,
    progress=progress,
  )
  return assemble(partition, actions, [block], n_substeps=nstep, action_repeat=action_repeat)


@dataclasses.dataclass(frozen=True, eq=False)
class Block:
  """Transitions start..stop-1 of a model: their rewards, next states and CSR memberships."""

  start: int
  stop: int
  rewards: np.ndarray
  next_states: np.ndarray
  indptr: np.ndarray
  indices: np.ndarray
  degrees: np.ndarray


def build_block(
  env: control.Environment,
  partition: ProductPartition,
  actions: np.ndarray,
  start: int,
  stop: int,
  *,
  n_substeps: int,
  rewards: RewardFunction | None = None,
  n_threads: int | None = None,
  chunk_size: int = 1 << 16,
  progress: Callable[[int, int], object] | None = None,
) -> Block:
  """Transitions start..stop-1 (r = i * M + j), in chunks of chunk_size from `start`.

  The part of `build_model` that a distributed build runs on each worker: blocks whose
  bounds are multiples of chunk_size see exactly the chunks a local build does, so their
  assembly is bit-identical to it. env must already be reset for building
  (`representable.reset_for_building`).
  """
  physics, task = env.physics, env.task
  n_threads = n_threads or len(os.sched_getaffinity(0))
  period = n_substeps * physics.timestep()
  model = state.raw_model(physics.model)
  n_actions = len(actions)
  time_slice = state.component_slice(model, state.FULL_PHYSICS, int(mujoco.mjtState.mjSTATE_TIME))
  reward = np.empty(stop - start)
  next_states = np.empty((stop - start, partition.ndim))
  parts = []  # Compressed memberships of each chunk, so the (n, 2**D) arrays stay small.
  batch = isinstance(task, BatchTask)
  datas = [mujoco.MjData(model) for _ in range(n_threads)]
  with rollout.Rollout(nthread=n_threads) as pool:
    for first in range(start, stop, chunk_size):
      rows = np.arange(first, min(first + chunk_size, stop))
      states = partition.cores[rows // n_actions]
      controls = actions[rows % n_actions]
      initial = state.full_states(model, states)
      out, _ = pool.rollout(model, datas, initial, controls[:, None, :], nstep=n_substeps)
      raw = state.qpos_qvel_of(model, out[:, -1])
      # MuJoCo resets a diverging simulation (bad qacc) to its initial state, time 0: a
      # trajectory whose clock did not advance over the whole period diverged.
      elapsed = out[:, -1, time_slice][:, 0]
      bad = ~np.isfinite(raw).all(axis=1) | (np.abs(elapsed - period) > 1e-9 * period)
      if bad.any():
        r = int(rows[np.argmax(bad)])
        raise ValidationError(
          f"diverged (non-finite or reset by MuJoCo) next state from core {r // n_actions} "
          f"{partition.cores[r // n_actions]} under action {r % n_actions} "
          f"{actions[r % n_actions]}: {raw[np.argmax(bad)]}"
        )
      nxt = np.asarray(task.normalize_states(raw), dtype=float) if batch else raw
      local = rows - start
      reward[local] = _rewards(physics, task, rewards, states, controls, nxt)
      next_states[local] = nxt
      memberships = partition.memberships(nxt)
      parts.append(compress_memberships(memberships.indices, memberships.degrees))
      if progress is not None:
        progress(int(rows[-1]) + 1, stop)
  indptr, indices, degrees = _concatenate_compressed(parts)
  return Block(start, stop, reward, next_states, indptr, indices, degrees)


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
    indptr, indices, degrees = _concatenate_compressed(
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


def _concatenate_compressed(
  parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """One CSR from the chunks' CSRs."""
  counts = np.concatenate([np.diff(p[0]) for p in parts])
  indptr = np.zeros(len(counts) + 1, dtype=np.int64)
  np.cumsum(counts, out=indptr[1:])
  return indptr, np.concatenate([p[1] for p in parts]), np.concatenate([p[2] for p in parts])


def _rewards(
  physics: Any,
  task: Any,
  rewards: RewardFunction | None,
  states: np.ndarray,
  controls: np.ndarray,
  next_states: np.ndarray,
) -> np.ndarray:
  """The rewards of a batch: the given function, the task's batch method, or get_reward."""
  if rewards is not None:
    out = np.asarray(rewards(states, controls, next_states), dtype=float)
  elif isinstance(task, BatchTask):
    out = np.asarray(task.transition_rewards(states, controls, next_states), dtype=float)
  else:
    return _rewards_one_by_one(physics, task, controls, next_states)
  if out.shape != (len(states),):
    raise ValidationError(f"the batch rewards must have shape ({len(states)},), got {out.shape}")
  return out


def relabel_rewards(
  model: FuzzyModel, env: control.Environment, *, rewards: RewardFunction | None = None
) -> FuzzyModel:
  """The same transitions with the rewards of env's task, which must share the physics.

  Two tasks of one domain that differ only in the reward (cartpole balance and swingup)
  share every next state and membership; only rho is recomputed.
  """
  n = model.n_transitions
  states = model.partition.cores[np.arange(n) // model.n_actions]
  controls = model.actions[np.arange(n) % model.n_actions]
  values = _rewards(env.physics, env.task, rewards, states, controls, model.next_states)
  return dataclasses.replace(model, rewards=values.reshape(model.n_sets, model.n_actions))


def _rewards_one_by_one(
  physics: Any, task: Any, controls: np.ndarray, next_states: np.ndarray
) -> np.ndarray:
  """The task's own get_reward at each next state, with the control that led there."""
  out = np.empty(len(next_states))
  for k, (u, x) in enumerate(zip(controls, next_states)):
    with physics.reset_context():
      state.set_state(physics.model, physics.data, x)
      physics.data.ctrl[:] = u
    out[k] = task.get_reward(physics)
  return out
