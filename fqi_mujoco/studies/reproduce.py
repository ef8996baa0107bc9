"""The paper's experiment end to end: model, both solvers, theta*, closed loop, figures, video."""

from collections.abc import Callable
import dataclasses
import pathlib
import sys
import threading
import time
from typing import Any, TypeVar

import numpy as np

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm import builder, closed_loop, fixed_point, memory, q_iteration, sweeps
from fqi_mujoco.algorithm.policy import InterpolatedPolicy
from fqi_mujoco.problems import paper_setup
from fqi_mujoco.rendering.video_settings import VideoSettings
from fqi_mujoco.storage import provenance, saved_model
from fqi_mujoco.storage.results_dir import ResultsDirectory
from fqi_mujoco.studies import convergence
from fqi_mujoco.tasks.two_link_arm import GoalFaces

__all__ = ["Settings", "run"]

_T = TypeVar("_T")
_SWITCH_INTERVAL_S = 2e-4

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


@dataclasses.dataclass(frozen=True)
class _Solved:
  """Both solvers' results, theta*, and each one's distances to theta* per iteration."""

  serial: q_iteration.QIterationResult
  parallel: q_iteration.QIterationResult
  star: fixed_point.FixedPoint
  star_seconds: float
  distances: dict[str, np.ndarray]

  @property
  def by_name(self) -> dict[str, q_iteration.QIterationResult]:
    return {"parallel": self.parallel, "serial": self.serial}


def run(
  settings: Settings,
  *,
  log: Callable[[str], object] = lambda _: None,
  warn: Callable[[str], object] = lambda _: None,
  progress: Callable[[str, int, int | None], object] = lambda *_: None,
) -> dict[str, Any]:
  """Runs the experiment into settings.out, staged and swapped in whole. Returns results.json.

  Args:
    settings: what to run.
    log: progress notes; warn: warnings (an unconverged solver).
    progress: called as progress(stage, done, total or None).

  Raises:
    ValidationError: a bad setting, before any slow work.
  """
  env, partition, acts = _checked_setup(settings)
  with ResultsDirectory(settings.out) as results:
    start = time.perf_counter()
    model = builder.build_model(env, partition, acts, progress=lambda d, n: progress("model", d, n))
    build_seconds = time.perf_counter() - start
    log(f"model: {model.n_sets} sets x {model.n_actions} actions in {build_seconds:.2f} s")

    def closed_loop_and_figure3(star: fixed_point.FixedPoint) -> closed_loop.Trajectory:
      trajectory = closed_loop.closed_loop(
        env,
        InterpolatedPolicy(partition, star.theta, acts),
        np.array(settings.x0, dtype=float),
        seconds=settings.seconds,
        gamma=settings.gamma,
      )
      goal = trajectory.time_to_goal_s
      log(
        "closed loop from x0: "
        + (
          "not in the goal for good" if goal is None else f"in the goal for good from {goal:.2f} s"
        )
      )
      _write_figure3(results, settings, model, trajectory)
      return trajectory

    solved, trajectory = _solve_both(
      model, settings, log=log, progress=progress, meanwhile=closed_loop_and_figure3
    )
    for name, r in solved.by_name.items():
      if not r.converged:
        warn(
          f"warning: {name} fuzzy Q-iteration did not converge within max_iterations "
          f"{settings.max_iterations} (last step {r.deltas[-1]:.3g} > eps {settings.eps:g})"
        )
    to_tolerance = {
      name: iterations_to_tolerance(d, settings.tolerance) for name, d in solved.distances.items()
    }
    _write_files(results, settings, env, model, solved, trajectory, to_tolerance, progress)
    payload = _payload(settings, model, build_seconds, solved, trajectory, to_tolerance)
    results.commit(payload)
  return {**payload, "files": results.files}


def _checked_setup(settings: Settings) -> tuple[Any, Any, np.ndarray]:
  """The environment, partition and actions; every setting that could fail late, checked now."""
  goal_faces = GoalFaces(settings.goal_faces)
  env = tasks.load(
    paper_setup.DOMAIN,
    paper_setup.TASK,
    task_kwargs={
      "goal_faces": goal_faces.value,
      "time_limit": settings.seconds,
      "initial_state": settings.x0,
    },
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
  )
  acts = actions_lib.bound_levels(env.action_spec())
  closed_loop.check_trajectory_fits(env, settings.seconds)
  if settings.video:
    from fqi_mujoco.rendering import video  # noqa: PLC0415  # Loads GL: only when filming.

    video.check_video_settings(env, settings.out / "trajectory.mp4", settings.video_settings)
  return env, partition, acts


class _Background:
  """A call on a daemon thread: an interrupted run exits without waiting for it (a pool's
  worker would be joined at exit, however long its solve has left)."""

  def __init__(self, call: Callable[[], Any]):
    self._call = call
    self._value: Any = None
    self._error: BaseException | None = None
    self._thread = threading.Thread(target=self._run, name="fqi-parallel", daemon=True)
    self._thread.start()

  def _run(self) -> None:
    try:
      self._value = self._call()
    except BaseException as e:  # Raised again on the caller's thread, by result().
      self._error = e

  def result(self) -> Any:
    """The call's value, once it returns (its exception, raised here)."""
    self._thread.join()
    if self._error is not None:
      raise self._error
    return self._value


def _solve_both(
  model: Any,
  settings: Settings,
  *,
  log: Callable[[str], object],
  progress: Callable[[str, int, int | None], object],
  meanwhile: Callable[[fixed_point.FixedPoint], _T],
) -> tuple[_Solved, _T]:
  """Algorithms 2 and 1 from theta_0 = 0, theta* from the serial result, and
  meanwhile(theta*)'s value.

  The serial sweep runs on one core, so the parallel solve runs beside it on a second
  thread, its sweeps on one core too (two would wait at every sweep's end for the core the
  serial solve holds): the kernels release the GIL, and neither solve reads the other's
  arrays, so the results are bit for bit those of one after the other. The parallel solve
  needs more sweeps than the serial one and theta* together, so `meanwhile` (the closed
  loop and Fig. 3, which need theta* alone) runs on this thread before it is waited for.
  Both keep their steps in float32; their distances to theta* are summed backwards once
  theta* is known.
  """
  solve: dict[str, Any] = dict(
    gamma=settings.gamma, eps=settings.eps, max_iterations=settings.max_iterations
  )
  zeros = np.zeros((model.n_sets, model.n_actions))
  steps = {name: convergence.StepRecorder(zeros) for name in ("serial", "parallel")}
  # The kernels' machine code is loaded here, on this thread, before the second starts:
  # two threads importing numba's modules at once can be left waiting on an import lock
  # for good when Ctrl-C interrupts one of them mid-import (seen: a run that never ended).
  sweeps.kernels(model.n_actions, model.layout, model.partition.ndim)
  parallel_run = _Background(
    lambda: q_iteration.parallel_q_iteration(
      model, callback=_recording(steps["parallel"], "parallel", progress), n_threads=1, **solve
    )
  )
  serial = q_iteration.serial_q_iteration(
    model, callback=_recording(steps["serial"], "serial", progress), **solve
  )
  log(f"serial: {_outcome(serial)}")
  start = time.perf_counter()
  star = fixed_point.fixed_point(model, gamma=settings.gamma, theta0=serial.theta)
  star_seconds = time.perf_counter() - start
  log(f"theta*: Bellman residual {star.residual:.1e} after {star.sweeps} more serial sweeps")
  # The parallel solve's thread needs the GIL for a moment after each of its sweeps (its
  # callback), and Python hands it over only every switch interval (5 ms by default, two
  # sweeps' time), so the interval is shortened while this thread runs Python meanwhile.
  interval = sys.getswitchinterval()
  sys.setswitchinterval(_SWITCH_INTERVAL_S)
  try:
    also = meanwhile(star)
  finally:
    sys.setswitchinterval(interval)
  parallel = parallel_run.result()
  log(f"parallel: {_outcome(parallel)}")
  distances = {name: recorder.distances_to(star.theta) for name, recorder in steps.items()}
  return _Solved(serial, parallel, star, star_seconds, distances), also


def _write_files(
  results: ResultsDirectory,
  settings: Settings,
  env: Any,
  model: Any,
  solved: _Solved,
  trajectory: closed_loop.Trajectory,
  to_tolerance: dict[str, int | None],
  progress: Callable[[str, int, int | None], object],
) -> None:
  """Fig. 4, both solutions, and the video (Fig. 3 is written before them)."""
  from fqi_mujoco.rendering import figures  # noqa: PLC0415  # See _write_figure3.

  results.add(
    "figure4",
    figures.convergence_figure(
      solved.distances,
      results.path("figure4_convergence.png"),
      tolerance=settings.tolerance,
      iterations_to_tolerance=to_tolerance,
    ),
  )
  for name, r in solved.by_name.items():
    path = saved_model.save_result(
      results.path(f"theta_{name}.npz"),
      r,
      model,
      domain=paper_setup.DOMAIN,
      task=paper_setup.TASK,
      task_kwargs={"goal_faces": GoalFaces(settings.goal_faces).value},
      env=env,
    )
    results.add(f"theta_{name}", path)
  if settings.video:
    from fqi_mujoco.rendering import video  # noqa: PLC0415

    path = video.render_trajectory(
      env,
      trajectory,
      results.path("trajectory.mp4"),
      settings.video_settings,
      progress=lambda d, n: progress("video", d, n),
    )
    results.add("video", path)


def _write_figure3(
  results: ResultsDirectory, settings: Settings, model: Any, trajectory: closed_loop.Trajectory
) -> None:
  """Fig. 3, the closed loop's trajectory."""
  # Imported here: the start-up step imports matplotlib on a second thread meanwhile.
  from fqi_mujoco.rendering import figures  # noqa: PLC0415

  title = (
    f"Interpolated policy of theta* from x0 = {_format_state(settings.x0)} ({model.n_sets} sets)"
  )
  results.add(
    "figure3",
    figures.trajectory_figure(trajectory, results.path("figure3_trajectory.png"), title=title),
  )


def _payload(
  settings: Settings,
  model: Any,
  build_seconds: float,
  solved: _Solved,
  trajectory: closed_loop.Trajectory,
  to_tolerance: dict[str, int | None],
) -> dict[str, Any]:
  """results.json, less its `files` (the results directory adds them)."""
  return {
    "paper": "Busoniu, Ernst, De Schutter, Babuska, FUZZ-IEEE 2007, Section VI",
    "domain": paper_setup.DOMAIN,
    "task": paper_setup.TASK,
    "goal_faces": GoalFaces(settings.goal_faces).value,
    "n_sets": model.n_sets,
    "n_actions": model.n_actions,
    "n_transitions": model.n_transitions,
    "gamma": settings.gamma,
    "eps": settings.eps,
    "max_iterations": settings.max_iterations,
    "build_seconds": build_seconds,
    "sweep_order": SWEEP_ORDER,
    "converged": all(r.converged for r in solved.by_name.values()),
    "tolerance": settings.tolerance,
    "theta_star_residual": solved.star.residual,
    "theta_star_sweeps": solved.star.sweeps,
    "theta_star_seconds": solved.star_seconds,
    "max_abs_difference_parallel_serial": float(
      np.abs(solved.parallel.theta - solved.serial.theta).max()
    ),
    **{
      name: {
        "iterations": r.iterations,
        "converged": r.converged,
        "iterations_to_tolerance": to_tolerance[name],
        "solve_seconds": r.solve_seconds,
        "delta": r.deltas.tolist(),
        "distance_to_optimum": solved.distances[name].tolist(),
      }
      for name, r in solved.by_name.items()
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
    **provenance.record(),
  }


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
