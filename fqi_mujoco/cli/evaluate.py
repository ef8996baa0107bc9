"""`fqi-mujoco evaluate`: its options, its run and what it writes."""

import argparse
import pathlib
from typing import Any

from fqi_mujoco.algorithm import closed_loop
from fqi_mujoco.cli import options
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP
from fqi_mujoco.problems import environments
from fqi_mujoco.storage import json_file, saved_model
from fqi_mujoco.studies import evaluation
from fqi_mujoco.studies.reproduce import Settings

MANIFEST = None


def add(sub: Any) -> None:
  """The `evaluate` subcommand's options."""
  d = Settings()
  p = sub.add_parser("evaluate", help=HELP["evaluate"])
  p.add_argument("model", type=pathlib.Path, help="a .npz written by solve or reproduce")
  p.add_argument("--episodes", type=options.positive_int, default=10, help="episodes (default 10)")
  p.add_argument(
    "--seed",
    type=options.non_negative_int,
    default=0,
    help="episode k runs with task_kwargs random = seed + k (default 0)",
  )
  p.add_argument("--json", type=pathlib.Path, help="write the scores as JSON")
  p.add_argument(
    "--video",
    type=pathlib.Path,
    help="write a .mp4, .webm or .gif of the first episode's first seconds",
  )
  options.video_options(p, d)
  options.quiet(p)


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  evaluation.check_protocol(episodes=args.episodes, seed=args.seed)
  saved = saved_model.load(args.model)
  settings = options.video_settings(args)
  env = environments.load(
    saved.domain, saved.task, task_kwargs={**saved.task_kwargs, "random": args.seed}
  )
  saved.check_matches(env)
  if args.video is not None:
    from fqi_mujoco.rendering import video  # noqa: PLC0415  # Loads GL: only when filming.

    video.check_video_settings(env, args.video, settings)
  scores = evaluation.evaluate(saved, episodes=args.episodes, seed=args.seed)
  if args.video is not None:
    trajectory = closed_loop.episode(env, saved.policy().bound_to(env)).head(10.0)
    video.render_trajectory(
      env, trajectory, args.video, settings, progress=lambda d, n: reporter.progress("video", d, n)
    )
  if args.json is not None:
    json_file.write_json(args.json, scores.as_dict())
  reporter.end_line()
  rows = [
    ("model", f"{args.model} ({saved.domain}/{saved.task})"),
    ("episodes", f"{args.episodes}, seeds {args.seed}..{args.seed + args.episodes - 1}"),
  ]
  for kind, score in scores.scores.items():
    rows.append(
      (
        kind,
        f"mean {score.mean:.1f}, min {score.min:.1f}, max {score.max:.1f}, std {score.std:.1f}",
      )
    )
  print(options.table(rows))
  return 0
