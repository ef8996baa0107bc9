"""The subcommands behind `fqi-mujoco`: parsed options in, settings to the layers below."""

import argparse
import logging
import pathlib
import time
from typing import Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import closed_loop, durations, physics_partition, q_iteration
from fqi_mujoco.app.reporter import Reporter
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.experiments import (
  cells,
  environments,
  evaluation,
  paper_setup,
  problems,
  solving,
)
from fqi_mujoco.experiments import leaderboard as leaderboard_lib
from fqi_mujoco.experiments import reproduce as repro
from fqi_mujoco.rendering.video_settings import VideoSettings
from fqi_mujoco.storage import json_file, saved_model
from fqi_mujoco.tasks import two_link_arm

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

_PROTOCOL_OPTIONS = ("--episodes", "--seed")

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


def _base_problem(args: argparse.Namespace) -> problems.Problem:
  """The registered problem of --domain/--task, or an ad-hoc one for another task."""
  arm = args.domain == paper_setup.DOMAIN
  cores_given = args.angle_cores is not None or args.velocity_cores is not None
  if arm and cores_given:
    if args.sizes is not None:
      raise ValidationError(
        "--sizes and --angle-cores/--velocity-cores both set the arm's partition; give one"
      )
    return problems.arm_problem(
      args.angle_cores or paper_setup.ANGLE_CORES_DEG,
      args.velocity_cores or paper_setup.VELOCITY_CORES_DEG,
      angle_option="--angle-cores",
      velocity_option="--velocity-cores",
    )
  if (args.domain, args.task) in problems.PROBLEMS:
    return problems.get(args.domain, args.task)
  if args.sizes is None or args.velocity_bounds is None:
    problems.get(args.domain, args.task)  # Refuses, saying how to give an ad-hoc problem.
  try:
    return problems.ad_hoc(
      args.domain, args.task, sizes=args.sizes, velocity_bounds=_bounds(args.velocity_bounds)
    )
  except ValidationError as e:
    raise ValidationError(f"--domain {args.domain} --task {args.task}: {e}") from None


def _bounds(values: tuple[float, ...]) -> float | tuple[float, ...]:
  return values[0] if len(values) == 1 else values


def _problem(args: argparse.Namespace) -> problems.Problem:
  """The problem of --domain/--task with the options given on the command line."""
  arm_only = {
    "--angle-cores": args.angle_cores,
    "--velocity-cores": args.velocity_cores,
    "--goal-faces": args.goal_faces,
  }
  given = [name for name, value in arm_only.items() if value is not None]
  if given and args.domain != paper_setup.DOMAIN:
    raise ValidationError(f"{', '.join(given)}: only for two_link_arm, not {args.domain}")
  if args.velocity_bounds is not None and not all(0 < v < 1e6 for v in args.velocity_bounds):
    raise ValidationError(
      f"--velocity-bounds must be positive and below 1e6, got {list(args.velocity_bounds)}"
    )
  problem = _base_problem(args)
  changes: dict[str, object] = {}
  for option in ("algorithm", "eps", "gamma", "max_iterations", "action_repeat", "action_levels"):
    if getattr(args, option) is not None:
      changes[option] = getattr(args, option)
  if "algorithm" in changes:
    changes["algorithm"] = q_iteration.Algorithm(changes["algorithm"])
  if args.action_levels is not None and args.action_levels < 2:
    raise ValidationError(f"--action-levels must be >= 2, got {args.action_levels}")
  spacing = None if args.spacing is None else args.spacing.split(",")
  if spacing is not None:
    names = [sp.value for sp in physics_partition.Spacing]
    bad = [sp for sp in spacing if sp not in names]
    if bad:
      raise ValidationError(
        f"--spacing must be {' or '.join(names)} (one or one per dimension), got {bad}"
      )
  if args.goal_faces is not None:
    changes["task_kwargs"] = (("goal_faces", args.goal_faces),)
  try:
    return problem.with_overrides(
      sizes=None if args.angle_cores or args.velocity_cores else args.sizes,
      velocity_bounds=None if args.velocity_bounds is None else _bounds(args.velocity_bounds),
      spacing=None if spacing is None else (spacing[0] if len(spacing) == 1 else spacing),
      **changes,
    )
  except ValidationError as e:
    raise ValidationError(f"--sizes: {e}") from None


def solve(args: argparse.Namespace, reporter: Reporter) -> int:
  if args.out.suffix != ".npz":
    raise ValidationError(f"--out must end in .npz, got {str(args.out)!r}")
  problem = _problem(args)
  solved = solving.solve(problem, progress=reporter.progress)
  solved.save(args.out)
  result = solved.result
  if not result.converged:
    reporter.warn(f"warning: not converged within --max-iterations {problem.max_iterations}")
  reporter.end_line()
  clipped = [] if solved.model.clipped is None else list(solved.model.clipped)
  print(
    _table(
      [
        ("problem", problem.name),
        ("sets x actions", f"{solved.model.n_sets} x {solved.model.n_actions}"),
        ("model build", f"{solved.build_seconds:.2f} s"),
        (
          problem.algorithm.value,
          f"{result.iterations} iterations, {result.status.value}, {result.solve_seconds:.2f} s",
        ),
        (
          "clipped next states",
          ", ".join(f"{d.name} {c:.1%}" for d, c in zip(solved.model.partition.dimensions, clipped))
          or "none",
        ),
        ("saved", str(args.out)),
      ]
    )
  )
  return 0  # Not converged is a warning (above) and `converged` False in the file.


def _start_state(args: argparse.Namespace, saved: saved_model.SavedModel) -> tuple[float, ...]:
  size = saved.partition.ndim
  if args.x0 is None:
    if saved.domain != paper_setup.DOMAIN:
      names = ", ".join(d.name for d in saved.partition.dimensions)
      raise ValidationError(f"--x0 is needed for {saved.domain}: {size} numbers ({names})")
    return tuple(paper_setup.X0)
  if len(args.x0) != size:
    names = ", ".join(d.name for d in saved.partition.dimensions)
    raise ValidationError(f"--x0 must have {size} numbers ({names}), got {len(args.x0)}")
  return tuple(args.x0)


def rollout(args: argparse.Namespace, reporter: Reporter) -> int:
  saved = saved_model.load(args.model)
  x0 = _start_state(args, saved)
  task_kwargs: dict[str, object] = {**saved.task_kwargs, "time_limit": args.seconds}
  if saved.domain == paper_setup.DOMAIN:
    task_kwargs["initial_state"] = x0  # The arm's task checks x0 itself (|velocity| <= 2 pi).
  try:
    env = environments.load(saved.domain, saved.task, task_kwargs=task_kwargs)
  except ValidationError as e:
    raise ValidationError(f"--x0: {e}") from None
  saved.check_matches(env)
  settings = _video_settings(args)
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
  print(_table(rows + ([("video", str(args.video))] if args.video else [])))
  return 0


def evaluate(args: argparse.Namespace, reporter: Reporter) -> int:
  evaluation.check_protocol(episodes=args.episodes, seed=args.seed, names=_PROTOCOL_OPTIONS)
  saved = saved_model.load(args.model)
  settings = _video_settings(args)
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
  print(_table(rows))
  return 0


def leaderboard(args: argparse.Namespace, reporter: Reporter) -> int:
  chosen = _chosen(args)
  episodes = args.episodes if args.episodes is not None else (1 if args.quick else 10)
  evaluation.check_protocol(episodes=episodes, seed=args.seed, names=_PROTOCOL_OPTIONS)
  if args.quick:
    chosen = [leaderboard_lib.quick_problem(p) for p in chosen]
  payload = leaderboard_lib.run(
    pathlib.Path(args.out),
    chosen=chosen,
    episodes=episodes,
    seed=args.seed,
    videos=not args.no_video,
    **_grid_options(args, reporter),
  )
  reporter.end_line()
  print(leaderboard_lib.markdown_table(payload["rows"]), end="")
  return 0


def study(args: argparse.Namespace, reporter: Reporter) -> int:
  if args.build_chunks is not None and args.ray is None:
    raise ValidationError("--build-chunks splits the model builds into Ray tasks: it needs --ray")
  from fqi_mujoco.experiments import study as study_lib  # noqa: PLC0415

  chunks = 0 if args.ray is None else (args.build_chunks or study_lib.DEFAULT_BUILD_CHUNKS)
  payload = study_lib.run(  # It checks the levels and rewards, naming them as options.
    pathlib.Path(args.out),
    levels=args.levels,
    rewards=args.rewards.split(","),
    refine_ts=args.refine_ts,
    build_chunks=chunks,
    **_grid_options(args, reporter),
  )
  reporter.end_line()
  print(study_lib.markdown_table(payload["cells"]), end="")
  return 0


def benchmark(args: argparse.Namespace, reporter: Reporter) -> int:
  # scipy.stats and the controllers: only for this command.
  from fqi_mujoco.experiments import benchmark as benchmark_lib  # noqa: PLC0415
  from fqi_mujoco.experiments import scoring  # noqa: PLC0415

  chosen = _chosen(args)
  evaluation.check_protocol(episodes=args.episodes, seed=args.seed, names=_PROTOCOL_OPTIONS)
  payload = benchmark_lib.run(
    pathlib.Path(args.out),
    entries=[name for name in args.controllers.split(",") if name],
    chosen=chosen,
    episodes=args.episodes,
    seed=args.seed,
    starts=scoring.ARM_STARTS if args.starts is None else args.starts,
    videos=not args.no_video,
    train_steps=args.train_steps,
    train_seed=args.train_seed,
    models=None if args.models is None else pathlib.Path(args.models),
    **_grid_options(args, reporter),
  )
  reporter.end_line()
  print(benchmark_lib.markdown_table(payload["rows"]), end="")
  return 0


def robustness(args: argparse.Namespace, reporter: Reporter) -> int:
  # scipy.stats and the controllers: only for this command.
  from fqi_mujoco.experiments import robustness as robustness_lib  # noqa: PLC0415

  chosen = _chosen(args)
  criteria = [name for name in args.criteria.split(",") if name]
  payload = robustness_lib.run(
    pathlib.Path(args.out),
    entries=[name for name in args.controllers.split(",") if name],
    chosen=chosen,
    criteria=criteria,
    steps=args.steps,
    starts=args.starts,
    seed=args.seed,
    videos=not args.no_video,
    models=None if args.models is None else pathlib.Path(args.models),
    **_grid_options(args, reporter),
  )
  reporter.end_line()
  print(robustness_lib.markdown_tables(payload["scores"], criteria), end="")
  return 0


def tune(args: argparse.Namespace, reporter: Reporter) -> int:
  from fqi_mujoco.experiments import tuning  # noqa: PLC0415  # scipy: only for this command.

  table = tuning.sweep(
    args.entry,
    problem_names=None if args.problems is None else args.problems.split(","),
    setting_indices=args.settings,
    models=None if args.models is None else pathlib.Path(args.models),
    train_steps=args.train_steps,
    log=reporter.log,
  )
  reporter.end_line()
  print(table)
  return 0


def _grid_options(args: argparse.Namespace, reporter: Reporter) -> dict[str, Any]:
  """What every grid command passes its experiment: the engine, the folder's option, the log."""
  engine = "local" if args.ray is None else "ray"
  runner = cells.Runner(
    engine=engine, ray_address=args.ray or None, log=reporter.log, progress=reporter.progress
  )
  return {"runner": runner, "option": "--out"}


def _chosen(args: argparse.Namespace) -> list[problems.Problem]:
  """--problems as registered problems (default: all of them)."""
  if args.problems is None:
    return list(problems.PROBLEMS.values())
  return [problems.get(*_domain_task(name)) for name in args.problems.split(",")]


def _domain_task(name: str) -> tuple[str, str]:
  if name.count("/") != 1:
    raise ValidationError(f"--problems entries must be DOMAIN/TASK, got {name!r}")
  domain, task = name.split("/")
  return domain, task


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
      f"{env.physics.timestep()} s ({durations.n_substeps(env)} substeps per control step)",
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
  from fqi_mujoco.experiments import speed  # noqa: PLC0415  # scipy: only for the bench.

  sizes = None if args.growth is None else args.growth.split(",")
  report = speed.run(
    quick=args.quick, sizes=sizes, repeats=args.repeats, log=reporter.log, option="--growth"
  )
  print(speed.format_table(report))
  if args.json is not None:
    json_file.write_json(args.json, report)
  return 0
