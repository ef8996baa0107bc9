"""`fqi-mujoco bench --ray-workers 1,2`: Algorithm 1 on Ray against the local parallel solve,
in one run: iterations a second and bytes moved an iteration, per number of workers.

Each worker count gets a fresh local Ray cluster of that many CPUs (separate worker
processes on this machine), the same grid and gamma, solved to the same eps (`--quick`: the
same 40 sweeps); the local parallel solve on all the cores is timed beside them. Every Ray
theta is compared with the local one bit for bit (a mismatch is an error, not a figure).
"""

import functools
from typing import Any

import numpy as np

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm import builder, q_iteration
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import paper_setup
from fqi_mujoco.studies.speed import bench as speed

__all__ = ["ray_section"]

_SIZE, _QUICK_SIZE = "20:11", "8:5"  # 48,400 and 1,600 sets of the arm.
# Transitions a roll-out call builds, in the local build too (the blocks start on chunk
# boundaries): small enough that the quick grid's 14,400 transitions make blocks.
_CHUNK, _QUICK_CHUNK = 1 << 14, 1 << 9
_GAMMA = 0.98
# The quick section's sweeps: its figures are rates, a sweep's cost is the same at any count,
# and ~1,000 sweeps to eps through the object store are most of a quick bench's minute.
_QUICK_SWEEPS = 40


def ray_section(workers: list[int], quick: bool, log: Any) -> dict[str, Any]:
  """The local parallel solve and a Ray solve per worker count, on one grid."""
  import ray  # noqa: PLC0415  # The optional extra.

  from fqi_mujoco.runner import ray_solve  # noqa: PLC0415  # Imports Ray's engine.

  size = _QUICK_SIZE if quick else _SIZE
  part = speed._partition(size)
  make = functools.partial(tasks.load, paper_setup.DOMAIN, paper_setup.TASK)
  env = make()
  acts = actions_lib.bound_levels(env.action_spec())
  chunk = _QUICK_CHUNK if quick else _CHUNK
  model = builder.build_model(env, part, acts, chunk_size=chunk)
  sweeps = _QUICK_SWEEPS if quick else q_iteration.DEFAULT_MAX_ITERATIONS
  local = q_iteration.parallel_q_iteration(model, gamma=_GAMMA, max_iterations=sweeps)
  log(f"ray solve: {part.n_sets:,} sets, local parallel {local.iterations} iterations")
  rows = []
  for n in workers:
    ray.init(num_cpus=n, include_dashboard=False, log_to_driver=False)
    try:
      solved = ray_solve.solve(
        make, part, acts, gamma=_GAMMA, blocks=n, chunk_size=chunk, max_iterations=sweeps
      )
    finally:
      ray.shutdown()
    if not np.array_equal(solved.result.theta, local.theta):
      raise ValidationError(f"the Ray solve on {n} workers differs from the local solve")
    rows.append(
      {
        "workers": len(solved.blocks),
        "iterations": solved.result.iterations,
        "iterations_per_s": solved.iterations_per_s,
        "bytes_per_iteration": solved.bytes_per_iteration,
        "block_mb": [b / 1e6 for b in solved.block_bytes],
        "build_s": solved.build_s,
      }
    )
    log(f"ray solve: {n} workers, {solved.iterations_per_s:.1f} iterations/s")
  return {
    "sets": part.n_sets,
    "actions": len(acts),
    "local_iterations_per_s": local.iterations / max(local.solve_seconds, 1e-12),
    "rows": rows,
  }
