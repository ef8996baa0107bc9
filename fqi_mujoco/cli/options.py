"""What the subcommands share: argparse types, option groups, and the problems and runner
their options name."""

import argparse
from collections.abc import Callable
import math
import pathlib
import tempfile
from typing import Any

from fqi_mujoco import problems
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.rendering.video_settings import VideoSettings
from fqi_mujoco.runner import cells


def float_where(check: Callable[[float], bool], requirement: str) -> Callable[[str], float]:
  """An argparse type: a float that satisfies check, else an error naming the requirement."""

  def parse(text: str) -> float:
    try:
      value = float(text)
    except ValueError:
      raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not check(value):
      raise argparse.ArgumentTypeError(f"must be {requirement}, got {text!r}")
    return value

  return parse


positive_float = float_where(lambda v: math.isfinite(v) and v > 0, "a positive finite number")

gamma = float_where(lambda v: 0 <= v < 1, "in [0, 1)")


def ints_where(check: Callable[[int], bool], requirement: str) -> Callable[[str], tuple[int, ...]]:
  """An argparse type: comma-separated integers that all satisfy check."""

  def parse(text: str) -> tuple[int, ...]:
    try:
      values = tuple(int(v) for v in text.split(","))
    except ValueError:
      raise argparse.ArgumentTypeError(f"must be comma-separated integers, got {text!r}") from None
    if not all(check(v) for v in values):
      raise argparse.ArgumentTypeError(f"must be {requirement}, got {text!r}")
    return values

  return parse


def int_where(check: Callable[[int], bool], requirement: str) -> Callable[[str], int]:
  """An argparse type: one integer that satisfies check."""
  several = ints_where(check, requirement)

  def parse(text: str) -> int:
    try:
      int(text)
    except ValueError:
      raise argparse.ArgumentTypeError(f"must be one integer, got {text!r}") from None
    return several(text)[0]

  return parse


positive_int = int_where(lambda v: v >= 1, ">= 1")

odd_steps = int_where(lambda v: v >= 3 and v % 2 == 1, "an odd integer >= 3")

non_negative_int = int_where(lambda v: v >= 0, ">= 0")

levels = ints_where(lambda v: v in (0, 1, 2, 3), "levels 0 to 3")

level = int_where(lambda v: v in (0, 1, 2, 3), "a level 0 to 3")

sizes = ints_where(lambda v: v >= 2, "all >= 2")


def floats() -> Callable[[str], tuple[float, ...]]:
  def parse(text: str) -> tuple[float, ...]:
    try:
      values = tuple(float(v) for v in text.split(","))
    except ValueError:
      raise argparse.ArgumentTypeError(f"must be comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
      raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return values

  return parse


def output_file(path: pathlib.Path, option: str) -> None:
  """Refuses an output file path that cannot be written, before any work.

  Creates nothing: missing parent folders are made when the file is written, at the end,
  so a run that fails leaves none behind.
  """
  if path.is_dir():
    raise ValidationError(f"{option} {str(path)!r} is a directory; name a file")
  existing = next(p for p in path.absolute().parents if p.exists())
  if not existing.is_dir():
    raise ValidationError(f"{option} {str(path)!r} is under {str(existing)!r}, a file")
  try:
    with tempfile.TemporaryFile(dir=existing):
      pass
  except OSError as e:
    raise ValidationError(f"{option} {str(path)!r} cannot be written: {e.strerror or e}") from None


def solver_options(p: argparse.ArgumentParser, d: Any) -> None:
  p.add_argument(
    "--eps",
    type=positive_float,
    default=d.eps,
    help=f"stop when ||theta_l+1 - theta_l||_inf <= eps (default {d.eps:g})",
  )
  p.add_argument("--gamma", type=gamma, default=d.gamma, help=f"discount (default {d.gamma})")
  p.add_argument(
    "--max-iterations",
    type=positive_int,
    default=d.max_iterations,
    help=f"at most this many sweeps (default {d.max_iterations})",
  )


def partition_options(p: argparse.ArgumentParser, d: Any, goal_faces: list[str]) -> None:
  p.add_argument(
    "--angle-cores",
    type=floats(),
    metavar="DEG,...",
    default=d.angle_cores_deg,
    help="angle cores in degrees, on the circle (default: the paper's); write "
    "--angle-cores=-180,-90,... (with =) when the first is negative",
  )
  p.add_argument(
    "--velocity-cores",
    type=floats(),
    metavar="DEG_S,...",
    default=d.velocity_cores_deg,
    help="velocity cores in deg/s, within +-360 (default: the paper's)",
  )
  p.add_argument(
    "--goal-faces",
    choices=goal_faces,
    default=d.goal_faces.value,
    help="whether a state exactly on the goal box's faces is inside "
    "(default, as the authors' computation) or outside (eq. 14 literally)",
  )


def video_options(p: argparse.ArgumentParser, d: Any) -> None:
  v = d.video_settings
  p.add_argument(
    "--camera", default=v.camera, help="MJCF camera (default: top, else the model's first camera)"
  )
  p.add_argument("--width", type=positive_int, default=v.width, help="video width, px")
  p.add_argument("--height", type=positive_int, default=v.height, help="video height, px")
  p.add_argument("--fps", type=positive_float, default=v.fps, help="video frame rate")


def ray_option(p: argparse.ArgumentParser) -> None:
  p.add_argument(
    "--ray",
    nargs="?",
    const="",
    default=None,
    metavar="ADDRESS",
    help="run the cells as Ray tasks: a local instance, or join ADDRESS",
  )


def call_timeout_option(p: argparse.ArgumentParser) -> None:
  """--call-timeout: the entries' control steps' deadline (`controllers.watchdog`)."""
  p.add_argument(
    "--call-timeout",
    type=positive_float,
    default=None,
    metavar="S",
    help="end the run, keeping the finished cells, when an entry's control step has not "
    "returned after S seconds (default: never; a step still running after 60 s is named "
    "on stderr)",
  )


def directory(text: str) -> str:
  """An argparse type: a directory's name, not empty (pathlib would read "" as ".")."""
  if not text.strip():
    raise argparse.ArgumentTypeError(f"must name a directory, got {text!r}")
  return text


def quiet(p: argparse.ArgumentParser) -> None:
  p.add_argument("--quiet", action="store_true", help="no progress output")


def grid_parser(sub: Any, name: str, text: str) -> argparse.ArgumentParser:
  """A grid command's parser, with the options every grid over problems takes."""
  p = sub.add_parser(name, help=text)
  p.add_argument("--out", type=directory, required=True, help=f"directory for the {name}")
  p.add_argument(
    "--problems",
    default=None,
    metavar="DOMAIN/TASK,...",
    help="a subset of the registered problems (default: all)",
  )
  return p


def table(rows: list[tuple[str, str]]) -> str:
  width = max(len(k) for k, _ in rows)
  return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def video_settings(args: argparse.Namespace) -> VideoSettings:
  return VideoSettings(camera=args.camera, width=args.width, height=args.height, fps=args.fps)


def grid_options(args: argparse.Namespace, reporter: Reporter) -> dict[str, Any]:
  """What every grid command passes its study: the runner (its engine, Ray's address, the
  log and the progress)."""
  engine = "local" if args.ray is None else "ray"
  runner = cells.Runner(
    engine=engine, ray_address=args.ray or None, log=reporter.log, progress=reporter.progress
  )
  return {"runner": runner}


def problems_of(args: argparse.Namespace) -> list[problems.Problem]:
  """--problems as registered problems (default: all of them)."""
  if args.problems is None:
    return problems.registered()
  return [problems.get(*domain_task(name)) for name in args.problems.split(",")]


def domain_task(name: str) -> tuple[str, str]:
  if name.count("/") != 1:
    raise ValidationError(f"--problems entries must be DOMAIN/TASK, got {name!r}")
  domain, task = name.split("/")
  return domain, task
