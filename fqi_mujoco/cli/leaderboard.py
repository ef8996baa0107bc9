"""`fqi-mujoco leaderboard`: its options, its run and what it writes."""

import argparse
import pathlib
from typing import Any

from fqi_mujoco.cli import options
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP
from fqi_mujoco.studies import evaluation
from fqi_mujoco.studies import leaderboard as leaderboard_lib

MANIFEST = "leaderboard.json"


def add(sub: Any) -> None:
  """The `leaderboard` subcommand's options."""
  p = options.grid_parser(sub, "leaderboard", HELP["leaderboard"])
  p.add_argument(
    "--episodes",
    type=options.positive_int,
    default=None,
    help="episodes (default 10; 1 with --quick)",
  )
  p.add_argument("--seed", type=options.non_negative_int, default=0, help="first episode's seed")
  p.add_argument(
    "--quick",
    action="store_true",
    help="5 cores a dimension (and 1 episode unless --episodes is given): a smoke run",
  )
  p.add_argument("--no-video", action="store_true", help="skip the videos")
  options.ray_option(p)
  options.quiet(p)


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  chosen = options.problems_of(args)
  episodes = args.episodes if args.episodes is not None else (1 if args.quick else 10)
  evaluation.check_protocol(episodes=episodes, seed=args.seed)
  if args.quick:
    chosen = [leaderboard_lib.quick_problem(p) for p in chosen]
  payload = leaderboard_lib.run(
    pathlib.Path(args.out),
    problems=chosen,
    episodes=episodes,
    seed=args.seed,
    videos=not args.no_video,
    **options.grid_options(args, reporter),
  )
  reporter.end_line()
  print(leaderboard_lib.markdown_table(payload["rows"]), end="")
  return 0
