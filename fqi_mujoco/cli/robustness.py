"""`fqi-mujoco robustness`: its options, its run and what it writes."""

import argparse
import pathlib
from typing import Any

from fqi_mujoco.cli import options
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP

MANIFEST = "robustness.json"


def add(sub: Any) -> None:
  """The `robustness` subcommand's options."""
  from fqi_mujoco.studies.robustness import study as robustness  # noqa: PLC0415  # After the start-up step.

  p = options.grid_parser(sub, "robustness", HELP["robustness"])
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
    type=options.odd_steps,
    default=robustness.DEFAULT_STEPS,
    help=f"values per criterion, odd, >= 3 (default {robustness.DEFAULT_STEPS})",
  )
  p.add_argument(
    "--starts",
    type=options.positive_int,
    default=robustness.MIN_STARTS,
    help=f"starts per value, at least {robustness.MIN_STARTS} (default {robustness.MIN_STARTS})",
  )
  p.add_argument(
    "--seed", type=options.non_negative_int, default=100, help="first start's seed (default 100)"
  )
  p.add_argument(
    "--models",
    type=str,
    default=None,
    metavar="DIR",
    help="a benchmark's models/ folder: the learned entries' trained models",
  )
  p.add_argument("--no-video", action="store_true", help="skip the videos")
  options.call_timeout_option(p)
  options.ray_option(p)
  options.quiet(p)


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  # scipy.stats and the controllers: only for this command.
  from fqi_mujoco import controllers  # noqa: PLC0415
  from fqi_mujoco.studies.robustness import study as robustness_lib  # noqa: PLC0415

  chosen = options.problems_of(args)
  criteria = [name for name in args.criteria.split(",") if name]
  payload = robustness_lib.run(
    pathlib.Path(args.out),
    controllers=controllers.split_names(args.controllers),
    problems=chosen,
    criteria=criteria,
    steps=args.steps,
    starts=args.starts,
    seed=args.seed,
    videos=not args.no_video,
    models=None if args.models is None else pathlib.Path(args.models),
    call_timeout_s=args.call_timeout,
    **options.grid_options(args, reporter),
  )
  reporter.end_line()
  print(robustness_lib.markdown_tables(payload["scores"], criteria), end="")
  return 0
