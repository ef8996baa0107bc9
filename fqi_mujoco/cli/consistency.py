"""`fqi-mujoco consistency`: its options, its run and what it writes."""

import argparse
import pathlib
from typing import Any

from fqi_mujoco.cli import options
from fqi_mujoco.cli.parser import Parser
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP
from fqi_mujoco.errors import ValidationError

MANIFEST = "study.json"


def add(sub: Any) -> None:
  """The `study` subcommand's options."""
  p = sub.add_parser("study", help=HELP["study"])
  studies = p.add_subparsers(dest="study", required=True, metavar="STUDY", parser_class=Parser)
  p = studies.add_parser("consistency", help="denser cores: does the controller approach the best?")
  p.add_argument("--out", type=str, required=True, help="directory for the study's files")
  p.add_argument(
    "--levels",
    type=options.levels,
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
  options.ray_option(p)
  p.add_argument(
    "--build-chunks",
    type=options.positive_int,
    default=None,
    help="with --ray: split each model build into this many Ray tasks (if not given: 4, "
    "study.DEFAULT_BUILD_CHUNKS)",
  )
  options.quiet(p)
  p = studies.add_parser(
    "cluster-time", help="a level's solve on a Ray cluster: per-block rates measured here, scaled"
  )
  p.add_argument("--out", type=str, required=True, help="directory for projection.json and .md")
  p.add_argument(
    "--level", type=options.level, default=3, metavar="L", help="the level (default 3)"
  )
  p.add_argument(
    "--blocks",
    type=options.positive_int,
    default=64,
    help="blocks the level's rows split into (default 64); a sample of them is built",
  )
  p.add_argument(
    "--sample",
    type=options.positive_int,
    default=2,
    help="blocks built and swept at once, one a core (default 2)",
  )
  p.add_argument(
    "--workers",
    type=options.ints_where(lambda v: v >= 1, ">= 1"),
    default=None,
    metavar="W,...",
    help="cluster sizes to project (if not given: 8,32,128,512, cluster_time.DEFAULT_WORKERS)",
  )
  p.add_argument(
    "--bandwidth-gbit",
    type=options.positive_float,
    default=None,
    help="the driver's link, Gb/s, that every exchanged byte crosses (if not given: 10, "
    "cluster_time.DEFAULT_BANDWIDTH)",
  )
  p.add_argument(
    "--calibrate",
    type=options.levels,
    default=(0, 1),
    metavar="L,...",
    help="lower levels whose iterations to eps are measured beside the bound (default 0,1)",
  )
  options.quiet(p)


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  if args.study == "cluster-time":
    return _cluster_time(args, reporter)
  if args.build_chunks is not None and args.ray is None:
    raise ValidationError("--build-chunks splits the model builds into Ray tasks: it needs --ray")
  from fqi_mujoco.studies import consistency as study_lib  # noqa: PLC0415

  chunks = 0 if args.ray is None else (args.build_chunks or study_lib.DEFAULT_BUILD_CHUNKS)
  payload = study_lib.run(  # It checks the levels and rewards, naming them as options.
    pathlib.Path(args.out),
    levels=args.levels,
    rewards=args.rewards.split(","),
    refine_ts=args.refine_ts,
    build_chunks=chunks,
    **options.grid_options(args, reporter),
  )
  reporter.end_line()
  print(study_lib.markdown_table(payload["cells"]), end="")
  return 0


def _cluster_time(args: argparse.Namespace, reporter: Reporter) -> int:
  from fqi_mujoco.studies import cluster_time  # noqa: PLC0415

  payload = cluster_time.run(
    pathlib.Path(args.out),
    level=args.level,
    blocks=args.blocks,
    sample=args.sample,
    workers=args.workers or cluster_time.DEFAULT_WORKERS,
    bandwidth=cluster_time.DEFAULT_BANDWIDTH
    if args.bandwidth_gbit is None
    else args.bandwidth_gbit * 1e9 / 8,
    calibrate=args.calibrate,
    log=reporter.log,
  )
  reporter.end_line()
  print(cluster_time.markdown_table(payload), end="")
  return 0
