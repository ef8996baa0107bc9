"""The distributed model build on Ray: blocks of whole chunks of cores as Ray tasks.

Each task makes its own environment from a picklable factory, resets it for building as
`build_model` does, and builds its block with `fuzzy_model.build_block`; the driver gathers
the blocks in order and assembles them. Block bounds are multiples of the chunk size, so
every chunk holds the rows a local build's chunk holds, and the model is bit-identical to
the local build (tested). Imported only when Ray is asked for.
"""

from collections.abc import Callable
import math

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm import fuzzy_model, representable, state
from fqi_mujoco.algorithm.partition import ProductPartition

__all__ = ["build_model", "block_bounds"]

_CHUNK = 1 << 16  # Transitions per chunk: the local builder's default.


def block_bounds(total: int, blocks: int, chunk_size: int = _CHUNK) -> list[tuple[int, int]]:
  """[start, stop) of up to `blocks` blocks of whole chunks covering 0..total."""
  n_chunks = math.ceil(total / chunk_size)
  per = math.ceil(n_chunks / max(1, blocks))
  return [
    (b * per * chunk_size, min(total, (b + 1) * per * chunk_size))
    for b in range(math.ceil(n_chunks / per))
  ]


def _block(
  make_env: Callable[[], control.Environment],
  partition: ProductPartition,
  actions: np.ndarray,
  start: int,
  stop: int,
  n_substeps: int,
  rewards: fuzzy_model.RewardFunction | None,
) -> fuzzy_model.Block:
  env = make_env()
  representable.reset_for_building(env)
  # One thread: Ray gives each task one CPU and runs as many tasks as there are CPUs.
  return fuzzy_model.build_block(
    env,
    partition,
    actions,
    start,
    stop,
    n_substeps=n_substeps,
    rewards=rewards,
    n_threads=1,
    chunk_size=_CHUNK,
  )


def build_model(
  make_env: Callable[[], control.Environment],
  partition: ProductPartition,
  actions: np.ndarray,
  *,
  chunks: int,
  action_repeat: int = 1,
  rewards: fuzzy_model.RewardFunction | None = None,
) -> fuzzy_model.FuzzyModel:
  """`fuzzy_model.build_model(make_env(), ...)`, its blocks built as Ray tasks.

  Args:
    make_env: makes the environment (it is called once here and once per task).
    chunks: the number of Ray tasks to split the transitions into.
  """
  import ray  # noqa: PLC0415

  env = make_env()
  representable.check_state_is_qpos_qvel(env)
  representable.reset_for_building(env)
  n_substeps = state.n_substeps(env) * action_repeat
  total = partition.n_sets * len(actions)
  remote = ray.remote(_block)
  refs = [
    remote.remote(make_env, partition, actions, a, b, n_substeps, rewards)
    for a, b in block_bounds(total, chunks)
  ]
  blocks = ray.get(refs)
  return fuzzy_model.assemble(
    partition, actions, blocks, n_substeps=n_substeps, action_repeat=action_repeat
  )
