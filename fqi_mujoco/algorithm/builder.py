"""Building the model of a dm_control environment: checks first, then the rollouts.

`check_build` is the one place that refuses what the builder cannot represent or this
machine cannot hold; the local build (`build_model`) and the distributed one
(`fqi_mujoco.runner.ray_engine`) both call it before any rollout.
"""

from collections.abc import Callable
import os

from dm_control.rl import control
import mujoco
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm import durations, memory, representable, state
from fqi_mujoco.algorithm.fuzzy_model import FuzzyModel, assemble
from fqi_mujoco.algorithm.model_rewards import RewardFunction
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.algorithm.transitions import DEFAULT_CHUNK, build_block, check_layout
from fqi_mujoco.errors import ValidationError

__all__ = ["build_model", "build_buffer_bytes"]


def check_build(
  env: control.Environment,
  partition: ProductPartition,
  actions: np.ndarray,
  *,
  action_repeat: int,
  chunk_size: int = DEFAULT_CHUNK,
  layout: str = "csr",
) -> np.ndarray:
  """Refuses a build that cannot be represented or would not fit; returns the checked actions.

  Raises:
    ValidationError: a task whose state is more than (qpos, qvel), bad arguments, or a
      model (with its rollout buffers) too large for this machine's memory.
  """
  representable.check_state_is_qpos_qvel(env)
  action_repeat = validation.integer("action_repeat", action_repeat, low=1)
  chunk_size = validation.integer("chunk_size", chunk_size, low=1)
  dim = state.state_size(env.physics.model)
  if partition.ndim != dim:
    raise ValidationError(
      f"partition must cover the {dim} state dimensions (nq + nv), got {partition.ndim}"
    )
  actions = actions_lib.check_actions(actions, env.action_spec())
  steps = durations.n_substeps(env) * action_repeat
  buffer = build_buffer_bytes(env, partition, len(actions), steps, chunk_size)
  check_layout(layout)
  memory.check_fits(
    memory.model_bytes(partition.n_sets, len(actions), dim, layout=layout) + buffer,
    what=f"a model of {partition.n_sets:,} sets x {len(actions)} actions, with its rollouts "
    f"of {steps:,} physics steps,",
    advice="use fewer cores, actions or action repeats",
  )
  return actions


# A chunk's intermediates beside its rollout: its states, controls, next states, rewards
# and memberships, and numpy's temporaries computing them: this many (D,) float64 rows.
_CHUNK_ROWS_OF_D = 16


def build_buffer_bytes(
  env: control.Environment,
  partition: ProductPartition,
  n_actions: int,
  physics_steps: int,
  chunk_size: int = DEFAULT_CHUNK,
) -> int:
  """The bounded buffer a build holds beside the model it fills: the partition's cores
  (N, D) float64; one chunk's rollout, every physics step's full state, (rows, steps,
  nstate) float64 (a task without post-step normalisation rolls all repeats out in one
  call, `transitions`; one that normalises needs only a control step's, so this is its
  upper bound); and the chunk's intermediates. The factored build writes each chunk into
  the model's arrays, so its peak is the model plus this (tested in a child process); the
  CSR build also keeps each chunk's compressed memberships until they are joined."""
  model = state.raw_model(env.physics.model)
  dim = state.state_size(env.physics.model)
  rows = min(chunk_size, partition.n_sets * n_actions)
  rollout = rows * physics_steps * mujoco.mj_stateSize(model, state.FULL_PHYSICS) * 8
  return partition.n_sets * dim * 8 + rollout + rows * _CHUNK_ROWS_OF_D * dim * 8


# The CSR layout's share of the available memory above which a solve builds the factored
# one: the CSR sweep is faster (the serial one about 2x, `docs/performance.md`), the factored
# layout 4x smaller, so it is chosen where the CSR model would crowd the machine.
CSR_SHARE_MAX = 0.5


def choose_layout(n_sets: int, n_actions: int, n_dims: int) -> str:
  """ "csr" where its model takes at most CSR_SHARE_MAX of the available memory, else
  "factored" (whose sweeps give the same bits)."""
  needed = memory.model_bytes(n_sets, n_actions, n_dims, layout="csr")
  return "csr" if needed <= CSR_SHARE_MAX * memory.available_bytes() else "factored"


def build_model(
  env: control.Environment,
  partition: ProductPartition,
  actions: np.ndarray,
  *,
  n_threads: int | None = None,
  chunk_size: int = DEFAULT_CHUNK,
  action_repeat: int = 1,
  rewards: RewardFunction | None = None,
  layout: str = "csr",
  progress: Callable[[int, int], object] | None = None,
) -> FuzzyModel:
  """Builds the fuzzy Q-iteration model of a dm_control environment.

  Sets MuJoCo's state to each core and steps each discrete action for the model's control
  period, in batches through `mujoco.rollout`, exactly as `env.step` would (the task's
  post-step normalisation after every control step). The environment is reset first,
  twice: an episode's set-up may change the model (finger's sets its hinge damping), so a
  model built before any reset would be wrong, and set-ups that change the model
  differently each episode are refused (see `representable`).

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
      `fqi_mujoco.problems.suite_rewards`).
    layout: how the model keeps its memberships (`FuzzyModel`): "csr" (the default, with
      the next states) or "factored" (56 bytes a transition at D = 4 instead of about 227;
      its sweeps give the same bits; no next states, so no `relabel_rewards`).
    progress: called as progress(done, total) after each chunk.

  Returns:
    FuzzyModel: the model, with the fraction of next states clipped at each dimension's
      bounds (a `ClippedStatesWarning` is issued when one exceeds 10%). The task's
      `normalize_states` and `transition_rewards` (see `BatchTask`) are used when it has
      them, else the state is left as is and rewards come from the task's get_reward, one
      transition at a time.

  Raises:
    ValidationError: bad arguments, a task whose state is more than (qpos, qvel), a model
      too large for this machine's memory, or a non-finite next state (naming the core and
      action).
  """
  n_threads = n_threads or len(os.sched_getaffinity(0))
  actions = check_build(
    env,
    partition,
    actions,
    action_repeat=action_repeat,
    chunk_size=chunk_size,
    layout=layout,
  )
  representable.reset_for_building(env)
  total = partition.n_sets * len(actions)
  block = build_block(
    env,
    partition,
    actions,
    0,
    total,
    action_repeat=action_repeat,
    rewards=rewards,
    n_threads=n_threads,
    chunk_size=chunk_size,
    layout=layout,
    progress=progress,
  )
  return assemble(
    partition,
    actions,
    [block],
    n_substeps=durations.n_substeps(env) * action_repeat,
    action_repeat=action_repeat,
  )
