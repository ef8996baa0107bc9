"""The subcommands behind `fqi-mujoco`: parsed options in, settings to the layers below."""

import argparse
import pathlib
import time

import numpy as np

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm import closed_loop, fuzzy_model, q_iteration, state
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.app import bench as bench_lib
from fqi_mujoco.app.reporter import Reporter
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.experiments import paper_setup
from fqi_mujoco.experiments import reproduce as repro
from fqi_mujoco.rendering.video import VideoSettings
from fqi_mujoco.storage import json_file, saved_model
from fqi_mujoco.tasks import two_link_arm

__all__ = ["reproduce", "solve", "rollout", "specs", "bench"]

# How errors name the settings on the command line.
_OPTION_NAMES = {
  "out": "--out",
  "angle_cores_deg": "--angle-cores",
  "velocity_cores_deg": "--velocity-cores",
}


def _table(rows: list[tuple[str, str]]) -> str:
  width = max(len(k) for k, _ in rows)
  return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def _video_settings(args: argparse.Namespace) -> VideoSettings:
  return VideoSettings(camera=args.camera, width=args.width, height=args.height, fps=args.fps)


def _arm_partition(args: argparse.Namespace) -> ProductPartition:
  return paper_setup.arm_partition(
    args.angle_cores,
    args.velocity_cores,
    angle_option="--angle-cores",
    velocity_option="--velocity-cores",
  )


def reproduce(args: argparse.Namespace, reporter: Reporter) -> int:
  start = time.perf_counter()
  if not args.out.strip():  # pathlib would read "" as the current directory.
    raise ValidationError(f"--out must name a directory, got {args.out!r}")
  settings = repro.Settings(
    out=pathlib.Path(args.out),
    eps=args.eps,
    gamma=args.gamma,
    max_iterations=args.max_iterations,
    seconds=args.seconds,
    angle_cores_deg=tuple(args.angle_cores),
    velocity_cores_deg=tuple(args.velocity_cores),
    goal_faces=two_link_arm.goal_faces_of(args.goal_faces),
    video=not args.no_video,
    video_settings=_video_settings(args),
  )
  results = repro.run(
    settings,
    log=reporter.log,
    warn=reporter.warn,
    progress=reporter.progress,
    option_names=_OPTION_NAMES,
  )
  loop = results["closed_loop"]
  rows = [
    ("sets x actions", f"{results['n_sets']} x {results['n_actions']}"),
    ("model build", f"{results['build_seconds']:.2f} s"),
    ("theta*", f"Bellman residual {results['theta_star_residual']:.1e}"),
  ]
  for name in ("serial", "parallel"):
    r = results[name]
    within = r["iterations_to_tolerance"]
    rows.append(
      (
        name,
        f"{r['iterations']} iterations "
        f"({'converged' if r['converged'] else 'NOT converged'}), "
        f"within {results['tolerance']:g} of theta* at "
        f"{'never' if within is None else f'l = {within}'}, "
        f"{r['solve_seconds']:.2f} s",
      )
    )
  goal = loop["time_to_goal_s"]
  rows += [
    ("goal from x0", "not reached for good" if goal is None else f"{goal:.2f} s"),
    ("discounted return", f"{loop['discounted_return']:.3f}"),
    ("wall time", f"{time.perf_counter() - start:.2f} s"),
    (
      "files",
      f"{args.out}/: results.json, " + ", ".join(f["path"] for f in results["files"].values()),
    ),
  ]
  reporter.end_line()
  print("fqi-mujoco reproduce (Busoniu et al. 2007, Section VI)\n" + _table(rows))
  return 0


def solve(args: argparse.Namespace, reporter: Reporter) -> int:
  if args.output.suffix != ".npz":
    raise ValidationError(f"--output must end in .npz, got {str(args.output)!r}")
  goal_faces = two_link_arm.goal_faces_of(args.goal_faces)
  env = tasks.load(
    paper_setup.DOMAIN, paper_setup.TASK, task_kwargs={"goal_faces": goal_faces.value}
  )
  partition = _arm_partition(args)
  acts = actions_lib.bound_levels(env.action_spec())
  model = fuzzy_model.build_model(
    env, partition, acts, progress=lambda d, n: reporter.progress("model", d, n)
  )
  result = q_iteration.q_iteration(
    model,
    algorithm=args.algorithm,
    gamma=args.gamma,
    eps=args.eps,
    max_iterations=args.max_iterations,
    callback=lambda l, _: reporter.progress(args.algorithm, l, None),
  )
  saved_model.save_result(
    args.output,
    result,
    model,
    domain=paper_setup.DOMAIN,
    task=paper_setup.TASK,
    task_kwargs={"goal_faces": goal_faces.value},
    env=env,
  )
  if not result.converged:
    reporter.warn(f"warning: not converged within --max-iterations {args.max_iterations}")
  reporter.end_line()
  print(
    _table(
      [
        ("sets x actions", f"{model.n_sets} x {model.n_actions}"),
        (
          args.algorithm,
          f"{result.iterations} iterations, {result.status.value}, {result.solve_seconds:.2f} s",
        ),
        ("saved", str(args.output)),
      ]
    )
  )
  return 0 if result.converged else 1


def rollout(args: argparse.Namespace, reporter: Reporter) -> int:
  saved = saved_model.load(args.model)
  # The task itself checks x0 (its velocities must lie within the arm's bound).
  try:
    env = tasks.load(
      saved.domain,
      saved.task,
      task_kwargs={**saved.task_kwargs, "time_limit": args.seconds, "initial_state": args.x0},
    )
  except ValidationError as e:
    raise ValidationError(f"--x0: {e}") from None
  saved.check_matches(env)
  settings = _video_settings(args)
  if args.video is not None:
    from fqi_mujoco.rendering import video  # noqa: PLC0415  # Loads GL: only when filming.

    video.check_video_settings(env, args.video, settings)
  trajectory = closed_loop.closed_loop(
    env, saved.policy(args.policy), np.array(args.x0), seconds=args.seconds, gamma=saved.gamma
  )
  if args.video is not None:
    video.render_trajectory(
      env, trajectory, args.video, settings, progress=lambda d, n: reporter.progress("video", d, n)
    )
  if args.json is not None:
    json_file.write_json(
      args.json,
      {
        "x0": list(args.x0),
        "policy": args.policy,
        "times": trajectory.times.tolist(),
        "states": trajectory.states.tolist(),
        "actions": trajectory.actions.tolist(),
        "rewards": trajectory.rewards.tolist(),
        "time_to_goal_s": trajectory.time_to_goal_s,
        "stays_in_goal": trajectory.stays_in_goal,
        "discounted_return": trajectory.discounted_return,
      },
    )
  reporter.end_line()
  goal = trajectory.time_to_goal_s
  print(
    _table(
      [
        ("model", f"{args.model} ({saved.algorithm}, {saved.iterations} iterations)"),
        ("x0", str(list(args.x0))),
        ("goal", "not reached for good" if goal is None else f"for good at {goal:.2f} s"),
        ("discounted return", f"{trajectory.discounted_return:.3f}"),
      ]
      + ([("video", str(args.video))] if args.video else [])
    )
  )
  return 0


def specs(args: argparse.Namespace, reporter: Reporter) -> int:
  del args, reporter
  env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK)
  a = env.action_spec()
  rows = [
    ("domain / task", f"{paper_setup.DOMAIN} / {paper_setup.TASK}"),
    ("action", f"shape {a.shape}, min {a.minimum.tolist()}, max {a.maximum.tolist()} N m"),
  ]
  rows += [
    (f"observation {k}", f"shape {v.shape}, {v.dtype}") for k, v in env.observation_spec().items()
  ]
  rows += [
    ("control timestep", f"{env.control_timestep()} s"),
    (
      "physics timestep",
      f"{env.physics.timestep()} s ({state.n_substeps(env)} substeps per control step)",
    ),
    ("time limit", f"{two_link_arm.DEFAULT_TIME_LIMIT} s (default)"),
    (
      "reward",
      f"0 in the goal box |a| <= {np.rad2deg(two_link_arm.ANGLE_TOLERANCE):g} "
      f"deg, |a'| <= {two_link_arm.VELOCITY_TOLERANCE:g} rad/s, else -1",
    ),
  ]
  print(_table(rows))
  return 0


def bench(args: argparse.Namespace, reporter: Reporter) -> int:
  sizes = None if args.sizes is None else args.sizes.split(",")
  report = bench_lib.run(
    quick=args.quick, sizes=sizes, repeats=args.repeats, log=reporter.log, option="--sizes"
  )
  print(bench_lib.format_table(report))
  if args.json is not None:
    json_file.write_json(args.json, report)
  return 0
