"""`fqi-mujoco bench`: every stage timed beside simple baselines in one run, and growth.

Timings are medians of repeated runs in this process (end to end and growth points run in
child processes, so their wall time and peak memory are their own). Ratios compare figures
measured side by side, so they hold on a noisy machine. Tests never assert timings; one test
runs `--quick` so that this command cannot rot.
"""

from collections.abc import Callable
import json
import os
import sys
import tempfile
import time
from typing import Any

from dm_control.rl import control
import mujoco
from mujoco import rollout
import numpy as np
import scipy.sparse

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm import builder, durations, fuzzy_model, q_iteration, state, sweeps
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.algorithm.sweep_order import tiled as tiled_order
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import paper_setup
from fqi_mujoco.storage import provenance
from fqi_mujoco.studies.speed import planners as planner_speed
from fqi_mujoco.studies.speed.timing import (
  alternate_medians,
  child_run,
  copy_bandwidth,
  median_seconds,
)

__all__ = ["run"]

Log = Callable[[str], object]

# The targets of the benchmark issue, for this 2-core machine.
TARGETS = {
  "build_over_floor_max": 1.3,
  "loop_over_build_min": 4.0,
  "sweep_over_scipy_max": 0.7,
  "reproduce_wall_s_max": 3.0,
  "reproduce_peak_mb_max": 600.0,
  "million_sets_s_max": 900.0,
  "million_sets_peak_gib_max": 8.0,
  "suite_build_over_rollout_max": 2.0,
}
_DEFAULT_SIZES = "paper,20:11,28:15,36:27"  # 7056 up to 944,784 sets.
_QUICK_SIZES = "6:3,8:5"
_QUICK_ANGLES = "-180,-90,-5,0,5,90"  # 6 x 6 x 3 x 3 = 324 sets.
_QUICK_VELOCITIES = "-360,0,360"


def _partition(size: str) -> ProductPartition:
  if size == "paper":
    return paper_setup.arm_partition()
  try:
    n_angle, n_velocity = (int(v) for v in size.split(":"))
  except ValueError:
    raise ValidationError(f"sizes entries must be 'paper' or NA:NV, got {size!r}") from None
  return paper_setup.scaled_arm_partition(n_angle, n_velocity)


def _python_loop(
  env: control.Environment, partition: ProductPartition, acts: np.ndarray
) -> np.ndarray:
  """The first-draft builder: one reset, set, step and read per transition."""
  model = state.raw_model(env.physics.model)
  data = mujoco.MjData(model)
  nstep = durations.n_substeps(env)
  out = np.empty((partition.n_sets * len(acts), partition.ndim))
  r = 0
  for core in partition.cores:
    for action in acts:
      mujoco.mj_resetData(model, data)
      state.set_state(model, data, core)
      data.ctrl[:] = action
      mujoco.mj_step(model, data, nstep)
      out[r] = state.get_state(model, data)
      r += 1
  return out


def _step_cost(env: control.Environment, n: int) -> float:
  """Seconds per mj_step of the model, stepping one MjData in C."""
  model = state.raw_model(env.physics.model)
  data = mujoco.MjData(model)
  data.qvel[:] = 1.0
  mujoco.mj_step(model, data, 1000)
  return median_seconds(lambda: mujoco.mj_step(model, data, n), 3) / n


def _build_section(
  env: control.Environment, partition: ProductPartition, acts: np.ndarray, repeats: int, log: Log
) -> tuple[dict[str, Any], fuzzy_model.FuzzyModel]:
  log(f"model building: {partition.n_sets} sets x {len(acts)} actions")
  n_threads = len(os.sched_getaffinity(0))
  model = builder.build_model(env, partition, acts)  # Warm-up.
  build = median_seconds(lambda: builder.build_model(env, partition, acts), repeats)
  substeps = durations.n_substeps(env)
  step = _step_cost(env, 200_000 if repeats > 1 else 20_000)
  floor = model.n_transitions * substeps * step / n_threads
  loop = median_seconds(lambda: _python_loop(env, partition, acts), 1)
  return {
    "transitions": model.n_transitions,
    "substeps": substeps,
    "threads": n_threads,
    "build_s": build,
    "mj_step_us": step * 1e6,
    "floor_s": floor,
    "python_loop_s": loop,
    "build_over_floor": build / floor,
    "loop_over_build": loop / build,
  }, model


def _sweep_section(model: fuzzy_model.FuzzyModel, repeats: int, log: Log) -> dict[str, Any]:
  log("sweeps: serial, parallel and the scipy formulation")
  n, m = model.n_sets, model.n_actions
  gamma = paper_setup.GAMMA
  serial, parallel = sweeps.kernels(m)
  f = scipy.sparse.csr_matrix((model.degrees, model.indices, model.indptr), shape=(n * m, n))
  r = model.rewards.ravel()
  rng = np.random.default_rng(0)
  theta = rng.uniform(-30, 0, (n, m))
  scipy_out = (r + gamma * (f @ theta).max(axis=1)).reshape(n, m)
  compiled_out = np.empty_like(theta)
  args = (model.rewards, gamma, model.indptr, model.indices, model.degrees)
  order = model.sweep_order()
  parallel(theta, compiled_out, *args, order)
  if not np.allclose(scipy_out, compiled_out, rtol=0, atol=1e-12):
    raise RuntimeError("the scipy baseline does not compute the parallel sweep")
  work = theta.copy()
  scipy_s = median_seconds(lambda: (r + gamma * (f @ theta).max(axis=1)).reshape(n, m), repeats)
  serial_s = median_seconds(lambda: serial(work, *args), repeats)
  parallel_s = median_seconds(lambda: parallel(theta, compiled_out, *args, order), repeats)
  return {
    "scipy_ms": scipy_s * 1e3,
    "serial_ms": serial_s * 1e3,
    "parallel_ms": parallel_s * 1e3,
    "serial_over_scipy": serial_s / scipy_s,
    "parallel_over_scipy": parallel_s / scipy_s,
  }


def _end_to_end_section(quick: bool, repeats: int, log: Log) -> dict[str, Any]:
  log("end to end: fqi-mujoco reproduce --no-video (child processes)")
  extra = (
    [f"--angle-cores={_QUICK_ANGLES}", f"--velocity-cores={_QUICK_VELOCITIES}", "--seconds", "2"]
    if quick
    else []
  )
  runs = []
  cores = len(os.sched_getaffinity(0))
  with tempfile.TemporaryDirectory() as folder:
    out = os.path.join(folder, "results")
    args = ["-m", "fqi_mujoco", "reproduce", "--no-video", "--quiet", "--out", out, *extra]
    child_run(args)  # Warms numba's cache, as a first run after installing does.
    for _ in range(repeats):
      wall, peak, cpu, _ = child_run(args)
      runs.append((wall, peak, cpu))
  walls, peaks, cpus = zip(*runs)
  # However well its threads overlap, a run cannot take less wall time than its CPU time
  # spread over every core: the floor that says how far the wall time can still fall.
  cpu_s = float(np.median(cpus))
  return {
    "command": "fqi-mujoco reproduce --no-video " + " ".join(extra),
    "wall_s": float(np.median(walls)),
    "cpu_s": cpu_s,
    "cores": cores,
    "wall_floor_s": cpu_s / cores,
    "peak_mb": float(max(peaks)),
    "runs": len(runs),
  }


def _growth_point(size: str, eps: float) -> dict[str, Any]:
  """One growth point, in its own process: build, one sweep of each, serial to eps."""
  env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK)
  partition = _partition(size)
  acts = actions_lib.bound_levels(env.action_spec())
  serial, parallel = sweeps.kernels(len(acts))
  start = time.perf_counter()
  model = builder.build_model(env, partition, acts)
  build = time.perf_counter() - start
  result = q_iteration.serial_q_iteration(model, gamma=paper_setup.GAMMA, eps=eps)
  # Sweeps are timed from the solve's theta, written memory as in every iteration but the
  # first: a zeroed theta's pages all read as one zero page, never waiting for the memory.
  theta = result.theta.copy()
  args = (model.rewards, paper_setup.GAMMA, model.indptr, model.indices, model.degrees)
  out = np.empty_like(theta)
  # The parallel sweep in the partition's own order (the solver's), and tile by tile
  # (`sweep_order.tiled`) beside it, alternately: the same out to the last bit.
  tiled = tiled_order(tuple(partition.shape))
  in_order = model.sweep_order()
  parallel_s, tiled_s = alternate_medians(
    lambda: parallel(theta, out, *args, in_order), lambda: parallel(theta, out, *args, tiled), 3
  )
  # The same transitions factored, timed beside the CSR ones (median of 3, one after the
  # other; the serial sweeps in place on a copy of theta, which they barely change).
  work = theta.copy()
  csr_serial = median_seconds(lambda: serial(work, *args), 3)
  compact = fuzzy_model.factored(model)
  serial_f, parallel_f = sweeps.kernels(len(acts), "factored", partition.ndim)
  args_f = (model.rewards, paper_setup.GAMMA, *compact.sweep_arrays())
  factored_serial = median_seconds(lambda: serial_f(work, *args_f), 3)
  factored_parallel, factored_tiled = alternate_medians(
    lambda: parallel_f(theta, out, *args_f, in_order),
    lambda: parallel_f(theta, out, *args_f, tiled),
    3,
  )
  # Prefetching at any size against never, alternately (parallel_f's hint past 32 MiB).
  _, hinted_f = sweeps.kernels(len(acts), "factored", partition.ndim, hints=True)
  _, unhinted_f = sweeps.kernels(len(acts), "factored", partition.ndim, hints=False)
  hinted, unhinted = alternate_medians(
    lambda: hinted_f(theta, out, *args_f, in_order),
    lambda: unhinted_f(theta, out, *args_f, in_order),
    3,
  )
  bandwidth = copy_bandwidth()
  # What a factored sweep must move at least: its model streamed once, theta written once;
  # and, if every corner's row of theta came from memory, 2**D rows of M floats a backup.
  streamed = compact.nbytes + theta.nbytes
  corner_rows = model.n_transitions * 2**partition.ndim * model.n_actions * 8
  return {
    "size": size,
    "sets": model.n_sets,
    "transitions": model.n_transitions,
    "build_s": build,
    "us_per_transition": build / model.n_transitions * 1e6,
    "serial_sweep_ms": result.solve_seconds / result.iterations * 1e3,
    "parallel_sweep_ms": parallel_s * 1e3,
    "parallel_sweep_tiled_ms": tiled_s * 1e3,
    "iterations_to_eps": result.iterations,
    "converged": result.converged,
    "solve_s": result.solve_seconds,
    "model_mb": model.nbytes / 2**20,
    "csr_bytes_per_transition": model.nbytes / model.n_transitions,
    "factored_bytes_per_transition": compact.nbytes / compact.n_transitions,
    "csr_serial_sweep_ms": csr_serial * 1e3,
    "factored_serial_sweep_ms": factored_serial * 1e3,
    "factored_parallel_sweep_ms": factored_parallel * 1e3,
    "factored_parallel_sweep_tiled_ms": factored_tiled * 1e3,
    "factored_parallel_sweep_hinted_ms": hinted * 1e3,
    "factored_parallel_sweep_unhinted_ms": unhinted * 1e3,
    "parallel_backups_per_s": model.n_transitions / parallel_s,
    "factored_parallel_backups_per_s": model.n_transitions / factored_parallel,
    "factored_tiled_backups_per_s": model.n_transitions / factored_tiled,
    "copy_gb_s": bandwidth / 1e9,
    "stream_floor_ms": streamed / bandwidth * 1e3,
    "corner_rows_floor_ms": corner_rows / bandwidth * 1e3,
  }


def _growth_section(sizes: list[str], eps: float, log: Log) -> list[dict[str, Any]]:
  rows = []
  for size in sizes:
    log(f"growth: {size}")
    wall, peak, _, out = child_run(["-m", "fqi_mujoco.studies.speed.bench", size, repr(eps)])
    row = json.loads(out)
    row.update(wall_s=wall, peak_mb=peak)
    rows.append(row)
  return rows


def _suite_build_section(quick: bool, log: Log) -> dict[str, Any]:
  """Building a suite task's model: batch rewards and get_reward against the rollout alone."""
  import warnings  # noqa: PLC0415

  from fqi_mujoco import problems  # noqa: PLC0415
  from fqi_mujoco.studies import leaderboard  # noqa: PLC0415

  problem = problems.get("cartpole", "swingup")
  if quick:
    problem = leaderboard.quick_problem(problem)
  log(f"suite build: {problem.name}, {problem.n_sets} sets, batch rewards and get_reward")
  env = problem.environment()
  partition, acts = problem.partition(env), problem.actions(env)
  model = state.raw_model(env.physics.model)
  n = partition.n_sets * len(acts)
  initial = state.full_states(model, partition.cores[np.arange(n) // len(acts)])
  controls = acts[np.arange(n) % len(acts)][:, None, :]
  nstep = durations.n_substeps(env) * problem.action_repeat
  threads = len(os.sched_getaffinity(0))
  datas = [mujoco.MjData(model) for _ in range(threads)]
  with rollout.Rollout(nthread=threads) as pool:
    rollout_s = median_seconds(
      lambda: pool.rollout(model, datas, initial, controls, nstep=nstep), 1
    )
  rewards = problem.batch_rewards(env)

  def build(batch: bool) -> None:
    with warnings.catch_warnings():
      warnings.simplefilter("ignore", fuzzy_model.ClippedStatesWarning)
      builder.build_model(
        env,
        partition,
        acts,
        action_repeat=problem.action_repeat,
        rewards=rewards if batch else None,
      )

  batch_s = median_seconds(lambda: build(True), 1)
  generic_s = median_seconds(lambda: build(False), 1)
  return {
    "problem": problem.name,
    "transitions": n,
    "rollout_s": rollout_s,
    "batch_build_s": batch_s,
    "generic_build_s": generic_s,
    "batch_over_rollout": batch_s / rollout_s,
    "generic_over_rollout": generic_s / rollout_s,
  }


def _render_section(frames: int, width: int, height: int, log: Log) -> dict[str, Any]:
  log(f"rendering: {frames} frames at {width}x{height}")
  env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK)
  model = state.raw_model(env.physics.model)
  data = mujoco.MjData(model)
  with mujoco.Renderer(model, height, width) as renderer:

    def render_all() -> None:
      for k in range(frames):
        data.qpos[:] = (np.sin(0.1 * k), np.cos(0.07 * k))
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera="top")
        renderer.render()

    render_all()
    seconds = median_seconds(render_all, 3)
  return {
    "backend": os.environ.get("MUJOCO_GL", ""),
    "width": width,
    "height": height,
    "fps": frames / seconds,
  }


def run(
  *,
  quick: bool = False,
  sizes: list[str] | None = None,
  repeats: int | None = None,
  log: Log = lambda _: None,
) -> dict[str, Any]:
  """Runs every section of the benchmark; returns the report (the keys of `--json`).

  Args:
    quick: a seconds-long smoke run at small sizes.
    sizes: growth points, "paper" or "NA:NV" (angle and velocity cores per dimension).
    repeats: repetitions per timing (default 5, 1 when quick).
    log: where progress notes go.

  Raises:
    ValidationError: a bad size, before anything is timed.
  """
  repeats = repeats or (1 if quick else 5)
  sizes = sizes or (_QUICK_SIZES if quick else _DEFAULT_SIZES).split(",")
  for size in sizes:
    _partition(size)
  env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK)
  acts = actions_lib.bound_levels(env.action_spec())
  partition = (
    paper_setup.arm_partition(
      tuple(map(float, _QUICK_ANGLES.split(","))), tuple(map(float, _QUICK_VELOCITIES.split(",")))
    )
    if quick
    else paper_setup.arm_partition()
  )
  build, model = _build_section(env, partition, acts, repeats, log)
  return {
    "quick": quick,
    "machine": provenance.machine(),
    "targets": TARGETS,
    "build": build,
    "sweep": _sweep_section(model, 5 if quick else 50, log),
    "end_to_end": _end_to_end_section(quick, 1 if quick else 3, log),
    "growth": _growth_section(sizes, q_iteration.DEFAULT_EPS, log),
    "suite_build": _suite_build_section(quick, log),
    "planner": planner_speed.planner_section(quick, log),
    "render": _render_section(
      5 if quick else 100, 160 if quick else 640, 120 if quick else 480, log
    ),
  }


if __name__ == "__main__":
  # A growth point in a child process: python -m fqi_mujoco.studies.speed.bench SIZE EPS.
  os.environ["MUJOCO_GL"] = "disable"
  print(json.dumps(_growth_point(sys.argv[1], float(sys.argv[2]))))
