"""Algorithm 1 on Ray: the cores split into blocks, each block's transitions built and kept
on the Ray worker that owns it, theta exchanged once an iteration through the object store.

Algorithm 1 is a Jacobi iteration: theta_{l+1} = P T F(theta_l) updates every core from
the last iterate alone, so a block of cores needs nothing of the others' but theta_l.
Each iteration the driver puts theta_l in the object store once; every worker reads it
(shared memory on one node, a copy over the network on another), sweeps its own rows with
the same compiled backup as the local parallel sweep (`sweeps.block_kernel`), and returns
them with their largest change. The driver stacks the rows in order. Each entry is the
same sequence of floating-point operations as the local sweep's, so the iterates, the
stopping iteration and theta* equal the local parallel solve's to the last bit (tested).

Algorithm 2, the serial sweep, stays local: each of its updates reads the ones before it
in the same sweep, so a block cannot start before the block ahead of it has finished, and
splitting it across machines would only add the exchange to a sequential loop. (A block
Gauss-Seidel variant, Jacobi between blocks and in place within one, would also converge,
since each block update is a gamma-contraction in the sup norm, but it is a third
algorithm with its own iterates; it is not offered here.)

The model is never held by the driver: a block is built by its worker from the same
chunks a local build makes (`ray_engine`), so the blocks are the local model's slices.
"""

from collections.abc import Callable
import dataclasses
import math
import time
from typing import Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm import builder, model_rewards, representable, sweeps
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.algorithm.q_iteration import (
  DEFAULT_EPS,
  DEFAULT_MAX_ITERATIONS,
  Algorithm,
  IterationLog,
  QIterationResult,
  Status,
)
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.runner import ray_engine

__all__ = ["RaySolve", "block_rows", "sample_blocks", "solve"]


def block_rows(n_sets: int, n_actions: int, blocks: int, chunk_size: int) -> list[tuple[int, int]]:
  """[first, stop) rows of up to `blocks` blocks of whole rows covering 0..n_sets, each
  starting at a multiple of the build's chunk (so its worker builds the local chunks)."""
  unit = math.lcm(chunk_size, n_actions) // n_actions  # Rows per chunk-aligned unit.
  per = math.ceil(math.ceil(n_sets / unit) / max(1, blocks)) * unit
  return [(a, min(n_sets, a + per)) for a in range(0, n_sets, per)]


class _Block:
  """A Ray actor: one block of rows, its transitions built here and kept here."""

  def __init__(
    self,
    make_env: Callable[[], control.Environment],
    partition: ProductPartition,
    actions: np.ndarray,
    rows: tuple[int, int],
    action_repeat: int,
    rewards: model_rewards.RewardFunction | None,
    chunk_size: int,
    layout: str,
  ):
    n_actions = len(actions)
    first, stop = rows
    start_s = time.perf_counter()
    block = ray_engine._block(
      make_env,
      partition,
      actions,
      first * n_actions,
      stop * n_actions,
      action_repeat,
      rewards,
      chunk_size,
      layout,
    )
    self.build_s = time.perf_counter() - start_s
    self.first, self.rewards = first, block.rewards.reshape(stop - first, n_actions)
    if layout == "factored":
      assert block.lower is not None and block.upper is not None
      geometry = np.array([partition.shape, partition.strides], dtype=np.int64)
      self.arrays: tuple[np.ndarray, ...] = (block.lower, block.upper, geometry)
    else:
      assert block.indptr is not None and block.indices is not None
      assert block.degrees is not None
      self.arrays = (block.indptr, block.indices, block.degrees)
    self.outside = block.outside
    self.kernel = sweeps.block_kernel(n_actions, layout, partition.ndim)
    self.out = np.empty_like(self.rewards)
    # The rewards and memberships the sweeps read (the partition's geometry aside).
    held = self.arrays[:2] if layout == "factored" else self.arrays
    self.nbytes = self.rewards.nbytes + sum(a.nbytes for a in held)
    # The theta each sweep gets from the object store is read-only, a type of its own to
    # numba: compiled (or loaded from its cache) here, not inside the first timed sweep.
    warm = np.zeros((partition.n_sets, n_actions))
    warm.flags.writeable = False
    with sweeps.vectorised():
      self.kernel(warm, self.out, self.rewards, 0.5, *self.arrays, self.first)

  def facts(self) -> dict[str, Any]:
    """Its build's seconds, its bytes, and its next states outside the bounds."""
    return {"build_s": self.build_s, "bytes": self.nbytes, "outside": self.outside}

  def sweep(self, theta: np.ndarray, gamma: float) -> tuple[np.ndarray, float]:
    """Its rows of T(theta), and their largest change."""
    delta = self.kernel(theta, self.out, self.rewards, gamma, *self.arrays, self.first)
    return self.out, float(delta)

  def timed_sweep(self, theta: np.ndarray, gamma: float) -> tuple[np.ndarray, float]:
    """Its rows of T(theta), and the seconds of the sweep alone, timed here."""
    start = time.perf_counter()
    self.kernel(theta, self.out, self.rewards, gamma, *self.arrays, self.first)
    return self.out, time.perf_counter() - start


@dataclasses.dataclass(frozen=True)
class RaySolve:
  """A solve on Ray: the result, and what the exchange cost.

  Attributes:
    result: as `q_iteration.q_iteration`'s (algorithm parallel).
    blocks: the [first, stop) rows of each worker's block.
    block_bytes: each block's transitions and rewards, held by its worker.
    bytes_per_iteration: theta put once and read by every worker, and the rows returned:
      (workers + 1) x N x M x 8 through the object store.
    build_s: the wall seconds until every block was built.
    iterations_per_s: sweeps a second, exchange included.
    clipped: (D,) the fraction of next states outside each dimension's bounds.
  """

  result: QIterationResult
  blocks: tuple[tuple[int, int], ...]
  block_bytes: tuple[int, ...]
  bytes_per_iteration: int
  build_s: float
  iterations_per_s: float
  clipped: np.ndarray


def solve(
  make_env: Callable[[], control.Environment],
  partition: ProductPartition,
  actions: np.ndarray,
  *,
  gamma: float,
  blocks: int,
  eps: float = DEFAULT_EPS,
  max_iterations: int = DEFAULT_MAX_ITERATIONS,
  action_repeat: int = 1,
  rewards: model_rewards.RewardFunction | None = None,
  chunk_size: int = builder.DEFAULT_CHUNK,
  layout: str = "csr",
  cpus_per_block: float = 1.0,
) -> RaySolve:
  """Builds the model in `blocks` Ray actors and runs Algorithm 1 across them.

  Ray must be initialised (`ray.init`, or a cluster's address). theta starts at zero, as
  the local solve's default.

  Args:
    make_env: makes the environment (a picklable factory: each worker calls it).
    blocks: how many workers (actors), each owning a block of whole rows.
    cpus_per_block: Ray CPUs each actor reserves (its sweep uses numba's threads).
    The rest: as `builder.build_model` and `q_iteration.q_iteration`.

  Raises:
    ValidationError: a bad argument, naming it (checked before any worker starts).
  """
  import ray  # noqa: PLC0415  # The optional extra.

  blocks = validation.integer("blocks", blocks, low=1)
  gamma = validation.discount("gamma", gamma)
  eps = float(validation.number("eps", eps, above=0, finite=True))
  max_iterations = validation.integer("max_iterations", max_iterations, low=1)
  if not ray.is_initialized():
    raise ValidationError("ray is not initialised: call ray.init() (or give a cluster's address)")
  env = make_env()
  actions = builder.check_build(
    env, partition, actions, action_repeat=action_repeat, chunk_size=chunk_size, layout=layout
  )
  representable.reset_for_building(env)
  n_sets, n_actions = partition.n_sets, len(actions)
  rows = block_rows(n_sets, n_actions, blocks, chunk_size)
  actor: Any = ray.remote(num_cpus=cpus_per_block)(_Block)  # Ray's types do not follow it.
  start = time.perf_counter()
  workers: list[Any] = [
    actor.remote(make_env, partition, actions, r, action_repeat, rewards, chunk_size, layout)
    for r in rows
  ]
  facts = ray.get([w.facts.remote() for w in workers])
  build_s = time.perf_counter() - start
  theta = np.zeros((n_sets, n_actions))
  log, status = [], Status.MAX_ITERATIONS
  start = time.perf_counter()
  for iteration in range(1, max_iterations + 1):
    shared = ray.put(theta)  # Once an iteration; every worker reads this one object.
    parts = ray.get([w.sweep.remote(shared, gamma) for w in workers])
    theta = np.concatenate([out for out, _ in parts])
    delta = max(d for _, d in parts)
    log.append(IterationLog(iteration, delta, time.perf_counter() - start))
    if delta <= eps:
      status = Status.CONVERGED
      break
  for w in workers:
    ray.kill(w)
  result = QIterationResult(
    theta=theta,
    algorithm=Algorithm.PARALLEL,
    status=status,
    iterations=len(log),
    log=tuple(log),
    gamma=gamma,
    eps=eps,
  )
  outside = np.sum([f["outside"] for f in facts], axis=0)
  return RaySolve(
    result=result,
    blocks=tuple(rows),
    block_bytes=tuple(int(f["bytes"]) for f in facts),
    bytes_per_iteration=(len(rows) + 1) * theta.nbytes,
    build_s=build_s,
    iterations_per_s=len(log) / max(result.solve_seconds, 1e-12),
    clipped=outside / (n_sets * n_actions),
  )


def sample_blocks(
  make_env: Callable[[], control.Environment],
  partition: ProductPartition,
  actions: np.ndarray,
  *,
  blocks: int,
  sample: int,
  gamma: float,
  sweeps: int = 5,
  chunk_size: int = builder.DEFAULT_CHUNK,
  layout: str = "factored",
) -> list[dict[str, Any]]:
  """Builds `sample` of the `blocks` blocks a solve of this grid would make, and times them.

  For a grid too large to solve here: its per-block rates, measured as a cluster's workers
  would meet them. The sampled blocks are full-size ones (the last block may be shorter)
  evenly spread over the rows, one Ray actor each, all at once (they share this machine's
  memory bandwidth as a node's workers would), each built as `solve` builds it, then swept
  `sweeps` times against one full-size theta put in the object store (so its reads span the
  whole grid's theta), every round as `solve`'s: all blocks' sweeps and their rows'
  return. Ray must be initialised.

  Returns:
    One dict per sampled block: rows [first, stop), transitions, build_s, bytes (what it
    holds), sweep_s (each round's sweep of this block alone, timed in its actor) and
    round_s (each round's seconds seen from the driver, the same for every block).

  Raises:
    ValidationError: a bad argument, naming it.
  """
  import ray  # noqa: PLC0415  # The optional extra.

  blocks = validation.integer("blocks", blocks, low=1)
  sample = validation.integer("sample", sample, low=1)
  if sample > blocks:
    raise ValidationError(f"sample must be at most blocks ({blocks}), got {sample}")
  gamma = validation.discount("gamma", gamma)
  sweeps = validation.integer("sweeps", sweeps, low=1)
  if not ray.is_initialized():
    raise ValidationError("ray is not initialised: call ray.init() (or give a cluster's address)")
  env = make_env()
  actions = builder.check_build(
    env, partition, actions, action_repeat=1, chunk_size=chunk_size, layout=layout
  )
  representable.reset_for_building(env)
  rows = block_rows(partition.n_sets, len(actions), blocks, chunk_size)
  full = [i for i, (a, b) in enumerate(rows) if b - a == rows[0][1] - rows[0][0]]
  if sample > len(full):
    raise ValidationError(
      f"sample must be at most the grid's {len(full)} full-size blocks, got {sample}"
    )
  picked = [full[int(round(k))] for k in np.linspace(0, len(full) - 1, sample)]
  actor: Any = ray.remote(num_cpus=1)(_Block)  # Ray's types do not follow it.
  workers = [
    actor.remote(make_env, partition, actions, rows[i], 1, None, chunk_size, layout) for i in picked
  ]
  facts = ray.get([w.facts.remote() for w in workers])
  # Values of theta's scale, so that the max over actions branches as in a real sweep.
  theta = np.random.default_rng(0).uniform(-1 / (1 - gamma), 0, (partition.n_sets, len(actions)))
  shared = ray.put(theta)
  del theta
  rounds: list[float] = []
  timed: list[list[float]] = [[] for _ in workers]
  for _ in range(sweeps):
    start = time.perf_counter()
    parts = ray.get([w.timed_sweep.remote(shared, gamma) for w in workers])
    rounds.append(time.perf_counter() - start)
    for seconds, (_, s) in zip(timed, parts):
      seconds.append(s)
  for w in workers:
    ray.kill(w)
  return [
    {
      "rows": list(rows[i]),
      "transitions": (rows[i][1] - rows[i][0]) * len(actions),
      "build_s": f["build_s"],
      "bytes": int(f["bytes"]),
      "sweep_s": seconds,
      "round_s": rounds,
    }
    for i, f, seconds in zip(picked, facts, timed)
  ]
