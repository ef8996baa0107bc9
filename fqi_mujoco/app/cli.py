"""The command line: `fqi-mujoco reproduce | solve | rollout | evaluate | leaderboard | study |
benchmark | robustness | tune | specs | bench`.

Option defaults and choices come from the layers below (their settings dataclasses, enums
and constants: their one home), where a layer has them. No option can be abbreviated, in
any subcommand. Exit status: 0 when the command did its work (a solver that did not
converge is a warning on stderr and `converged: false` in what it wrote), 2 for a mistake
you can fix (a `ValidationError`: a bad option, file or environment, reported in one
line, naming the option), 130 when interrupted, and 1 for a bug, which keeps its
traceback. Heavy imports (mujoco, dm_control, numba) wait for the start-up step, which
chooses the GL backend first: MuJoCo reads MUJOCO_GL once, when it is first imported.
"""

import argparse
from collections.abc import Callable
import math
import os
import pathlib
import sys
import tempfile
from typing import Any, NoReturn

from fqi_mujoco import __version__
from fqi_mujoco.app import startup
from fqi_mujoco.app.reporter import Reporter
from fqi_mujoco.errors import ValidationError

__all__ = ["main", "build_parser"]


def _float_where(check: Callable[[float], bool], requirement: str) -> Callable[[str], float]:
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


_positive_float = _float_where(lambda v: math.isfinite(v) and v > 0, "a positive finite number")
_gamma = _float_where(lambda v: 0 <= v < 1, "in [0, 1)")


def _ints_where(check: Callable[[int], bool], requirement: str) -> Callable[[str], tuple[int, ...]]:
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


def _int_where(check: Callable[[int], bool], requirement: str) -> Callable[[str], int]:
  """An argparse type: one integer that satisfies check."""
  several = _ints_where(check, requirement)

  def parse(text: str) -> int:
    try:
      int(text)
    except ValueError:
      raise argparse.ArgumentTypeError(f"must be one integer, got {text!r}") from None
    return several(text)[0]

  return parse


_positive_int = _int_where(lambda v: v >= 1, ">= 1")
_odd_steps = _int_where(lambda v: v >= 3 and v % 2 == 1, "an odd integer >= 3")
_non_negative_int = _int_where(lambda v: v >= 0, ">= 0")
_levels = _ints_where(lambda v: v in (0, 1, 2, 3), "levels 0 to 3")


_sizes = _ints_where(lambda v: v >= 2, "all >= 2")


def _floats() -> Callable[[str], tuple[float, ...]]:
  def parse(text: str) -> tuple[float, ...]:
    try:
      values = tuple(float(v) for v in text.split(","))
    except ValueError:
      raise argparse.ArgumentTypeError(f"must be comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
      raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return values

  return parse


def _output_file(path: pathlib.Path, option: str) -> None:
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


class _Parser(argparse.ArgumentParser):
  """No abbreviated options; usage errors in one line (`--help` shows the usage)."""

  def __init__(self, *args: Any, **kwargs: Any) -> None:
    kwargs["allow_abbrev"] = False  # Subcommands' parsers too, not only the top one.
    super().__init__(*args, **kwargs)

  def error(self, message: str) -> NoReturn:
    self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
  """The parser of every subcommand, its defaults read from the settings they fill."""
  # Imported here, not at the top: these modules import mujoco, which must wait until the
  # start-up step has chosen the GL backend.
  from fqi_mujoco.algorithm.policy import PolicyKind  # noqa: PLC0415
  from fqi_mujoco.algorithm.q_iteration import Algorithm  # noqa: PLC0415
  from fqi_mujoco.experiments.reproduce import Settings  # noqa: PLC0415
  from fqi_mujoco.tasks.two_link_arm import GoalFaces  # noqa: PLC0415

  d = Settings()
  goal_faces = [g.value for g in GoalFaces]
  parser = _Parser(
    prog="fqi-mujoco",
    description="Fuzzy Q-iteration (Busoniu et al., 2007) on MuJoCo.",
  )
  parser.add_argument("--version", action="version", version=f"fqi-mujoco {__version__}")
  sub = parser.add_subparsers(
    dest="command", required=True, metavar="COMMAND", parser_class=_Parser
  )
  _add_reproduce(sub, d, goal_faces)
  _add_solve(sub, d, goal_faces, [a.value for a in Algorithm])
  _add_evaluate(sub, d)
  _add_leaderboard(sub)
  _add_rollout(sub, d, [k.value for k in PolicyKind])  # INTERPOLATED first: the default.
  _add_study(sub)
  _add_benchmark(sub)
  _add_robustness(sub)
  _add_tune(sub)
  _add_specs(sub)
  _add_bench(sub)
  return parser


def _solver_options(p: argparse.ArgumentParser, d: Any) -> None:
  p.add_argument(
    "--eps",
    type=_positive_float,
    default=d.eps,
    help=f"stop when ||theta_l+1 - theta_l||_inf <= eps (default {d.eps:g})",
  )
  p.add_argument("--gamma", type=_gamma, default=d.gamma, help=f"discount (default {d.gamma})")
  p.add_argument(
    "--max-iterations",
    type=_positive_int,
    default=d.max_iterations,
    help=f"at most this many sweeps (default {d.max_iterations})",
  )


def _partition_options(p: argparse.ArgumentParser, d: Any, goal_faces: list[str]) -> None:
  p.add_argument(
    "--angle-cores",
    type=_floats(),
    metavar="DEG,...",
    default=d.angle_cores_deg,
    help="angle cores in degrees, on the circle (default: the paper's); write "
    "--angle-cores=-180,-90,... (with =) when the first is negative",
  )
  p.add_argument(
    "--velocity-cores",
    type=_floats(),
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


def _video_options(p: argparse.ArgumentParser, d: Any) -> None:
  v = d.video_settings
  p.add_argument(
    "--camera", default=v.camera, help="MJCF camera (default: top, else the model's first camera)"
  )
  p.add_argument("--width", type=_positive_int, default=v.width, help="video width, px")
  p.add_argument("--height", type=_positive_int, default=v.height, help="video height, px")
  p.add_argument("--fps", type=_positive_float, default=v.fps, help="video frame rate")


def _ray_option(p: argparse.ArgumentParser) -> None:
  p.add_argument(
    "--ray",
    nargs="?",
    const="",
    default=None,
    metavar="ADDRESS",
    help="run the cells as Ray tasks: a local instance, or join ADDRESS",
  )


def _directory(text: str) -> str:
  """An argparse type: a directory's name, not empty (pathlib would read "" as ".")."""
  if not text.strip():
    raise argparse.ArgumentTypeError(f"must name a directory, got {text!r}")
  return text


def _quiet(p: argparse.ArgumentParser) -> None:
  p.add_argument("--quiet", action="store_true", help="no progress output")


def _add_reproduce(sub: Any, d: Any, goal_faces: list[str]) -> None:
  """The `reproduce` subcommand's options."""
  p = sub.add_parser("reproduce", help="the paper's experiment end to end (Section VI)")
  p.add_argument(
    "--out",
    type=str,
    default=str(d.out),
    help=f"directory for everything the run writes; a run replaces it whole (default {d.out}/)",
  )
  p.add_argument("--no-video", action="store_true", help="skip rendering the video")
  p.add_argument(
    "--seconds",
    type=_positive_float,
    default=d.seconds,
    help=f"closed-loop duration, s (default {d.seconds:g})",
  )
  _solver_options(p, d)
  _partition_options(p, d, goal_faces)
  _video_options(p, d)
  _quiet(p)


def _add_solve(sub: Any, d: Any, goal_faces: list[str], algorithms: list[str]) -> None:
  """The `solve` subcommand's options."""
  p = sub.add_parser("solve", help="solve a problem (default: the paper's), save .npz")
  p.add_argument("--out", type=pathlib.Path, required=True, help="the .npz to write")
  p.add_argument(
    "--domain",
    default="two_link_arm",
    help="a registered problem's domain, or any dm_control suite domain with --sizes and "
    "--velocity-bounds (an ad-hoc problem)",
  )
  p.add_argument("--task", default="stabilize", help="the task of --domain")
  p.add_argument("--algorithm", choices=algorithms, default=None, help="default: the problem's")
  p.add_argument("--eps", type=_positive_float, default=None, help="default: the problem's")
  p.add_argument("--gamma", type=_gamma, default=None, help="default: the problem's")
  p.add_argument(
    "--max-iterations", type=_positive_int, default=None, help="default: the problem's"
  )
  overrides = (  # (option, type, metavar, help); each defaults to the problem's own value.
    ("--sizes", _sizes, "N,...", "cores per state dimension, qpos then qvel"),
    ("--velocity-bounds", _floats(), "V,...", "+-bound per velocity dimension, one or one each"),
    ("--spacing", str, "even|packed[,...]", "core spacing, for all dimensions or one each"),
    ("--action-repeat", _positive_int, "K", "the model's period in the env's control steps"),
    ("--action-levels", _positive_int, "L", "levels per actuator from its minimum to maximum"),
    ("--angle-cores", _floats(), "DEG,...", "two_link_arm only: angle cores in degrees"),
    ("--velocity-cores", _floats(), "DEG_S,...", "two_link_arm only: velocity cores in deg/s"),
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
  _quiet(p)


def _add_evaluate(sub: Any, d: Any) -> None:
  """The `evaluate` subcommand's options."""
  p = sub.add_parser("evaluate", help="score a saved model: seeded episodes of its own task")
  p.add_argument("model", type=pathlib.Path, help="a .npz written by solve or reproduce")
  p.add_argument("--episodes", type=_positive_int, default=10, help="episodes (default 10)")
  p.add_argument(
    "--seed",
    type=_non_negative_int,
    default=0,
    help="episode k runs with task_kwargs random = seed + k (default 0)",
  )
  p.add_argument("--json", type=pathlib.Path, help="write the scores as JSON")
  p.add_argument(
    "--video", type=pathlib.Path, help="write a .mp4 or .gif of the first episode's first seconds"
  )
  _video_options(p, d)
  _quiet(p)


def _grid_parser(sub: Any, name: str, text: str) -> argparse.ArgumentParser:
  """A grid command's parser, with the options every grid over problems takes."""
  p = sub.add_parser(name, help=text)
  p.add_argument("--out", type=_directory, required=True, help=f"directory for the {name}")
  p.add_argument(
    "--problems",
    default=None,
    metavar="DOMAIN/TASK,...",
    help="a subset of the registered problems (default: all)",
  )
  return p


def _add_leaderboard(sub: Any) -> None:
  """The `leaderboard` subcommand's options."""
  p = _grid_parser(sub, "leaderboard", "solve and score every registered problem")
  p.add_argument(
    "--episodes", type=_positive_int, default=None, help="episodes (default 10; 1 with --quick)"
  )
  p.add_argument("--seed", type=_non_negative_int, default=0, help="first episode's seed")
  p.add_argument(
    "--quick",
    action="store_true",
    help="5 cores a dimension (and 1 episode unless --episodes is given): a smoke run",
  )
  p.add_argument("--no-video", action="store_true", help="skip the videos")
  _ray_option(p)
  _quiet(p)


def _add_rollout(sub: Any, d: Any, policies: list[str]) -> None:
  """The `rollout` subcommand's options."""
  p = sub.add_parser("rollout", help="roll a saved model out from a state; optional video")
  p.add_argument("model", type=pathlib.Path, help="a .npz written by solve or reproduce")
  p.add_argument(
    "--x0",
    type=_floats(),
    default=None,
    metavar="X,...",
    help="initial state (qpos then qvel: as many numbers as the task's state has); for "
    "two_link_arm, rad and rad/s with velocities within +-2 pi (default: the paper's)",
  )
  p.add_argument("--seconds", type=_positive_float, default=d.seconds, help="duration, s")
  p.add_argument("--policy", choices=policies, default=policies[0])
  p.add_argument("--video", type=pathlib.Path, help="write a .mp4 or .gif of the rollout")
  p.add_argument("--json", type=pathlib.Path, help="write the trajectory as JSON")
  _video_options(p, d)
  _quiet(p)


def _add_study(sub: Any) -> None:
  """The `study` subcommand's options."""
  p = sub.add_parser("study", help="studies of the paper's open questions")
  studies = p.add_subparsers(dest="study", required=True, metavar="STUDY", parser_class=_Parser)
  p = studies.add_parser("consistency", help="denser cores: does the controller approach the best?")
  p.add_argument("--out", type=str, required=True, help="directory for the study's files")
  p.add_argument(
    "--levels",
    type=_levels,
    default=(0, 1, 2),
    metavar="L,...",
    help="refinement levels, 0 (the paper's 7,056 sets) to 3 (default 0,1,2)",
  )
  p.add_argument(
    "--rewards",
    default="box,quadratic",
    metavar="R,...",
    help="box (eq. 14) and/or quadratic (default both)",
  )
  p.add_argument(
    "--refine-ts",
    action="store_true",
    help="also halve Ts at each level (gamma^(Ts/0.05)), as separate cells",
  )
  _ray_option(p)
  p.add_argument(
    "--build-chunks",
    type=_positive_int,
    default=None,
    help="with --ray: split each model build into this many Ray tasks (if not given: 4, "
    "study.DEFAULT_BUILD_CHUNKS)",
  )
  _quiet(p)


def _add_benchmark(sub: Any) -> None:
  """The `benchmark` subcommand's options."""
  from fqi_mujoco.experiments import benchmark, controllers  # noqa: PLC0415  # After start-up.

  p = _grid_parser(sub, "benchmark", "score controllers (fqi, lqr, mpc, yours) by one protocol")
  default = ",".join(benchmark.DEFAULT_CONTROLLERS)
  p.add_argument(
    "--controllers",
    default=default,
    metavar="NAME,...",
    help=f"registered entries ({', '.join(controllers.registered())}; sac needs the rl "
    f"extra) and package.module:factory, found from the current directory too "
    f"(default {default})",
  )
  p.add_argument(
    "--train-steps",
    type=_positive_int,
    default=controllers.DEFAULT_TRAIN_STEPS,
    help=f"a learned entry's (sac) training budget, environment steps "
    f"(default {controllers.DEFAULT_TRAIN_STEPS})",
  )
  p.add_argument(
    "--train-seed",
    type=_non_negative_int,
    default=0,
    help="a learned entry's training seed (default 0, the tuning sweep's)",
  )
  p.add_argument(
    "--models",
    type=str,
    default=None,
    metavar="DIR",
    help="trained models to reuse (a tuning sweep's --models folder, a benchmark's models/): "
    "a learned entry loads one trained with its settings instead of training",
  )
  p.add_argument(
    "--episodes",
    type=_positive_int,
    default=10,
    help="suite tasks' episodes (default 10)",
  )
  p.add_argument(
    "--starts",
    type=_positive_int,
    default=None,
    help="how many of the arm's starts, x0 first, then the study's rest states (default all)",
  )
  p.add_argument(
    "--seed", type=_non_negative_int, default=100, help="first episode's seed (default 100)"
  )
  p.add_argument("--no-video", action="store_true", help="skip the videos")
  _ray_option(p)
  _quiet(p)


def _add_robustness(sub: Any) -> None:
  """The `robustness` subcommand's options."""
  from fqi_mujoco.experiments import robustness  # noqa: PLC0415  # After the start-up step.

  p = _grid_parser(sub, "robustness", "score controllers on perturbed plants (Real AI Gym's five)")
  p.set_defaults(problems="two_link_arm/stabilize,pendulum/swingup,cartpole/balance")
  default = ",".join(robustness.DEFAULT_CONTROLLERS)
  p.add_argument(
    "--controllers",
    default=default,
    metavar="NAME,...",
    help=f"entries as benchmark takes them (default {default}: those that finish the default "
    f"grid in minutes; mpc takes hours); sac where --models holds its trained model",
  )
  criteria = ",".join(robustness.CRITERIA)
  p.add_argument(
    "--criteria",
    default=criteria,
    metavar="NAME,...",
    help=f"a subset of {criteria} (default all)",
  )
  p.add_argument(
    "--steps",
    type=_odd_steps,
    default=robustness.DEFAULT_STEPS,
    help=f"values per criterion, odd, >= 3 (default {robustness.DEFAULT_STEPS})",
  )
  p.add_argument(
    "--starts",
    type=_positive_int,
    default=robustness.MIN_STARTS,
    help=f"starts per value, at least {robustness.MIN_STARTS} (default {robustness.MIN_STARTS})",
  )
  p.add_argument(
    "--seed", type=_non_negative_int, default=100, help="first start's seed (default 100)"
  )
  p.add_argument(
    "--models",
    type=str,
    default=None,
    metavar="DIR",
    help="a benchmark's models/ folder: the learned entries' trained models",
  )
  p.add_argument("--no-video", action="store_true", help="skip the videos")
  _ray_option(p)
  _quiet(p)


def _add_tune(sub: Any) -> None:
  """The `tune` subcommand's options."""
  from fqi_mujoco.experiments import controllers, tuning  # noqa: PLC0415  # After start-up.

  p = sub.add_parser(
    "tune", help="a baseline's tuning sweep, scored on the tuning seeds and starts only"
  )
  p.add_argument("entry", choices=sorted(tuning.GRIDS), help="the entry whose grid is swept")
  p.add_argument(
    "--problems",
    default=None,
    metavar="DOMAIN/TASK,...",
    help="a subset of the entry's tuning problems (default all of them)",
  )
  p.add_argument(
    "--settings",
    type=_ints_where(lambda v: v >= 0, "indices >= 0"),
    default=None,
    metavar="I,...",
    help="a subset of the grid's settings, by index (default all): splits a sweep across processes",
  )
  p.add_argument(
    "--models",
    type=_directory,
    default=None,
    metavar="DIR",
    help="sac: the folder its trained models are kept in, so a sweep resumes (default a "
    "temporary one)",
  )
  p.add_argument(
    "--train-steps",
    type=_positive_int,
    default=None,
    help=f"sac: the training budget, environment steps (default "
    f"{controllers.DEFAULT_TRAIN_STEPS}, the benchmark's)",
  )
  _quiet(p)


def _add_specs(sub: Any) -> None:
  """The `specs` subcommand's options."""
  p = sub.add_parser("specs", help="print the environment's specs and timing")
  _quiet(p)


def _add_bench(sub: Any) -> None:
  """The `bench` subcommand's options."""
  p = sub.add_parser("bench", help="time every stage against baselines (see README)")
  p.add_argument("--quick", action="store_true", help="a seconds-long smoke run at small sizes")
  p.add_argument(
    "--growth",
    type=str,
    default=None,
    metavar="NA:NV,...",
    help="growth points as angle:velocity cores per dimension, e.g. 12:7,24:13",
  )
  p.add_argument("--repeats", type=_positive_int, default=None, help="repetitions per timing")
  p.add_argument("--json", type=pathlib.Path, help="also write the figures as JSON")
  _quiet(p)


def _renders(command: str, argv: list[str]) -> bool:
  """Whether the command line asks for rendering, read before parsing: the GL backend must
  be chosen before the modules that the parser's defaults come from import mujoco (the
  parser allows no abbreviated options, so the names here are exact)."""
  video = any(a == "--video" or a.startswith("--video=") for a in argv)
  no_video = "--no-video" in argv
  return (
    (command in ("reproduce", "leaderboard", "benchmark", "robustness") and not no_video)
    or (command in ("rollout", "evaluate") and video)
    or command == "bench"
  )


def _current_directory_importable() -> None:
  """Puts the current directory first on the module path, as `python -m` does, so that
  `--controllers myctl:make` finds myctl.py here; and on PYTHONPATH, for Ray's workers."""
  here = os.getcwd()
  if here not in sys.path and "" not in sys.path:
    sys.path.insert(0, here)
  paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
  if here not in paths:
    os.environ["PYTHONPATH"] = os.pathsep.join([here, *paths])


def main(argv: list[str] | None = None) -> int:
  """Runs one subcommand; returns the exit status."""
  argv = list(sys.argv[1:] if argv is None else argv)
  _current_directory_importable()
  command = next((a for a in argv if not a.startswith("-")), "")
  reporter = Reporter(quiet="--quiet" in argv)
  try:
    startup.prepare(command=command, rendering=_renders(command, argv), log=reporter.log)
  except ValidationError as e:
    print(f"fqi-mujoco {command}: error: {e}", file=sys.stderr)
    return 2
  args = build_parser().parse_args(argv)
  from fqi_mujoco.app import commands  # noqa: PLC0415  # Imported by the start-up step.

  try:
    files = ("video", "json", *(("out",) if args.command == "solve" else ()))
    for option in files:
      target = getattr(args, option, None)
      if target is not None:
        _output_file(target, f"--{option}")
    return int(getattr(commands, args.command)(args, reporter))
  except ValidationError as e:
    reporter.end_line()
    print(f"fqi-mujoco {args.command}: error: {_as_options(str(e), args)}", file=sys.stderr)
    details = getattr(e, "details", "")  # An entry's own traceback frames (`EntryError`).
    if details:
      print(details, end="" if details.endswith("\n") else "\n", file=sys.stderr)
    return 2
  except KeyboardInterrupt:
    reporter.end_line()
    print(f"fqi-mujoco {args.command}: interrupted; {_what_is_complete(args)}", file=sys.stderr)
    return 130
  except BaseException:
    reporter.end_line()  # A bug's traceback starts on a line of its own, below any bar.
    raise


def _as_options(message: str, args: argparse.Namespace) -> str:
  """The message with a leading Python parameter name (`velocity_bounds must ...`) written
  as the option the user typed (`--velocity-bounds must ...`)."""
  first = message.split(" ", 1)[0]
  if first in vars(args) and first not in ("command", "study"):
    return "--" + first.replace("_", "-") + message[len(first) :]
  return message


def _what_is_complete(args: argparse.Namespace) -> str:
  manifests = {
    "reproduce": "results.json",
    "leaderboard": "leaderboard.json",
    "benchmark": "benchmark.json",
    "robustness": "robustness.json",
  }
  manifest = "study.json" if args.command == "study" else manifests.get(args.command)
  if manifest is not None:
    out = pathlib.Path(args.out)
    kept = (
      f"; the finished cells are kept in {str(out.parent / f'.{out.name}.partial')!r}, and a "
      f"rerun resumes from them"
      if args.command != "reproduce"
      else ""
    )
    if (out / manifest).is_file():
      return (
        f"{args.out!r} holds a complete run, never a mix of two (its {manifest} lists every "
        f"file with its SHA-256){kept}"
      )
    return f"{args.out!r} was not written{kept}"
  return "every file is written atomically, so each output is complete or was not written"


if __name__ == "__main__":
  sys.exit(main())
