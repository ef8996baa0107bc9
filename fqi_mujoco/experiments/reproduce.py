"""The paper's experiment end to end: model, both solvers, theta*, closed loop, figures, video."""

from collections.abc import Callable
import dataclasses
import pathlib
import time
from typing import Any

import numpy as np

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm import builder, closed_loop, fixed_point, memory, q_iteration
from fqi_mujoco.algorithm.policy import InterpolatedPolicy
from fqi_mujoco.experiments import convergence, paper_setup
from fqi_mujoco.rendering.video import VideoSettings
from fqi_mujoco.storage import provenance, saved_model
from fqi_mujoco.storage.results_dir import ResultsDirectory
from fqi_mujoco.tasks.two_link_arm import GoalFaces

__all__ = ["Settings", "run", "SWEEP_ORDER", "iterations_to_tolerance"]

SWEEP_ORDER = (
  "sets in the partition's order (first state dimension a1 fastest, as the "
  "authors' toolbox), actions inner"
)


@dataclasses.dataclass(frozen=True)
class Settings:
  """What `fqi-mujoco reproduce` runs; the defaults are the paper's (their one home).

  Attributes:
    out: the results directory; a run replaces it whole.
    eps: the solvers' stop rule, ||theta_l+1 - theta_l||_inf <= eps.
    gamma: discount.
    max_iterations: at most this many sweeps per solver.
    seconds: closed-loop duration, a multiple of Ts.
    angle_cores_deg, velocity_cores_deg: the partition, deg and deg/s.
    goal_faces: whether a state on the goal box's faces is inside.
    x0: the closed loop's start [a1, a2, a1', a2'], rad and rad/s.
    video: whether to render trajectory.mp4.
    video_settings: its camera, size and rate.
    tolerance: Fig. 4's tolerance on ||theta_l - theta*||_inf.
  """

  out: pathlib.Path = pathlib.Path("results")
  eps: float = q_iteration.DEFAULT_EPS
  gamma: float = paper_setup.GAMMA
  max_iterations: int = q_iteration.DEFAULT_MAX_ITERATIONS
  seconds: float = 10.0
  angle_cores_deg: tuple[float, ...] = paper_setup.ANGLE_CORES_DEG
  velocity_cores_deg: tuple[float, ...] = paper_setup.VELOCITY_CORES_DEG
  goal_faces: GoalFaces = GoalFaces.INSIDE
  x0: tuple[float, ...] = paper_setup.X0
  video: bool = True
  video_settings: VideoSettings = VideoSettings()
  tolerance: float = paper_setup.FIG4_TOLERANCE


def iterations_to_tolerance(distances: np.ndarray, tolerance: float) -> int | None:
  """The first iteration l (1-based) with ||theta_l - theta*||_inf <= tolerance, or None."""
  below = np.flatnonzero(np.asarray(distances) <= tolerance)
  return int(below[0]) + 1 if below.size else None


def run(
  settings: Settings,
  *,
  log: Callable[[str], object] = lambda _: None,
  warn: Callable[[str], object] = lambda _: None,
  progress: Callable[[str, int, int | None], object] = lambda *_: None,
  option_names: dict[str, str] | None = None,
) -> dict[str, Any]:
  """Runs the experiment into settings.out, staged and swapped in whole. Returns results.json.

  Args:
    settings: what to run.
    log: progress notes; warn: warnings (an unconverged solver).
    progress: called as progress(stage, done, total or None).
    option_names: how errors name the settings (the command line passes its options).

  Raises:
    ValidationError: a bad setting, before any slow work.
  """
  names = {
    "out": "out",
    "angle_cores_deg": "angle_cores_deg",
    "velocity_cores_deg": "velocity_cores_deg",
    **(option_names or {}),
  }
  goal_faces = GoalFaces(settings.goal_faces)
  task_kwargs = {"goal_faces": goal_faces.value}
  env = tasks.load(
    paper_setup.DOMAIN,
    paper_setup.TASK,
    task_kwargs={**task_kwargs, "time_limit": settings.seconds, "initial_state": settings.x0},
  )
  # Refused before anything is allocated when it cannot fit: 4 dimensions, 9 actions.
  n_sets = len(settings.angle_cores_deg) ** 2 * len(settings.velocity_cores_deg) ** 2
  memory.check_fits(
    memory.model_bytes(n_sets, paper_setup.N_ACTIONS, 4),
    what=f"a model of {n_sets:,} sets x {paper_setup.N_ACTIONS} actions",
    advice="use fewer cores",
  )
  partition = paper_setup.arm_partition(
    settings.angle_cores_deg,
    settings.velocity_cores_deg,
    angle_option=names["angle_cores_deg"],
    velocity_option=names["velocity_cores_deg"],
  )
  acts = actions_lib.bound_levels(env.action_spec())
  # Settings that would fail only at the end, checked before the slow work.
  closed_loop.check_trajectory_fits(env, settings.seconds)
  if settings.video:
    from fqi_mujoco.rendering import video  # noqa: PLC0415  # Loads GL: only when filming.

    video.check_video_settings(env, settings.out / "trajectory.mp4", settings.video_settings)

  solve: dict[str, Any] = dict(
    gamma=settings.gamma, eps=settings.eps, max_iterations=settings.max_iterations
  )
  with ResultsDirectory(settings.out, option=names["out"]) as results:
    start = time.perf_counter()
    model = builder.build_model(env, partition, acts, progress=lambda d, n: progress("model", d, n))
    build_seconds = time.perf_counter() - start
    log(f"model: {model.n_sets} sets x {model.n_actions} actions in {build_seconds:.2f} s")

    # Serial first, keeping its steps in float32; theta* then comes from its last iterate,
    # and the parallel run measures its distances to theta* on the fly.
    steps = convergence.StepRecorder(np.zeros((model.n_sets, model.n_actions)))
    serial = q_iteration.serial_q_iteration(
      model, callback=_recording(steps, "serial", progress), **solve
    )
    log(f"serial: {_outcome(serial)}")
    start = time.perf_counter()
    star = fixed_point.fixed_point(model, gamma=settings.gamma, theta0=serial.theta)
    star_seconds = time.perf_counter() - start
    log(f"theta*: Bellman residual {star.residual:.1e} after {star.sweeps} more serial sweeps")
    distances = convergence.DistanceRecorder(star.theta)
    parallel = q_iteration.parallel_q_iteration(
      model, callback=_recording(distances, "parallel", progress), **solve
    )
    log(f"parallel: {_outcome(parallel)}")
    solved = {"parallel": parallel, "serial": serial}
    distance = {"parallel": np.array(distances.distances), "serial": steps.distances_to(star.theta)}
    for name, r in solved.items():
      if not r.converged:
        warn(
          f"warning: {name} fuzzy Q-iteration did not converge within max_iterations "
          f"{settings.max_iterations} (last step {r.deltas[-1]:.3g} > eps {settings.eps:g})"
        )

    policy = InterpolatedPolicy(partition, star.theta, acts)
    trajectory = closed_loop.closed_loop(
      env,
      policy,
      np.array(settings.x0, dtype=float),
      seconds=settings.seconds,
      gamma=settings.gamma,
    )
    goal = trajectory.time_to_goal_s
    log(
      "closed loop from x0: "
      + ("not in the goal for good" if goal is None else f"in the goal for good from {goal:.2f} s")
    )
    # Imported here: the start-up step imports matplotlib on a second thread meanwhile.
    from fqi_mujoco.rendering import figures  # noqa: PLC0415

    title = (
      f"Interpolated policy of theta* from x0 = {_format_state(settings.x0)} ({model.n_sets} sets)"
    )
    results.add(
      "figure3",
      figures.trajectory_figure(trajectory, results.path("figure3_trajectory.png"), title=title),
    )
    to_tolerance = {
      name: iterations_to_tolerance(d, settings.tolerance) for name, d in distance.items()
    }
    results.add(
      "figure4",
      figures.convergence_figure(
        distance,
        results.path("figure4_convergence.png"),
        tolerance=settings.tolerance,
        iterations_to_tolerance=to_tolerance,
      ),
    )
    for name, r in solved.items():
      results.add(
        f"theta_{name}",
        saved_model.save_result(
          results.path(f"theta_{name}.npz"),
          r,
          model,
          domain=paper_setup.DOMAIN,
          task=paper_setup.TASK,
          task_kwargs=task_kwargs,
          env=env,
        ),
      )
    if settings.video:
      results.add(
        "video",
        video.render_trajectory(
          env,
          trajectory,
          results.path("trajectory.mp4"),
          settings.video_settings,
          progress=lambda d, n: progress("video", d, n),
        ),
      )

    payload = {
      "paper": "Busoniu, Ernst, De Schutter, Babuska, FUZZ-IEEE 2007, Section VI",
      "domain": paper_setup.DOMAIN,
      "task": paper_setup.TASK,
      "goal_faces": goal_faces.value,
      "n_sets": model.n_sets,
      "n_actions": model.n_actions,
      "n_transitions": model.n_transitions,
      "gamma": settings.gamma,
      "eps": settings.eps,
      "max_iterations": settings.max_iterations,
      "build_seconds": build_seconds,
      "sweep_order": SWEEP_ORDER,
      "converged": all(r.converged for r in solved.values()),
      "tolerance": settings.tolerance,
      "theta_star_residual": star.residual,
      "theta_star_sweeps": star.sweeps,
      "theta_star_seconds": star_seconds,
      "max_abs_difference_parallel_serial": float(np.abs(parallel.theta - serial.theta).max()),
      **{
        name: {
          "iterations": r.iterations,
          "converged": r.converged,
          "iterations_to_tolerance": to_tolerance[name],
          "solve_seconds": r.solve_seconds,
          "delta": r.deltas.tolist(),
          "distance_to_optimum": distance[name].tolist(),
        }
        for name, r in solved.items()
      },
      "closed_loop": {
        "x0": list(settings.x0),
        "seconds": settings.seconds,
        "policy": "interpolated, from theta*",
        "time_to_goal_s": trajectory.time_to_goal_s,
        "first_entry_s": trajectory.first_entry_s,
        "stays_in_goal": trajectory.stays_in_goal,
        "discounted_return": trajectory.discounted_return,
      },
      "versions": provenance.versions(),
    }
    results.commit(payload)
  return {**payload, "files": results.files}


def _recording(
  recorder: q_iteration.Callback, stage: str, progress: Callable[[str, int, int | None], object]
) -> q_iteration.Callback:
  """A solver callback that feeds a recorder and reports the stage's progress."""

  def callback(l: int, theta: np.ndarray) -> None:
    recorder(l, theta)
    progress(stage, l, None)

  return callback


def _outcome(result: q_iteration.QIterationResult) -> str:
  return f"{result.iterations} iterations, {result.status.value}, {result.solve_seconds:.2f} s"


def _format_state(x: tuple[float, ...]) -> str:
  return (
    "[" + ", ".join("-pi" if v == -np.pi else "pi" if v == np.pi else f"{v:g}" for v in x) + "]"
  )
