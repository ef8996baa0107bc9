"""Problems: a (domain, task) plus how to discretise it, registered by name.

A problem fixes everything fuzzy Q-iteration needs beyond the task: the partition (sizes,
velocity bounds and spacing per dimension; the dimensions themselves come from the
physics, `algorithm.physics_partition`), the discrete actions, gamma, the model's control
period as a whole number of the environment's control steps, and the solver. Override any
field with `dataclasses.replace` or `Problem.with_overrides`.
"""

from collections.abc import Mapping, Sequence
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
from fqi_mujoco.experiments import environments, paper_setup
from fqi_mujoco.experiments.success import Success

__all__ = ["Problem", "PROBLEMS", "get", "named", "names"]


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
    domain, task: the environment (ours or dm_control's suite).
    sizes: cores per state dimension, qpos then qvel in joint order.
    velocity_bounds: +-bound per qvel entry (rad/s or m/s), one number for all or one each.
    spacing: even or packed cores, for all dimensions or one each.
    position_bounds: (joint, (low, high)) for slides without a range, or to override one.
    cores: (dimension, cores) given explicitly (the paper's hand-placed ones).
    action_levels: levels per actuator from its minimum to its maximum (3: {min, 0, max}).
    action_repeat: the model's control period, in the environment's control steps.
    gamma: discount of the model (per model period).
    algorithm, eps, max_iterations: the solver and its stop rule.
    task_kwargs: passed to the task (as a tuple of pairs, so the problem stays hashable).
    target: the mean return over 10 episodes the defaults are meant to reach.
    budget_s: the time the defaults should build and solve in on 2 cores.
    success: what a successful run is (`success.Success`), written before any result:
      the robustness scores and the arm's benchmark successes count it.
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

  @property
  def name(self) -> str:
    return f"{self.domain}/{self.task}"

  def settings(self) -> dict[str, Any]:
    """Every field, as JSON can hold it (enums by value, tuples as lists, inf as a string)."""
    out = {f.name: _jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}
    out["success"] = None if self.success is None else self.success.description()
    return out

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


def arm_problem(
  angle_cores_deg: Sequence[float] = paper_setup.ANGLE_CORES_DEG,
  velocity_cores_deg: Sequence[float] = paper_setup.VELOCITY_CORES_DEG,
  *,
  angle_option: str = "angle_cores_deg",
  velocity_option: str = "velocity_cores_deg",
) -> Problem:
  """The arm's problem with these cores (default: the paper's, Section VI)."""
  cores = paper_setup.arm_cores(
    angle_cores_deg, velocity_cores_deg, angle_option=angle_option, velocity_option=velocity_option
  )
  return Problem(
    paper_setup.DOMAIN,
    paper_setup.TASK,
    sizes=tuple(len(c) for _, c in cores),
    velocity_bounds=2 * np.pi,
    cores=cores,
    gamma=paper_setup.GAMMA,
    target=None,
    success=Success("goal_box"),
  )


def _cartpole(task: str, *, target: float) -> Problem:
  """Cartpole's tasks share the physics and the partition (and so one model)."""
  return Problem(
    "cartpole",
    task,
    sizes=(11, 31, 11, 21),
    velocity_bounds=(5.0, 15.0),
    spacing=Spacing.PACKED,
    action_repeat=5,
    gamma=0.99,
    target=target,
    budget_s=180,
    success=Success("pole_and_rails", angle_deg=12.0, pole="hinge_1", cart="slider"),
  )


PROBLEMS: Mapping[tuple[str, str], Problem] = {
  (p.domain, p.task): p
  for p in (
    arm_problem(),
    Problem(
      "pendulum",
      "swingup",
      sizes=(151, 151),
      velocity_bounds=12.0,
      gamma=0.99,
      target=850,
      budget_s=60,
      success=Success("upright", angle_deg=30.0, pole="hinge"),
    ),
    _cartpole("balance", target=980),
    _cartpole("swingup", target=840),
    Problem(
      "point_mass",
      "easy",
      sizes=(21, 21, 9, 9),
      velocity_bounds=0.1,
      action_repeat=5,
      gamma=0.99,
      target=880,
      budget_s=180,
    ),
    Problem(
      "acrobot",
      "swingup",
      sizes=(31, 31, 21, 21),
      velocity_bounds=(12.0, 24.0),
      action_repeat=5,
      gamma=0.98,
      target=300,
      budget_s=900,
    ),
  )
}


def names() -> list[str]:
  """The registered problems, as "domain/task"."""
  return [p.name for p in PROBLEMS.values()]


def named(name: str) -> Problem:
  """The registered problem "domain/task" (`get`, by its name).

  Raises:
    ValidationError: a name that is not DOMAIN/TASK, or no problem registered for it.
  """
  if not isinstance(name, str) or name.count("/") != 1:
    raise ValidationError(f"problem must be DOMAIN/TASK, one of {names()}, got {name!r}")
  domain, task = name.split("/")
  return get(domain, task)


def get(domain: str, task: str) -> Problem:
  """The registered problem of (domain, task).

  Raises:
    ValidationError: none is registered (the message lists those that are, and how to
      solve another task).
  """
  if (domain, task) not in PROBLEMS:
    raise ValidationError(
      f"no problem is registered for {domain}/{task}; registered: {names()}; for another "
      f"task give its partition (--sizes and --velocity-bounds), an ad-hoc problem"
    )
  return PROBLEMS[(domain, task)]


def ad_hoc(
  domain: str, task: str, *, sizes: Sequence[int], velocity_bounds: float | Sequence[float]
) -> Problem:
  """An unregistered (domain, task) with the given partition and the defaults of the rest.

  Its environment is made (and so checked) here, and the partition read from its physics,
  so a task that does not exist, or sizes that do not fit its state, are refused at once;
  `builder.build_model` then applies its own refusals (activation state, mocap bodies,
  model changes between episodes).

  Raises:
    ValidationError: an unknown domain or task, or a partition that does not fit.
  """
  problem = Problem(domain, task, sizes=(), velocity_bounds=0.0)
  problem = dataclasses.replace(problem, sizes=tuple(int(s) for s in sizes))
  problem = problem.with_overrides(velocity_bounds=velocity_bounds)
  problem.partition(problem.environment())
  return problem
