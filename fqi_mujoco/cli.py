"""The command line: `fqi-mujoco reproduce | solve | rollout | specs | bench`."""

import argparse
import gc
import math
import os
import pathlib
import sys
import tempfile
import time

__all__ = ["main"]

# Heavy imports (mujoco, dm_control, numba) wait until the GL backend is chosen: MuJoCo reads
# MUJOCO_GL once, when it is first imported.


def _float_where(check, requirement: str):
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


def _positive_int(text: str) -> int:
  try:
    value = int(text)
  except ValueError:
    raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
  if value < 1:
    raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
  return value


def _floats(count: int | None = None):
  def parse(text: str) -> tuple[float, ...]:
    try:
      values = tuple(float(v) for v in text.split(","))
    except ValueError:
      raise argparse.ArgumentTypeError(
          f"must be comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
      raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    if count is not None and len(values) != count:
      raise argparse.ArgumentTypeError(f"must be {count} comma-separated numbers, got {text!r}")
    return values
  return parse


def _writable_dir(path: pathlib.Path, option: str) -> pathlib.Path:
  """Creates path and proves it writable, so a long run cannot fail at its very end."""
  try:
    path.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile(dir=path):
      pass
  except OSError as e:
    raise _UserError(f"{option} {str(path)!r} is not a writable directory: "
                     f"{e.strerror or e}") from None
  return path


class _UserError(Exception):
  """An error the user caused and can fix: reported in one line, exit status 2."""


class _Reporter:
  """Progress on stderr for anything slow, and notes; silent with --quiet.

  On a terminal one line is redrawn in place; in a log, a line every few seconds.
  """

  def __init__(self, quiet: bool):
    self.quiet = quiet
    self._tty = sys.stderr.isatty()
    self._interval = 0.2 if self._tty else 5.0
    self._last = -math.inf
    self._open = False

  def log(self, message: str) -> None:
    if not self.quiet:
      self.end_line()
      print(message, file=sys.stderr, flush=True)

  def progress(self, stage: str, done: int, total: int | None) -> None:
    now = time.monotonic()
    if self.quiet or now - self._last < self._interval:
      return
    self._last = now
    text = f"{stage}: {done}/{total}" if total else f"{stage}: iteration {done}"
    if self._tty:
      print(f"\r{text:<60}", end="", file=sys.stderr, flush=True)
      self._open = True
    else:
      print(text, file=sys.stderr, flush=True)

  def end_line(self) -> None:
    if self._open:
      print(file=sys.stderr, flush=True)
      self._open = False


def _add_partition_options(parser):
  from_paper = "(default: the paper's)"
  parser.add_argument("--angle-cores", type=_floats(), metavar="DEG,...",
                      help=f"angle cores in degrees, on the circle {from_paper}; write "
                           "--angle-cores=-180,-90,... (with =) when the first is negative")
  parser.add_argument("--velocity-cores", type=_floats(), metavar="DEG_S,...",
                      help=f"velocity cores in deg/s {from_paper}")
  parser.add_argument("--goal-faces", choices=("inside", "outside"), default="inside",
                      help="whether a state exactly on the goal box's faces is inside "
                           "(default, as the authors' computation) or outside (eq. 14 literally)")


def _add_solver_options(parser, eps_default: float):
  parser.add_argument("--eps", type=_positive_float, default=eps_default,
                      help=f"stop when ||theta_l+1 - theta_l||_inf <= eps (default {eps_default:g})")
  parser.add_argument("--gamma", type=_gamma, default=0.98, help="discount (default 0.98)")
  parser.add_argument("--max-iterations", type=_positive_int, default=10_000,
                      help="at most this many sweeps (default 10000)")


def _add_video_options(parser):
  parser.add_argument("--camera", default="top", help="MJCF camera: top (default) or angled")
  parser.add_argument("--width", type=_positive_int, default=640, help="video width, px")
  parser.add_argument("--height", type=_positive_int, default=480, help="video height, px")
  parser.add_argument("--fps", type=_positive_float, default=50.0, help="video frame rate")


class _Parser(argparse.ArgumentParser):
  """Usage errors in one line (`fqi-mujoco reproduce --help` shows the usage)."""

  def error(self, message):
    self.exit(2, f"{self.prog}: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
  parser = _Parser(
      prog="fqi-mujoco", description="Fuzzy Q-iteration (Busoniu et al., 2007) on MuJoCo.")
  sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

  p = sub.add_parser("reproduce", help="the paper's experiment end to end (Section VI)")
  p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results"),
                 help="directory for everything the run writes (default results/)")
  p.add_argument("--no-video", action="store_true", help="skip rendering the video")
  p.add_argument("--seconds", type=_positive_float, default=10.0,
                 help="closed-loop duration, s (default 10)")
  _add_solver_options(p, eps_default=1e-6)
  _add_partition_options(p)
  _add_video_options(p)
  p.add_argument("--quiet", action="store_true", help="no progress output")

  p = sub.add_parser("solve", help="build the model, solve with one algorithm, save .npz")
  p.add_argument("--output", type=pathlib.Path, required=True, help="the .npz to write")
  p.add_argument("--algorithm", choices=("serial", "parallel"), default="serial")
  _add_solver_options(p, eps_default=1e-6)
  _add_partition_options(p)
  p.add_argument("--quiet", action="store_true", help="no progress output")

  p = sub.add_parser("rollout", help="roll a saved model out from a state; optional video")
  p.add_argument("model", type=pathlib.Path, help="a .npz written by solve or reproduce")
  p.add_argument("--x0", type=_floats(4), default=(-math.pi, -math.pi, 0.0, 0.0),
                 metavar="A1,A2,W1,W2", help="initial state, rad and rad/s (default the paper's)")
  p.add_argument("--seconds", type=_positive_float, default=10.0, help="duration, s")
  p.add_argument("--policy", choices=("interpolated", "greedy"), default="interpolated")
  p.add_argument("--video", type=pathlib.Path, help="write a .mp4 or .gif of the rollout")
  p.add_argument("--json", type=pathlib.Path, help="write the trajectory as JSON")
  _add_video_options(p)
  p.add_argument("--quiet", action="store_true", help="no progress output")

  sub.add_parser("specs", help="print the environment's specs and timing")

  p = sub.add_parser("bench", help="time every stage against baselines (see README)")
  p.add_argument("--quick", action="store_true", help="a seconds-long smoke run at small sizes")
  p.add_argument("--sizes", type=str, default=None, metavar="NA:NV,...",
                 help="growth points as angle:velocity cores per dimension, e.g. 12:7,24:13")
  p.add_argument("--repeats", type=_positive_int, default=None, help="repetitions per timing")
  p.add_argument("--json", type=pathlib.Path, help="also write the figures as JSON")
  return parser


def main(argv: list[str] | None = None) -> int:
  # The start-up imports allocate a million long-lived objects; collecting garbage among
  # them is wasted work (about 0.2 s of the 5 s reproduce). Freeze them once imported.
  gc.disable()
  try:
    return _main(argv)
  finally:
    gc.enable()


def _main(argv: list[str] | None) -> int:
  args = _parser().parse_args(argv)
  reporter = _Reporter(getattr(args, "quiet", False))
  rendering = (args.command == "reproduce" and not args.no_video) or (
      args.command == "rollout" and args.video is not None) or args.command == "bench"
  try:
    from fqi_mujoco import gl_backend  # pylint: disable=g-import-not-at-top
    try:
      gl_backend.select(rendering=rendering, log=reporter.log)
    except gl_backend.NoGLBackendError as e:
      raise _UserError(str(e)) from None
    from fqi_mujoco import commands  # pylint: disable=g-import-not-at-top
    gc.freeze()
    gc.enable()
    if args.command == "reproduce":
      _writable_dir(args.out, "--out")
    for option in ("output", "video", "json"):
      target = getattr(args, option, None)
      if target is not None:
        _writable_dir(target.parent, f"--{option}")
    return getattr(commands, args.command)(args, reporter)
  except (_UserError, ValueError, OSError) as e:
    reporter.end_line()
    print(f"fqi-mujoco {args.command}: error: {e}", file=sys.stderr)
    return 2
  except KeyboardInterrupt:
    reporter.end_line()
    print(f"fqi-mujoco {args.command}: interrupted; every file already written is complete "
          f"(all are written atomically)", file=sys.stderr)
    return 130

