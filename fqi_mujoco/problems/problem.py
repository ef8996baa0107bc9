"""A problem: a (domain, task) and everything the project knows about it, in one place.

A problem fixes everything fuzzy Q-iteration needs beyond the task: the partition (sizes,
velocity bounds and spacing per dimension; the dimensions themselves come from the
physics, `algorithm.physics_partition`), the discrete actions, gamma, the model's control
period as a whole number of the environment's control steps, and the solver. It also
carries what every other part reads of the task: its evaluation protocol (`protocol`),
its success rule, the planning goal of the model-based entries, the settings an entry
takes on it (`presets`) and its Gymnasium id. Override any field with
`dataclasses.replace` or `Problem.with_overrides`.
"""

from collections.abc import Callable, Sequence
import dataclasses
import enum
from typing import Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm import q_iteration
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.algorithm.physics_partition import Spacing, partition_from_physics
from fqi_mujoco.algorithm.q_iteration import Algorithm
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import environments
from fqi_mujoco.problems.goals import Goal
from fqi_mujoco.problems.protocol import Protocol, Run
from fqi_mujoco.problems.success import Success
from fqi_mujoco.problems.suite_rewards import BatchRewards

__all__ = ["Problem"]


def _jsonable(value: Any) -> Any:
  if isinstance(value, enum.Enum):
    return value.value
  if isinstance(value, (tuple, list)):
    return [_jsonable(v) for v in value]
  if isinstance(value, float) and not np.isfinite(value):
    return str(value)
  return value


@dataclasses.dataclass(frozen=True)
class Problem:
  """How to solve one (domain, task) with fuzzy Q-iteration.

  Attributes:
    domain: the environment's domain (ours or dm_control's suite).
    task: the domain's task.
    sizes: cores per state dimension, qpos then qvel in joint order.
    velocity_bounds: +-bound per qvel entry (rad/s or m/s), one number for all or one each.
    spacing: even or packed cores, for all dimensions or one each.
    position_bounds: (joint, (low, high)) for slides without a range, or to override one.
    cores: (dimension, cores) given explicitly (the paper's hand-placed ones).
    action_levels: levels per actuator from its minimum to its maximum (3: {min, 0, max}).
    action_repeat: the model's control period, in the environment's control steps.
    gamma: discount of the model (per model period).
    algorithm: the solver (serial or parallel fuzzy Q-iteration).
    eps: its stop rule: the inf-norm change of theta at most eps.
    max_iterations: its stop rule's limit on sweeps.
    task_kwargs: passed to the task, as (name, value) pairs.
    target: the mean return over 10 episodes the defaults are meant to reach.
    budget_s: the time the defaults should build and solve in on 2 cores.
    success: what a successful run is (`success.Success`), written before any result:
      the robustness scores and the arm's benchmark successes count it.
    protocol: how its runs are chosen, started and scored (`protocol.Protocol`).
    goal: the planning goal of the model-based entries (`goals.Goal`; `goals.ARM`, ...);
      None: none, and LQR and the planners' goal costs refuse the problem.
    rewards: env -> the task's reward for a batch of transitions, bit-equal to its
      get_reward (`suite_rewards.cartpole`, ...); None: the model builder calls get_reward
      once per transition.
    presets: (entry, settings) pairs: what an entry takes on this problem beyond its
      defaults (SAC's hyperparameters), chosen by the entry's tuning sweep.
    gym_id: its Gymnasium id ("fqi_mujoco/CartpoleBalance-v0"), None for none.
  """

  domain: str
  task: str
  sizes: tuple[int, ...]
  velocity_bounds: float | tuple[float, ...]
  spacing: Spacing | tuple[Spacing, ...] = Spacing.EVEN
  position_bounds: tuple[tuple[str, tuple[float, float]], ...] = ()
  cores: tuple[tuple[str, tuple[float, ...]], ...] = ()
  action_levels: int = 3
  action_repeat: int = 1
  gamma: float = 0.99
  algorithm: Algorithm = Algorithm.SERIAL
  eps: float = q_iteration.DEFAULT_EPS
  max_iterations: int = q_iteration.DEFAULT_MAX_ITERATIONS
  task_kwargs: tuple[tuple[str, Any], ...] = ()
  target: float | None = None
  budget_s: float | None = None
  success: Success | None = None
  protocol: Protocol = Protocol()
  goal: Goal | None = None
  rewards: Callable[[control.Environment], BatchRewards] | None = None
  presets: tuple[tuple[str, Any], ...] = ()
  gym_id: str | None = None

  @property
  def name(self) -> str:
    return f"{self.domain}/{self.task}"

  def settings(self) -> dict[str, Any]:
    """Every field, as JSON can hold it (enums by value, tuples as lists, inf as a string)."""
    out = {f.name: _jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}
    out["success"] = None if self.success is None else self.success.description()
    out["protocol"] = self.protocol.settings()
    out["goal"] = None if self.goal is None else self.goal.description
    # The batch reward is get_reward for many transitions at once, bit for bit (asserted in
    # tests/problems/test_suite_problems.py): it decides how fast, not what, so no result
    # is keyed on it.
    del out["rewards"]
    out["presets"] = {entry: settings for entry, settings in self.presets}
    return out

  def batch_rewards(self, env: control.Environment) -> BatchRewards | None:
    """The task's batch reward in env (`rewards`), or None where there is none."""
    return None if self.rewards is None else self.rewards(env)

  def preset(self, entry: str) -> dict[str, Any]:
    """The settings `entry` takes on this problem beyond its defaults ({} for none)."""
    return dict(dict(self.presets).get(entry, {}))

  def run_environment(self, run: Run) -> control.Environment:
    """A fresh environment for one run of the protocol: seeded by the run's seed, or, with
    fixed starts, with its time limit the run's duration."""
    if self.protocol.fixed:
      return self.environment(time_limit=self.protocol.seconds)
    return self.environment(random=run.random)

  def steps_per_run(self, env: control.Environment) -> int:
    """How many control steps one run takes (the task's time limit, without fixed starts)."""
    if self.protocol.fixed:
      assert self.protocol.seconds is not None
      return int(round(self.protocol.seconds / env.control_timestep()))
    # dm_control's Environment keeps its step limit but does not expose it.
    return int(env._step_limit)

  def environment(self, **task_kwargs: Any) -> control.Environment:
    """A fresh environment of the problem's task (extra task_kwargs, e.g. random=seed)."""
    return environments.load(
      self.domain, self.task, task_kwargs={**dict(self.task_kwargs), **task_kwargs}
    )

  def partition(self, env: control.Environment) -> ProductPartition:
    """The partition of env's state this problem asks for."""
    return partition_from_physics(
      env.physics,
      sizes=self.sizes,
      velocity_bounds=self.velocity_bounds,
      spacing=self.spacing,
      position_bounds=dict(self.position_bounds),
      cores=dict(self.cores),
    )

  def actions(self, env: control.Environment) -> np.ndarray:
    """(M, n_actuators) the discrete actions: each actuator's levels, all combined."""
    return actions_lib.bound_levels(env.action_spec(), self.action_levels)

  @property
  def n_sets(self) -> int:
    return int(np.prod(self.sizes))

  def with_overrides(
    self,
    *,
    sizes: Sequence[int] | None = None,
    velocity_bounds: float | Sequence[float] | None = None,
    spacing: Spacing | str | Sequence[Spacing | str] | None = None,
    **changes: Any,
  ) -> "Problem":
    """A copy with some fields changed (sizes, bounds and spacing given as plain values)."""
    if sizes is not None:
      changes["sizes"] = tuple(int(s) for s in sizes)
      if len(changes["sizes"]) != len(self.sizes):
        raise ValidationError(
          f"sizes of {self.name} must have {len(self.sizes)} entries (qpos then qvel), "
          f"got {len(changes['sizes'])}"
        )
      changes.setdefault("cores", ())  # Explicit cores belong to the sizes they came with.
    if velocity_bounds is not None:
      if isinstance(velocity_bounds, (int, float)):
        changes["velocity_bounds"] = float(velocity_bounds)
      else:
        changes["velocity_bounds"] = tuple(float(v) for v in velocity_bounds)
    if spacing is not None:
      changes["spacing"] = (
        Spacing(spacing)
        if isinstance(spacing, (str, Spacing))
        else tuple(Spacing(s) for s in spacing)
      )
    try:
      return dataclasses.replace(self, **changes)
    except TypeError as e:
      raise ValidationError(f"unknown problem field: {e}") from None
