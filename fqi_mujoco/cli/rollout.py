"""`fqi-mujoco rollout`: its options, its run and what it writes."""

import argparse
import logging
import pathlib
from typing import Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco import problems, tasks
from fqi_mujoco.algorithm import closed_loop
from fqi_mujoco.algorithm.policy import PolicyKind
from fqi_mujoco.cli import options
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import environments
from fqi_mujoco.storage import json_file, saved_model
from fqi_mujoco.studies.reproduce import Settings

MANIFEST = None


def add(sub: Any) -> None:
  """The `rollout` subcommand's options."""
  d = Settings()
  policies = [k.value for k in PolicyKind]  # INTERPOLATED first: the default.
  p = sub.add_parser("rollout", help=HELP["rollout"])
  p.add_argument("model", type=pathlib.Path, help="a .npz written by solve or reproduce")
  p.add_argument(
    "--x0",
    type=options.floats(),
    default=None,
    metavar="X,...",
    help="initial state (qpos then qvel: as many numbers as the task's state has); for "
    "two_link_arm, rad and rad/s with velocities within +-2 pi (default: the paper's)",
  )
  p.add_argument("--seconds", type=options.positive_float, default=d.seconds, help="duration, s")
  p.add_argument("--policy", choices=policies, default=policies[0])
  p.add_argument("--video", type=pathlib.Path, help="write a .mp4, .webm or .gif of the rollout")
  p.add_argument("--json", type=pathlib.Path, help="write the trajectory as JSON")
  options.video_options(p, d)
  options.quiet(p)


def _start_state(args: argparse.Namespace, saved: saved_model.SavedModel) -> tuple[float, ...]:
  size = saved.partition.ndim
  if args.x0 is None:
    # A problem with fixed starts runs from its first (the arm's: Fig. 3's x0) by default.
    name = f"{saved.domain}/{saved.task}"
    registered = problems.named(name) if name in problems.names() else None
    if registered is None or not registered.protocol.fixed:
      names = ", ".join(d.name for d in saved.partition.dimensions)
      raise ValidationError(f"--x0 is needed for {saved.domain}: {size} numbers ({names})")
    return tuple(registered.protocol.starts[0])
  if len(args.x0) != size:
    names = ", ".join(d.name for d in saved.partition.dimensions)
    raise ValidationError(f"--x0 must have {size} numbers ({names}), got {len(args.x0)}")
  return tuple(args.x0)


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  saved = saved_model.load(args.model)
  x0 = _start_state(args, saved)
  task_kwargs: dict[str, object] = {**saved.task_kwargs, "time_limit": args.seconds}
  if saved.domain in tasks.DOMAINS:
    task_kwargs["initial_state"] = x0  # Our tasks check x0 themselves (the arm: |v| <= 2 pi).
  try:
    env = environments.load(saved.domain, saved.task, task_kwargs=task_kwargs)
  except ValidationError as e:
    raise ValidationError(f"--x0: {e}") from None
  saved.check_matches(env)
  settings = options.video_settings(args)
  if args.video is not None:
    from fqi_mujoco.rendering import video  # noqa: PLC0415  # Loads GL: only when filming.

    video.check_video_settings(env, args.video, settings)
  # dm_control logs a diverging state's MuJoCo warning before raising PhysicsError, whose
  # message holds it too: the one-line error below says it once.
  absl_logger = logging.getLogger("absl")
  level = absl_logger.level
  absl_logger.setLevel(logging.ERROR)
  try:
    trajectory = closed_loop.closed_loop(
      env, saved.policy(args.policy), np.array(x0), seconds=args.seconds, gamma=saved.gamma
    )
  except control.PhysicsError as e:
    raise ValidationError(f"--x0 {list(x0)}: the physics diverged from there ({e})") from None
  finally:
    absl_logger.setLevel(level)
  if args.video is not None:
    video.render_trajectory(
      env, trajectory, args.video, settings, progress=lambda d, n: reporter.progress("video", d, n)
    )
  if args.json is not None:
    json_file.write_json(
      args.json,
      {
        "x0": list(x0),
        "policy": args.policy,
        "times": trajectory.times.tolist(),
        "states": trajectory.states.tolist(),
        "actions": trajectory.actions.tolist(),
        "rewards": trajectory.rewards.tolist(),
        "time_to_goal_s": trajectory.time_to_goal_s,
        "stays_in_goal": trajectory.stays_in_goal,
        "discounted_return": trajectory.discounted_return,
        "total_reward": trajectory.total_reward,
      },
    )
  reporter.end_line()
  goal = trajectory.time_to_goal_s
  rows = [
    ("model", f"{args.model} ({saved.algorithm}, {saved.iterations} iterations)"),
    ("x0", str(list(x0))),
  ]
  if trajectory.in_goal is not None:
    rows.append(("goal", "not reached for good" if goal is None else f"for good at {goal:.2f} s"))
  rows += [
    ("return", f"{trajectory.total_reward:.3f}"),
    ("discounted return", f"{trajectory.discounted_return:.3f}"),
  ]
  print(options.table(rows + ([("video", str(args.video))] if args.video else [])))
  return 0
