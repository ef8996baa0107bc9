"""`fqi-mujoco tune`: its options, its run and what it writes."""

import argparse
import pathlib
from typing import Any

from fqi_mujoco.cli import options
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP

MANIFEST = None


def add(sub: Any) -> None:
  """The `tune` subcommand's options."""
  from fqi_mujoco import controllers  # noqa: PLC0415  # After start-up.
  from fqi_mujoco.studies.tuning import baselines as tuning  # noqa: PLC0415
  from fqi_mujoco.studies.tuning import planners as planner_tuning  # noqa: PLC0415  # After start-up.

  p = sub.add_parser("tune", help=HELP["tune"])
  p.add_argument(
    "entry",
    choices=sorted({*tuning.GRIDS, *planner_tuning.SWEEPS}),
    help="the entry whose settings are swept (lqr and sac over a grid, the others one "
    "setting at a time; fqi-scale is fqi at cartpole swingup's largest swept grid)",
  )
  p.add_argument(
    "--out",
    default=None,
    metavar="FILE.json",
    help="keep the sweep's rows here as JSON as they are measured",
  )
  p.add_argument(
    "--problems",
    default=None,
    metavar="DOMAIN/TASK,...",
    help="a subset of the entry's tuning problems (default all of them)",
  )
  p.add_argument(
    "--settings",
    type=options.ints_where(lambda v: v >= 0, "indices >= 0"),
    default=None,
    metavar="I,...",
    help="a subset of the grid's settings, by index (default all): splits a sweep across processes",
  )
  p.add_argument(
    "--models",
    type=options.directory,
    default=None,
    metavar="DIR",
    help="sac: the folder its trained models are kept in, so a sweep resumes (default a "
    "temporary one)",
  )
  p.add_argument(
    "--train-steps",
    type=options.positive_int,
    default=None,
    help=f"sac: the training budget, environment steps (default "
    f"{controllers.DEFAULT_TRAIN_STEPS}, the benchmark's)",
  )
  options.quiet(p)


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  from fqi_mujoco.errors import ValidationError  # noqa: PLC0415
  from fqi_mujoco.studies.tuning import baselines as tuning  # noqa: PLC0415
  from fqi_mujoco.studies.tuning import planners as planner_tuning  # noqa: PLC0415  # scipy: here only.

  if args.entry in planner_tuning.SWEEPS:
    given = [f"--{n}" for n in ("settings", "models", "train_steps") if getattr(args, n)]
    if given:
      raise ValidationError(
        f"{given[0].replace('_', '-')} applies only to the entries that "
        f"train or have a grid ({', '.join(sorted(tuning.GRIDS))})"
      )
    table = planner_tuning.coordinate_sweep(
      args.entry,
      problem_names=None if args.problems is None else args.problems.split(","),
      out=None if args.out is None else pathlib.Path(args.out),
      log=reporter.log,
    )
    reporter.end_line()
    print(table)
    return 0
  table = tuning.sweep(
    args.entry,
    problem_names=None if args.problems is None else args.problems.split(","),
    setting_indices=args.settings,
    models=None if args.models is None else pathlib.Path(args.models),
    train_steps=args.train_steps,
    out=None if args.out is None else pathlib.Path(args.out),
    log=reporter.log,
  )
  reporter.end_line()
  print(table)
  return 0
