"""The command line: `fqi-mujoco reproduce | solve | rollout | evaluate | leaderboard | study |
benchmark | robustness | tune | specs | bench`.

Each subcommand is one module of this package (`SUBCOMMANDS`): its options (`add`), its run
(`run`) and the manifest of the folder it writes (`MANIFEST`); when it renders is data
beside that list (`subcommands.RENDERS`), read before anything imports MuJoCo.
Their option defaults and choices come from the layers below (their settings dataclasses,
enums and constants: their one home), and the library's errors name its own parameters,
which `_as_options` turns into the options typed. No option can be abbreviated, in any
subcommand. Exit status: 0 when the command did its work (a solver that did not converge
is a warning on stderr and `converged: false` in what it wrote), 2 for a mistake you can
fix (a `ValidationError`: a bad option, file, environment or entry, reported in one line,
naming the option or the entry), 130 when interrupted, and 1 for a bug, which keeps its
traceback. Heavy imports (mujoco, dm_control, numba) wait for the start-up step, which
chooses the GL backend first: MuJoCo reads MUJOCO_GL once, when it is first imported.
"""

import argparse
import os
import pathlib
import re
import sys

from fqi_mujoco.cli import startup
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP, SUBCOMMANDS, renders, subcommand
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.storage import provenance

__all__ = ["build_parser", "console", "main"]


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
  """The parser of every subcommand, each declared by its own module; with `command`, of
  that one alone, the others only named with their help line (`subcommands.HELP`), so
  that a command imports only what it runs (a subcommand's options take their defaults
  and choices from its study)."""
  from fqi_mujoco.cli.parser import Parser  # noqa: PLC0415  # After the start-up step.

  parser = Parser(
    prog="fqi-mujoco",
    description="Fuzzy Q-iteration (Busoniu et al., 2007) on MuJoCo.",
  )
  parser.add_argument(
    "--version", action="version", version=f"fqi-mujoco {provenance.project_version()}"
  )
  sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
  for name in SUBCOMMANDS:
    if command is None or name == command:
      subcommand(name).add(sub)
    else:
      sub.add_parser(name, help=HELP[name], add_help=False)
  return parser


def _current_directory_importable() -> None:
  """Puts the current directory first on the module path, as `python -m` does, so that
  `--controllers myctl:make` finds myctl.py here; and on PYTHONPATH, for Ray's workers."""
  here = os.getcwd()
  if here not in sys.path and "" not in sys.path:
    sys.path.insert(0, here)
  paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
  if here not in paths:
    os.environ["PYTHONPATH"] = os.pathsep.join([here, *paths])


def console() -> int:
  """The `fqi-mujoco` program and `python -m fqi_mujoco`: `main` on the process's arguments,
  then the start-up module's `end`, since the process exits next. Returns the exit status."""
  status = main()
  startup.end()
  return status


def main(argv: list[str] | None = None) -> int:
  """Runs one subcommand; returns the exit status. A process that ends next calls
  `console` instead."""
  argv = list(sys.argv[1:] if argv is None else argv)
  _current_directory_importable()
  command = next((a for a in argv if not a.startswith("-")), "")
  reporter = Reporter(quiet="--quiet" in argv)
  try:
    startup.prepare(command=command, rendering=renders(command, argv), log=reporter.log)
  except ValidationError as e:
    print(f"fqi-mujoco {command}: error: {e}", file=sys.stderr)
    return 2
  # Only the named subcommand's options are built: `--help` and `--version` name each
  # subcommand and import none of their studies.
  args = build_parser(command if command in SUBCOMMANDS else "").parse_args(argv)
  provenance.read_commit_at_start()  # What its results file names (`provenance.record`).
  from fqi_mujoco.cli import options  # noqa: PLC0415  # Imported by the start-up step.

  try:
    files = ("video", "json", *(("out",) if args.command == "solve" else ()))
    for option in files:
      target = getattr(args, option, None)
      if target is not None:
        options.output_file(target, f"--{option}")
    return int(subcommand(args.command).run(args, reporter))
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


# The library's parameters every grid command names otherwise.
_COMMON_NAMES = {"ray_address": "--ray"}


def _as_options(message: str, args: argparse.Namespace) -> str:
  """The library's message, its parameter names written as the options the user typed.

  A leading parameter of the command's (`episodes must ...`) becomes its option
  (`--episodes must ...`); one with an underscore (`velocity_bounds`), or one the
  subcommand names otherwise (its OPTION_NAMES: `angle_cores_deg` is `--angle-cores`),
  becomes its option wherever it stands, and so does one in backticks (`episodes`), so
  that no option name need appear below the command line.
  """
  aliases = {
    **{k: "--" + k.replace("_", "-") for k in vars(args) if "_" in k},  # Unambiguous words.
    **_COMMON_NAMES,
    **getattr(subcommand(args.command), "OPTION_NAMES", {}),
  }
  for name, option in aliases.items():
    message = re.sub(rf"(?<![\w-]){re.escape(name)}\b", option, message)
  # A parameter named mid-message in backticks (`episodes`) is the command's option too.
  message = re.sub(
    r"`(\w+)`",
    lambda m: "--" + m[1].replace("_", "-") if m[1] in vars(args) else m[0],
    message,
  )
  first = message.split(" ", 1)[0].rstrip(":,")
  if first in vars(args) and first not in ("command", "study"):
    return "--" + first.replace("_", "-") + message[len(first) :]
  return message


def _what_is_complete(args: argparse.Namespace) -> str:
  """What an interrupted run left: the folder's state, by the subcommand's manifest."""
  manifest = subcommand(args.command).MANIFEST
  if manifest is None:
    return "every file is written atomically, so each output is complete or was not written"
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


if __name__ == "__main__":
  sys.exit(main())
