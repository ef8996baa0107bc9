"""The problem a command's options name: a registered one, with the options' overrides."""

import argparse

from fqi_mujoco import problems
from fqi_mujoco.algorithm import physics_partition, q_iteration
from fqi_mujoco.errors import ValidationError

# The arm's own options, as its registration's `with_arm_options` calls them in messages.
ARM_OPTIONS = ("--angle-cores", "--velocity-cores", "--goal-faces")


def _base_problem(args: argparse.Namespace) -> problems.Problem:
  """The registered problem of --domain/--task (with the arm's own options, where given),
  or an ad-hoc one for another task."""
  cores_given = args.angle_cores is not None or args.velocity_cores is not None
  if cores_given and args.sizes is not None:
    raise ValidationError(
      "--sizes and --angle-cores/--velocity-cores both set the partition; give one"
    )
  if f"{args.domain}/{args.task}" in problems.names():  # The installed packages' too.
    return problems.with_arm_options(
      problems.get(args.domain, args.task),
      angle_cores_deg=args.angle_cores,
      velocity_cores_deg=args.velocity_cores,
      goal_faces=args.goal_faces,
    )
  arm_options = (args.angle_cores, args.velocity_cores, args.goal_faces)
  given = [n for n, v in zip(ARM_OPTIONS, arm_options) if v is not None]
  if given:
    raise ValidationError(f"{', '.join(given)}: only for two_link_arm, not {args.domain}")
  if args.sizes is None or args.velocity_bounds is None:
    raise ValidationError(
      f"no problem is registered for {args.domain}/{args.task}; registered: "
      f"{problems.names()}; for another task give its partition (--sizes and "
      f"--velocity-bounds), an ad-hoc problem"
    )
  try:
    return problems.ad_hoc(
      args.domain, args.task, sizes=args.sizes, velocity_bounds=_bounds(args.velocity_bounds)
    )
  except ValidationError as e:
    raise ValidationError(f"--domain {args.domain} --task {args.task}: {e}") from None


def _bounds(values: tuple[float, ...]) -> float | tuple[float, ...]:
  return values[0] if len(values) == 1 else values


def problem(args: argparse.Namespace) -> problems.Problem:
  """The problem of --domain/--task with the options given on the command line."""
  if args.velocity_bounds is not None and not all(0 < v < 1e6 for v in args.velocity_bounds):
    raise ValidationError(
      f"--velocity-bounds must be positive and below 1e6, got {list(args.velocity_bounds)}"
    )
  problem = _base_problem(args)
  changes: dict[str, object] = {}
  for option in ("algorithm", "eps", "gamma", "max_iterations", "action_repeat", "action_levels"):
    if getattr(args, option) is not None:
      changes[option] = getattr(args, option)
  if "algorithm" in changes:
    changes["algorithm"] = q_iteration.Algorithm(changes["algorithm"])
  if args.action_levels is not None and args.action_levels < 2:
    raise ValidationError(f"--action-levels must be >= 2, got {args.action_levels}")
  spacing = None if args.spacing is None else args.spacing.split(",")
  if spacing is not None:
    names = [sp.value for sp in physics_partition.Spacing]
    bad = [sp for sp in spacing if sp not in names]
    if bad:
      raise ValidationError(
        f"--spacing must be {' or '.join(names)} (one or one per dimension), got {bad}"
      )
  try:
    return problem.with_overrides(
      sizes=None if args.angle_cores or args.velocity_cores else args.sizes,
      velocity_bounds=None if args.velocity_bounds is None else _bounds(args.velocity_bounds),
      spacing=None if spacing is None else (spacing[0] if len(spacing) == 1 else spacing),
      **changes,
    )
  except ValidationError as e:
    raise ValidationError(f"--sizes: {e}") from None
