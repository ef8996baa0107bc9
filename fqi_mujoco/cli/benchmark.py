"""`fqi-mujoco benchmark`: its options, its run and what it writes."""

import argparse
import pathlib
from typing import Any

from fqi_mujoco import problems
from fqi_mujoco.cli import options
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.studies import evaluation

MANIFEST = "benchmark.json"


def add(sub: Any) -> None:
  """The `benchmark` subcommand's options."""
  from fqi_mujoco import controllers  # noqa: PLC0415  # After start-up.
  from fqi_mujoco.studies.benchmark import study as benchmark  # noqa: PLC0415  # After start-up.

  p = options.grid_parser(sub, "benchmark", HELP["benchmark"])
  default = ",".join(benchmark.DEFAULT_CONTROLLERS)
  p.add_argument(
    "--controllers",
    default=default,
    metavar="NAME,...",
    help=f"registered entries ({', '.join(controllers.registered())}; sac needs the rl "
    f"extra) and package.module:factory, found from the current directory too, each "
    f"with settings in brackets if it takes them: 'mpc[horizon_s=2,noise=0.25]' (quote "
    f"it for the shell) (default {default})",
  )
  p.add_argument(
    "--train-steps",
    type=options.positive_int,
    default=controllers.DEFAULT_TRAIN_STEPS,
    help=f"a learned entry's (sac) training budget, environment steps "
    f"(default {controllers.DEFAULT_TRAIN_STEPS})",
  )
  p.add_argument(
    "--train-seeds",
    type=options.ints_where(lambda v: v >= 0, "non-negative integers"),
    default=(0,),
    metavar="N,...",
    help="a learned entry's training seeds, a training and a row each, e.g. 0,1,2 "
    "(default 0, the tuning sweep's)",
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
    type=options.positive_int,
    default=10,
    help="suite tasks' episodes (default 10)",
  )
  p.add_argument(
    "--starts",
    type=options.positive_int,
    default=None,
    help="how many of the arm's starts, x0 first, then the study's rest states (default all)",
  )
  p.add_argument(
    "--near-goal",
    type=options.floats(),
    default=None,
    metavar="RAD,...",
    help="start every run near the problem's goal instead: for each offset, each of the "
    "goal's angles moved by minus and by plus it, at rest, for one of the problem's runs, "
    "scored on its scale (whether an entry holds the goal, apart from reaching it)",
  )
  p.add_argument(
    "--seed", type=options.non_negative_int, default=100, help="first episode's seed (default 100)"
  )
  p.add_argument(
    "--budgets",
    type=options.ints_where(lambda v: v >= 1, "positive integers"),
    default=(),
    metavar="N,...",
    help="also score each planner (mpc, cem, ilqg) at each budget of physics steps per "
    "control step, e.g. 1000,4000,16000, and plot return against budget",
  )
  p.add_argument(
    "--real-time",
    nargs="?",
    const="hold",
    default="off",
    choices=["off", "hold", "agent"],
    help="the plant does not wait, on this machine. hold (the default with no value): a "
    "control step that overruns its period leaves the previous action applied for the "
    "periods it overran; rows report the real-time factor and the missed deadlines. agent: "
    "each planner replans continuously and every control step applies its newest plan at "
    "that step, as MuJoCo MPC's agent; rows report the real-time factor, replans a second, "
    "the plan's age and the steps without a plan",
  )
  p.add_argument("--no-video", action="store_true", help="skip the videos")
  options.call_timeout_option(p)
  options.ray_option(p)
  options.quiet(p)


def _near_goal(problem: problems.Problem, offsets: tuple[float, ...]) -> problems.Problem:
  """The problem started near its goal, its refusal named as the option."""
  try:
    return problems.near_goal(problem, offsets)
  except ValidationError as e:
    raise ValidationError(f"--near-goal: {e}") from None


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  # scipy.stats and the controllers: only for this command.
  from fqi_mujoco import controllers  # noqa: PLC0415
  from fqi_mujoco.studies.benchmark import study as benchmark_lib  # noqa: PLC0415

  chosen = options.problems_of(args)
  if args.near_goal is not None:
    chosen = [_near_goal(p, args.near_goal) for p in chosen]
  evaluation.check_protocol(episodes=args.episodes, seed=args.seed)
  payload = benchmark_lib.run(
    pathlib.Path(args.out),
    controllers=controllers.split_names(args.controllers),
    problems=chosen,
    episodes=args.episodes,
    seed=args.seed,
    starts=args.starts,
    videos=not args.no_video,
    train_steps=args.train_steps,
    train_seeds=list(args.train_seeds),
    models=None if args.models is None else pathlib.Path(args.models),
    call_timeout_s=args.call_timeout,
    budgets=list(args.budgets),
    real_time={"off": False, "hold": True}.get(args.real_time, args.real_time),
    **options.grid_options(args, reporter),
  )
  reporter.end_line()
  print(benchmark_lib.markdown_table(payload["rows"]), end="")
  return 0
