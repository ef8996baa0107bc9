"""`fqi-mujoco solve`: its options, its run and what it writes."""

import argparse
import pathlib
from typing import Any

from fqi_mujoco.algorithm import q_iteration
from fqi_mujoco.cli import options, problem_options
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import solving
from fqi_mujoco.tasks import two_link_arm

MANIFEST = None
OPTION_NAMES = {"angle_cores_deg": "--angle-cores", "velocity_cores_deg": "--velocity-cores"}


def add(sub: Any) -> None:
  """The `solve` subcommand's options."""
  goal_faces = [g.value for g in two_link_arm.GoalFaces]
  algorithms = [a.value for a in q_iteration.Algorithm]
  p = sub.add_parser("solve", help=HELP["solve"])
  p.add_argument("--out", type=pathlib.Path, required=True, help="the .npz to write")
  p.add_argument(
    "--domain",
    default="two_link_arm",
    help="a registered problem's domain, or any dm_control suite domain with --sizes and "
    "--velocity-bounds (an ad-hoc problem)",
  )
  p.add_argument("--task", default="stabilize", help="the task of --domain")
  p.add_argument("--algorithm", choices=algorithms, default=None, help="default: the problem's")
  p.add_argument("--eps", type=options.positive_float, default=None, help="default: the problem's")
  p.add_argument("--gamma", type=options.gamma, default=None, help="default: the problem's")
  p.add_argument(
    "--max-iterations", type=options.positive_int, default=None, help="default: the problem's"
  )
  overrides = (  # (option, type, metavar, help); each defaults to the problem's own value.
    ("--sizes", options.sizes, "N,...", "cores per state dimension, qpos then qvel"),
    (
      "--velocity-bounds",
      options.floats(),
      "V,...",
      "+-bound per velocity dimension, one or one each",
    ),
    ("--spacing", str, "even|packed[,...]", "core spacing, for all dimensions or one each"),
    ("--action-repeat", options.positive_int, "K", "the model's period in the env's control steps"),
    (
      "--action-levels",
      options.positive_int,
      "L",
      "levels per actuator from its minimum to maximum",
    ),
    ("--angle-cores", options.floats(), "DEG,...", "two_link_arm only: angle cores in degrees"),
    (
      "--velocity-cores",
      options.floats(),
      "DEG_S,...",
      "two_link_arm only: velocity cores in deg/s",
    ),
  )
  for option, kind, metavar, text in overrides:
    p.add_argument(
      option, type=kind, metavar=metavar, default=None, help=f"{text} (default: the problem's)"
    )
  p.add_argument(
    "--goal-faces",
    choices=goal_faces,
    default=None,
    help="two_link_arm only: whether the goal box's faces are inside",
  )
  options.quiet(p)


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  if args.out.suffix != ".npz":
    raise ValidationError(f"--out must end in .npz, got {str(args.out)!r}")
  problem = problem_options.problem(args)
  solved = solving.solve(problem, progress=reporter.progress)
  solved.save(args.out)
  result = solved.result
  if not result.converged:
    reporter.warn(f"warning: not converged within --max-iterations {problem.max_iterations}")
  reporter.end_line()
  clipped = [] if solved.model.clipped is None else list(solved.model.clipped)
  print(
    options.table(
      [
        ("problem", problem.name),
        ("sets x actions", f"{solved.model.n_sets} x {solved.model.n_actions}"),
        ("model build", f"{solved.build_seconds:.2f} s"),
        (
          problem.algorithm.value,
          f"{result.iterations} iterations, {result.status.value}, {result.solve_seconds:.2f} s",
        ),
        (
          "clipped next states",
          ", ".join(f"{d.name} {c:.1%}" for d, c in zip(solved.model.partition.dimensions, clipped))
          or "none",
        ),
        ("saved", str(args.out)),
      ]
    )
  )
  return 0  # Not converged is a warning (above) and `converged` False in the file.
