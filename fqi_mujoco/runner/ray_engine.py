"""The distributed model build on Ray: blocks of whole chunks of cores as Ray tasks.

Each task makes its own environment from a picklable factory, resets it for building as
`builder.build_model` does, and builds its block with `transitions.build_block`; the driver
gathers the blocks in order and assembles them. Block bounds are multiples of the chunk
size, so every chunk holds the rows a local build's chunk holds, and the model is
bit-identical to the local build with the same chunk size (tested). Imported only when Ray
is asked for.
"""

from collections.abc import Callable
import math

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm import (
  builder,
  durations,
  fuzzy_model,
  model_rewards,
  representable,
  transitions,
)
from fqi_mujoco.algorithm.partition import ProductPartition

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


def block_bounds(total: int, blocks: int, chunk_size: int) -> list[tuple[int, int]]:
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
  action_repeat: int,
  rewards: model_rewards.RewardFunction | None,
  chunk_size: int,
  layout: str = "csr",
) -> transitions.Block:
  env = make_env()
  representable.reset_for_building(env)
  # One thread: Ray gives each task one CPU and runs as many tasks as there are CPUs.
  return transitions.build_block(
    env,
    partition,
    actions,
    start,
    stop,
    action_repeat=action_repeat,
    rewards=rewards,
    n_threads=1,
    chunk_size=chunk_size,
    layout=layout,
  )


def build_model(
  make_env: Callable[[], control.Environment],
  partition: ProductPartition,
  actions: np.ndarray,
  *,
  chunks: int,
  action_repeat: int = 1,
  rewards: model_rewards.RewardFunction | None = None,
  chunk_size: int = builder.DEFAULT_CHUNK,
  layout: str = "csr",
  log: Callable[[str], object] = lambda _: None,
) -> fuzzy_model.FuzzyModel:
  """`builder.build_model(make_env(), ...)`, its blocks built as Ray tasks.

  The same checks as the local build run first, in the driver, before any task starts.

  Args:
    make_env: makes the environment (it is called once here and once per task).
    chunks: the number of Ray tasks to split the transitions into.
    chunk_size: transitions per rollout call; blocks hold whole chunks.
    layout: the model's layout (`builder.build_model`): each task returns its block so.
    log: told how the transitions were split.
  """
  import ray  # noqa: PLC0415

  env = make_env()
  actions = builder.check_build(
    env, partition, actions, action_repeat=action_repeat, chunk_size=chunk_size, layout=layout
  )
  representable.reset_for_building(env)
  total = partition.n_sets * len(actions)
  remote = ray.remote(_block)
  bounds = block_bounds(total, chunks, chunk_size)
  log(f"ray: {total:,} transitions in {len(bounds)} blocks: {bounds}")
  refs = [
    remote.remote(make_env, partition, actions, a, b, action_repeat, rewards, chunk_size, layout)
    for a, b in bounds
  ]
  blocks = ray.get(refs)
  return fuzzy_model.assemble(
    partition,
    actions,
    blocks,
    n_substeps=durations.n_substeps(env) * action_repeat,
    action_repeat=action_repeat,
  )
