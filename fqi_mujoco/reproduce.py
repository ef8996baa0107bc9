"""The paper's experiment end to end: model, both solvers, closed loop, figures, video."""

from collections.abc import Callable
import concurrent.futures
import dataclasses
import importlib
import json
import pathlib
import platform
import time

import numpy as np

from fqi_mujoco import actions as actions_lib
from fqi_mujoco import convergence, evaluation, fuzzy_model, paper_setup, q_iteration
from fqi_mujoco import saved_model, sweeps, tasks
from fqi_mujoco.atomic import atomic_path
from fqi_mujoco.policy import InterpolatedPolicy

__all__ = ["Settings", "run", "write_json"]

SWEEP_ORDER = ("sets in the partition's order (first state dimension a1 fastest, as the "
               "authors' toolbox), actions inner")


@dataclasses.dataclass(frozen=True)
class Settings:
  """What `fqi-mujoco reproduce` runs; the defaults are the paper's."""
  out: pathlib.Path = pathlib.Path("results")
  eps: float = 1e-6
  gamma: float = paper_setup.GAMMA
  max_iterations: int = 10_000
  seconds: float = 10.0
  angle_cores_deg: tuple[float, ...] = paper_setup.ANGLE_CORES_DEG
  velocity_cores_deg: tuple[float, ...] = paper_setup.VELOCITY_CORES_DEG
  goal_faces: str = "inside"
  x0: tuple[float, ...] = paper_setup.X0
  video: bool = True
  camera: str = "top"
  width: int = 640
  height: int = 480
  fps: float = 50.0


def write_json(path: pathlib.Path, payload: dict) -> pathlib.Path:
  """Writes JSON atomically (temporary file, then rename)."""
  with atomic_path(path) as tmp:
    tmp.write_text(json.dumps(payload, indent=1) + "\n")
  return path


def run(settings: Settings, *, log: Callable[[str], None] = lambda _: None,
        progress: Callable[[str, int, int], None] = lambda *_: None) -> dict:
  """Runs the experiment and writes everything into settings.out. Returns results.json."""
  out = settings.out
  task_kwargs = {"goal_faces": settings.goal_faces, "time_limit": settings.seconds}
  env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK, task_kwargs=task_kwargs)
  partition = paper_setup.arm_partition(settings.angle_cores_deg, settings.velocity_cores_deg)
  acts = actions_lib.bound_levels(env.action_spec())
  # Settings that would fail only at the end, checked before the slow work.
  evaluation.control_steps(env, settings.seconds)
  if settings.video:
    from fqi_mujoco import video  # pylint: disable=g-import-not-at-top  # Loads GL: only here.
    video.check_video_settings(env, out / "trajectory.mp4", camera=settings.camera,
                               width=settings.width, height=settings.height, fps=settings.fps)

  solve = dict(gamma=settings.gamma, eps=settings.eps, max_iterations=settings.max_iterations)
  out.mkdir(parents=True, exist_ok=True)
  files = {}
  with concurrent.futures.ThreadPoolExecutor(1) as background:
    # While MuJoCo builds the model with the GIL released, a second thread loads numba's
    # machine code and imports matplotlib: about 1 s of start-up work off the critical
    # path. (Beside the solvers it would not help: their per-sweep callback would wait for
    # the GIL.)
    warmed_up = background.submit(_warm_up, len(acts))
    start = time.perf_counter()
    model = fuzzy_model.build_model(env, partition, acts,
                                    progress=lambda d, n: progress("model", d, n))
    build_seconds = time.perf_counter() - start
    figures = warmed_up.result()
  log(f"model: {model.n_sets} sets x {model.n_actions} actions in {build_seconds:.2f} s")

  # Serial first: its fixed point is theta*, so the parallel distances are exact on the fly,
  # and serial's own come afterwards from its float32 steps.
  steps = convergence.StepRecorder(np.zeros((model.n_sets, model.n_actions)))
  serial = q_iteration.serial_q_iteration(
      model, callback=lambda l, th: (steps(l, th), progress("serial", l, None)), **solve)
  log(f"serial: {serial.iterations} iterations, {serial.status.value}, "
      f"{serial.solve_seconds:.2f} s")
  theta_star = serial.theta
  distances = convergence.DistanceRecorder(theta_star)
  parallel = q_iteration.parallel_q_iteration(
      model, callback=lambda l, th: (distances(l, th), progress("parallel", l, None)), **solve)
  log(f"parallel: {parallel.iterations} iterations, {parallel.status.value}, "
      f"{parallel.solve_seconds:.2f} s")

  policy = InterpolatedPolicy(partition, theta_star, acts)
  trajectory = evaluation.closed_loop(env, policy, np.array(settings.x0, dtype=float),
                                      seconds=settings.seconds, gamma=settings.gamma)
  files["figure3"] = figures.trajectory_figure(
      trajectory, out / "figure3_trajectory.png",
      title=f"Interpolated policy from x0 = {_format_state(settings.x0)} ({model.n_sets} sets)")
  goal = trajectory.time_to_goal_s
  log("closed loop from x0: " + ("not in the goal for good" if goal is None else
                                 f"in the goal for good from {goal:.2f} s"))
  results = {"parallel": parallel, "serial": serial}
  distance = {"parallel": np.array(distances.distances),
              "serial": steps.distances_to(theta_star)}
  for name, r in results.items():
    files[f"theta_{name}"] = saved_model.save_result(
        out / f"theta_{name}.npz", r, model, domain=paper_setup.DOMAIN, task=paper_setup.TASK,
        task_kwargs={"goal_faces": settings.goal_faces}, physics=env.physics)
  files["figure4"] = figures.convergence_figure(distance, out / "figure4_convergence.png",
                                                eps=settings.eps)
  if settings.video:
    files["video"] = video.render_trajectory(
        env, trajectory, out / "trajectory.mp4", camera=settings.camera, width=settings.width,
        height=settings.height, fps=settings.fps,
        progress=lambda d, n: progress("video", d, n))

  payload = {
      "paper": "Busoniu, Ernst, De Schutter, Babuska, FUZZ-IEEE 2007, Section VI",
      "domain": paper_setup.DOMAIN, "task": paper_setup.TASK,
      "goal_faces": settings.goal_faces,
      "n_sets": model.n_sets, "n_actions": model.n_actions,
      "n_transitions": model.n_transitions, "gamma": settings.gamma, "eps": settings.eps,
      "max_iterations": settings.max_iterations, "build_seconds": build_seconds,
      "sweep_order": SWEEP_ORDER,
      "max_abs_difference_parallel_serial": float(np.abs(parallel.theta - theta_star).max()),
      **{name: {"iterations": r.iterations, "converged": r.converged,
                "solve_seconds": r.solve_seconds, "delta": r.deltas.tolist(),
                "distance_to_optimum": distance[name].tolist()}
         for name, r in results.items()},
      "closed_loop": {
          "x0": list(settings.x0), "seconds": settings.seconds,
          "time_to_goal_s": trajectory.time_to_goal_s,
          "first_entry_s": trajectory.first_entry_s,
          "stays_in_goal": trajectory.stays_in_goal,
          "discounted_return": trajectory.discounted_return},
      "files": {k: str(v.name) for k, v in files.items()},
      "versions": _versions(),
  }
  write_json(out / "results.json", payload)
  return payload


def _warm_up(n_actions: int):
  sweeps.kernels(n_actions)
  return importlib.import_module("fqi_mujoco.figures")


def _format_state(x) -> str:
  return "[" + ", ".join("-pi" if v == -np.pi else "pi" if v == np.pi else f"{v:g}"
                         for v in x) + "]"


def _versions() -> dict:
  import mujoco  # pylint: disable=g-import-not-at-top
  import numba  # pylint: disable=g-import-not-at-top
  return {"python": platform.python_version(), "mujoco": mujoco.__version__,
          "numpy": np.__version__, "numba": numba.__version__}
