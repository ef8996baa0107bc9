"""The registered problems by name: each task's one registration.

Adding a task is one `register(Problem(...))` (or one entry below): its partition, its
protocol, its success rule, its planning goal, its entries' presets and its Gymnasium id
all live in the registration, and every study, entry and the Gymnasium ids read them from
there.

An installed package adds tasks as it adds entries: an entry point of the group
`fqi_mujoco.problems` names a function that takes no arguments and returns a `Problem`.
Such problems are registered the first time the registry is asked what it holds
(`registered`, `names`, `get`, `named`), so `import fqi_mujoco` imports no other package;
a problem whose name (or Gymnasium id) is registered already is refused in one line
naming both origins.
"""

from collections.abc import Callable, Sequence
import dataclasses
import importlib.metadata

import numpy as np

from fqi_mujoco.algorithm.physics_partition import Spacing
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import goals, paper_setup, presets, suite_rewards
from fqi_mujoco.problems.problem import Problem
from fqi_mujoco.problems.protocol import Protocol
from fqi_mujoco.problems.success import Success

__all__ = [
  "GROUP",
  "PROBLEMS",
  "ad_hoc",
  "arm_problem",
  "get",
  "named",
  "names",
  "on_register",
  "register",
  "registered",
  "with_arm_options",
]

GROUP = "fqi_mujoco.problems"  # The entry-point group of installed packages' problems.

# The arm's protocol: Fig. 3's x0 and the 30 rest starts, 10 s each, discounted as eq. (14).
ARM_PROTOCOL = Protocol(
  starts=paper_setup.STARTS,
  seconds=paper_setup.SECONDS,
  gamma=paper_setup.GAMMA,
  tuning_starts=paper_setup.TUNING_STARTS,
)


def arm_problem(
  angle_cores_deg: Sequence[float] = paper_setup.ANGLE_CORES_DEG,
  velocity_cores_deg: Sequence[float] = paper_setup.VELOCITY_CORES_DEG,
) -> Problem:
  """The arm's problem with these cores (default: the paper's, Section VI)."""
  cores = paper_setup.arm_cores(angle_cores_deg, velocity_cores_deg)
  return Problem(
    paper_setup.DOMAIN,
    paper_setup.TASK,
    sizes=tuple(len(c) for _, c in cores),
    velocity_bounds=2 * np.pi,
    cores=cores,
    gamma=paper_setup.GAMMA,
    target=None,
    success=Success("goal_box"),
    protocol=ARM_PROTOCOL,
    goal=goals.ARM,
    presets=(
      ("sac", presets.SAC_WARM_UP),
      *presets.planners(
        mpc={"horizon_s": 1.0, "noise": 0.01, "knots": 4, "samples": 128},
        ilqg={"cost": "lqr", "horizon_s": 0.5, "iterations": 1},
      ),
    ),
    gym_id="fqi_mujoco/TwoLinkArm-v0",
  )


def with_arm_options(
  problem: Problem,
  *,
  angle_cores_deg: Sequence[float] | None = None,
  velocity_cores_deg: Sequence[float] | None = None,
  goal_faces: str | None = None,
) -> Problem:
  """The problem with the arm's own options applied: its cores in degrees (the paper's
  where one is not given) and which of its goal box's faces are inside.

  Raises:
    ValidationError: an option given for a problem that is not the arm, or bad cores.
  """
  names = ("angle_cores_deg", "velocity_cores_deg", "goal_faces")
  given = [n for n, v in zip(names, (angle_cores_deg, velocity_cores_deg, goal_faces)) if v]
  if not given:
    return problem
  if (problem.domain, problem.task) != (paper_setup.DOMAIN, paper_setup.TASK):
    raise ValidationError(f"{', '.join(given)}: only for two_link_arm, not {problem.domain}")
  if angle_cores_deg is not None or velocity_cores_deg is not None:
    cores = arm_problem(
      angle_cores_deg or paper_setup.ANGLE_CORES_DEG,
      velocity_cores_deg or paper_setup.VELOCITY_CORES_DEG,
    )
    problem = dataclasses.replace(problem, sizes=cores.sizes, cores=cores.cores)
  if goal_faces is not None:
    problem = dataclasses.replace(problem, task_kwargs=(("goal_faces", goal_faces),))
  return problem


def _cartpole(task: str, *, target: float, **more: object) -> Problem:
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
    goal=goals.CARTPOLE,
    rewards=suite_rewards.cartpole,
    gym_id=f"fqi_mujoco/Cartpole{task.capitalize()}-v0",
    **more,  # type: ignore[arg-type]
  )


# The registry, in the order the studies list them.
PROBLEMS: dict[tuple[str, str], Problem] = {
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
      goal=goals.PENDULUM,
      rewards=suite_rewards.pendulum,
      presets=(
        ("sac", presets.SAC_GSDE),
        *presets.planners(
          mpc={"horizon_s": 1.0, "noise": 0.25, "knots": 4, "samples": 16},
          ilqg={"cost": "goal", "horizon_s": 1.0, "iterations": 1},
        ),
      ),
      gym_id="fqi_mujoco/PendulumSwingup-v0",
    ),
    _cartpole(
      "balance",
      target=980,
      presets=presets.planners(
        mpc={"horizon_s": 1.0, "noise": 0.01, "knots": 4, "samples": 16},
        ilqg={"cost": "goal", "horizon_s": 1.0, "iterations": 1},
      ),
    ),
    _cartpole(
      "swingup",
      target=840,
      presets=(
        ("sac", presets.SAC_GSDE),
        *presets.planners(
          mpc={"horizon_s": 1.0, "noise": 0.05, "knots": 4, "samples": 16},
          ilqg={"cost": "lqr", "horizon_s": 1.0, "iterations": 1},
        ),
      ),
    ),
    Problem(
      "point_mass",
      "easy",
      sizes=(21, 21, 9, 9),
      velocity_bounds=0.1,
      action_repeat=5,
      gamma=0.99,
      target=880,
      budget_s=180,
      goal=goals.POINT_MASS,
      rewards=suite_rewards.point_mass,
      presets=presets.planners(
        mpc={"horizon_s": 1.0, "noise": 0.1, "knots": 4, "samples": 16},
        ilqg={"cost": "lqr", "horizon_s": 0.5, "iterations": 1},
      ),
      gym_id="fqi_mujoco/PointMassEasy-v0",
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
      goal=goals.ACROBOT,
      rewards=suite_rewards.acrobot,
      presets=presets.planners(mpc={"horizon_s": 2.0, "noise": 0.1, "knots": 4, "samples": 32}),
      gym_id="fqi_mujoco/AcrobotSwingup-v0",
    ),
  )
}


presets.keep_built_in(PROBLEMS)

_LISTENERS: list[Callable[[Problem], object]] = []
# Where each registered problem came from, for the refusals' messages.
_ORIGINS: dict[tuple[str, str], str] = {key: "fqi-mujoco" for key in PROBLEMS}
_INSTALLED_LOADED = False


def register(problem: Problem, *, origin: str = "register()") -> Problem:
  """Adds a problem to the registry: every study, entry and Gymnasium id then knows it.

  Args:
    origin: who registers it, for the messages ("register()", an installed distribution).

  Raises:
    ValidationError: not a Problem, or (domain, task) or the Gymnasium id is registered
      already.
  """
  if not isinstance(problem, Problem):
    raise ValidationError(f"{origin}: a Problem is registered, got {problem!r:.60}")
  key = (problem.domain, problem.task)
  if key in PROBLEMS:
    raise ValidationError(
      f"{origin}: a problem is registered for {problem.name} already (by {_ORIGINS[key]})"
    )
  ids = {p.gym_id: k for k, p in PROBLEMS.items() if p.gym_id is not None}
  if problem.gym_id is not None and problem.gym_id in ids:
    other = ids[problem.gym_id]
    raise ValidationError(
      f"{origin}: gym_id {problem.gym_id!r} of {problem.name} is {'/'.join(other)}'s "
      f"(by {_ORIGINS[other]})"
    )
  PROBLEMS[key] = problem
  _ORIGINS[key] = origin
  for listener in _LISTENERS:
    listener(problem)
  return problem


def load_installed() -> None:
  """Registers, once, the problems of installed packages (the group `fqi_mujoco.problems`).

  Raises:
    ValidationError: an entry point that does not load, or whose function raises, returns
      no Problem, or a problem registered already; one line naming its distribution.
  """
  global _INSTALLED_LOADED
  if _INSTALLED_LOADED:
    return
  _INSTALLED_LOADED = True  # First: a package's function may itself ask the registry.
  for point in importlib.metadata.entry_points(group=GROUP):
    dist = point.dist
    origin = (
      f"{'an unknown distribution' if dist is None else f'{dist.name} {dist.version}'}'s "
      f"entry point {point.name} = {point.value}"
    )
    try:
      made = point.load()()
    except KeyboardInterrupt:
      raise
    except ValidationError as e:
      raise ValidationError(f"problems: {origin}: {e}") from None
    except BaseException as e:
      what = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
      raise ValidationError(f"problems: {origin} raised {what}") from None
    register(made, origin=f"problems: {origin}")


def registered() -> list[Problem]:
  """Every registered problem, the installed packages' among them, in registration order."""
  load_installed()
  return list(PROBLEMS.values())


def on_register(listener: Callable[[Problem], object]) -> None:
  """Calls `listener(problem)` for each problem registered from now on (the Gymnasium
  ids register theirs so, from a higher layer, without this one importing it)."""
  _LISTENERS.append(listener)


def unregister(domain: str, task: str) -> None:
  """Removes a registered problem (a test's own, registered for the test)."""
  del PROBLEMS[(domain, task)]
  _ORIGINS.pop((domain, task), None)


def names() -> list[str]:
  """The registered problems, as "domain/task"."""
  return [p.name for p in registered()]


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
      add another task).
  """
  load_installed()
  if (domain, task) not in PROBLEMS:
    raise ValidationError(
      f"no problem is registered for {domain}/{task}; registered: {names()}; another task "
      f"is added by problems.register(Problem(...)) or a package's {GROUP} entry point"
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
  problem = Problem(
    domain, task, sizes=(), velocity_bounds=0.0, rewards=suite_rewards.for_suite_task(domain, task)
  )
  problem = dataclasses.replace(problem, sizes=tuple(int(s) for s in sizes))
  problem = problem.with_overrides(velocity_bounds=velocity_bounds)
  problem.partition(problem.environment())
  return problem
