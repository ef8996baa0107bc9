"""`fqi-mujoco bench`: its options, its run and what it writes."""

import argparse
import pathlib
from typing import Any

from fqi_mujoco.cli import options
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP
from fqi_mujoco.storage import json_file, provenance

MANIFEST = None
OPTION_NAMES = {"sizes": "--growth"}  # The library's parameters this command names otherwise.


def add(sub: Any) -> None:
  """The `bench` subcommand's options."""
  p = sub.add_parser("bench", help=HELP["bench"])
  p.add_argument("--quick", action="store_true", help="a seconds-long smoke run at small sizes")
  p.add_argument(
    "--growth",
    type=str,
    default=None,
    metavar="NA:NV,...",
    help="growth points as angle:velocity cores per dimension, e.g. 12:7,24:13",
  )
  p.add_argument(
    "--repeats", type=options.positive_int, default=None, help="repetitions per timing"
  )
  p.add_argument(
    "--ray-workers",
    type=options.ints_where(lambda v: v >= 1, "integers >= 1"),
    default=None,
    metavar="N,...",
    help="also time Algorithm 1 on a local Ray cluster of each many workers against the "
    "local solve (the ray extra)",
  )
  p.add_argument(
    "--against",
    default=None,
    metavar="PYTHON",
    help="also time the start-up (--help, reproduce --no-video) against this Python's "
    "fqi-mujoco (another release's environment), alternately in the same run",
  )
  p.add_argument("--json", type=pathlib.Path, help="also write the figures as JSON")
  options.quiet(p)


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  from fqi_mujoco.studies.speed import bench as speed  # noqa: PLC0415  # scipy: only here.
  from fqi_mujoco.studies.speed import table as speed_table  # noqa: PLC0415

  sizes = None if args.growth is None else args.growth.split(",")
  if args.ray_workers is not None:
    from fqi_mujoco.runner import cells  # noqa: PLC0415

    cells.check_engine("ray")  # Refused in one line before anything is timed.
  if args.against is not None:
    from fqi_mujoco.studies.speed import startup  # noqa: PLC0415

    startup.check_python(args.against)  # Refused in one line before anything is timed.
  report = speed.run(quick=args.quick, sizes=sizes, repeats=args.repeats, log=reporter.log)
  if args.against is not None:
    repeats = args.repeats or (1 if args.quick else 5)
    report["startup"] = startup.startup_section(args.against, repeats, reporter.log)
  if args.ray_workers is not None:
    from fqi_mujoco.studies.speed import ray as ray_speed  # noqa: PLC0415  # Ray: only here.

    report["ray_solve"] = ray_speed.ray_section(args.ray_workers, args.quick, reporter.log)
  print(speed_table.format_table(report))
  if args.json is not None:
    json_file.write_json(args.json, {**report, **provenance.record()})
  return 0
