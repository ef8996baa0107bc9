"""Algorithm 1 on Ray against the local parallel solve: the same theta* to the last bit.

The cluster is local: `ray.init` with two CPUs starts separate worker processes, one
actor (one block of cores, its transitions built in that process) in each.
"""

import functools
import os

import numpy as np
import pytest

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions, builder, q_iteration, sweep_loops, sweeps
from fqi_mujoco.algorithm.fuzzy_model import factored
from fqi_mujoco.runner import cells
from fqi_mujoco.studies import consistency


def _require_ray():
  if not cells.ray_available():
    if os.environ.get("CI"):
      pytest.fail("Ray is not installed on this CI machine: install the project with '.[ray]'")
    pytest.skip("Ray is not installed (pip install -e '.[ray]'): the optional engine is untested")


# A factory Ray's workers can unpickle: the tests' modules are not importable there.
_make_arm = functools.partial(tasks.load, "two_link_arm", "stabilize")


def test_block_sweeps_side_by_side_are_the_parallel_sweep_bit_for_bit():
  # The compiled block kernel against the compiled parallel sweep, and the plain-Python
  # loop (sweep_loops.block_sweep, the slow obvious twin) against both, on a random theta.
  env = _make_arm()
  part = consistency.partition(0)
  acts = actions.bound_levels(env.action_spec())
  model = builder.build_model(env, part, acts)
  m = model.n_actions
  theta = np.random.default_rng(0).normal(size=(model.n_sets, m))
  _, parallel = sweeps.kernels(m)
  full = np.empty_like(theta)
  delta = parallel(theta, full, model.rewards, 0.98, *model.sweep_arrays(), model.sweep_order())
  block = sweeps.block_kernel(m)
  pieces, deltas = [], []
  for first, stop in [(0, 1000), (1000, 5001), (5001, model.n_sets)]:
    indptr = model.indptr[first * m : stop * m + 1]
    arrays = (indptr - indptr[0], model.indices[indptr[0] : indptr[-1]])
    arrays += (model.degrees[indptr[0] : indptr[-1]],)
    out = np.empty((stop - first, m))
    deltas.append(block(theta, out, model.rewards[first:stop], 0.98, *arrays, first))
    pieces.append(out)
    if first == 0:  # The twin, on the smallest block (plain Python is slow).
      twin = np.empty_like(out)
      sweep_loops.block_sweep(theta, twin, model.rewards[first:stop], 0.98, *arrays, first)
      np.testing.assert_array_equal(twin, out)
  np.testing.assert_array_equal(np.concatenate(pieces), full)
  assert max(deltas) == delta


@pytest.mark.slow
def test_the_ray_solve_equals_the_local_parallel_solve_bit_for_bit():
  _require_ray()
  import ray

  from fqi_mujoco.runner import ray_solve

  part = consistency.partition(0)
  env = _make_arm()
  acts = actions.bound_levels(env.action_spec())
  chunk = 1 << 12  # Small chunks, so that the 63,504 transitions make two blocks.
  csr = builder.build_model(env, part, acts, chunk_size=chunk)
  # 60 sweeps, not the ~1,100 to eps: each is one exchange through the object store, and
  # the claim (every sweep's theta equal to the local one's) is the same at any count; the
  # stop by eps is checked at gamma = 0.5, where it comes within 30 sweeps.
  sweeps_run = 60
  ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
  try:
    for layout, local_model in (("csr", csr), ("factored", factored(csr))):
      local = q_iteration.parallel_q_iteration(local_model, gamma=0.98, max_iterations=sweeps_run)
      solved = ray_solve.solve(
        _make_arm, part, acts, gamma=0.98, blocks=2, chunk_size=chunk, layout=layout,
        max_iterations=sweeps_run,
      )  # fmt: skip
      assert len(solved.blocks) == 2 and solved.blocks[0][0] == 0
      assert solved.blocks[-1][1] == part.n_sets
      np.testing.assert_array_equal(solved.result.theta, local.theta, err_msg=layout)
      assert solved.result.iterations == local.iterations == sweeps_run
      assert solved.result.status == local.status
      np.testing.assert_array_equal(solved.result.deltas, local.deltas)
      np.testing.assert_array_equal(solved.clipped, local_model.clipped)
      assert solved.bytes_per_iteration == 3 * local.theta.nbytes  # Put once, read by two.
      # The workers hold what the sweeps read, no next states: the local model's bytes
      # less those, and one more CSR row pointer for the second block.
      states = 0 if local_model.next_states is None else local_model.next_states.nbytes
      pointers = 8 if layout == "csr" else 0
      assert sum(solved.block_bytes) == local_model.nbytes - states + pointers
    local = q_iteration.parallel_q_iteration(csr, gamma=0.5)
    solved = ray_solve.solve(_make_arm, part, acts, gamma=0.5, blocks=2, chunk_size=chunk)
    assert local.converged and solved.result.converged
    assert solved.result.iterations == local.iterations < 60
    np.testing.assert_array_equal(solved.result.theta, local.theta)
  finally:
    ray.shutdown()


def test_block_rows_are_whole_rows_on_chunk_boundaries():
  from fqi_mujoco.runner.ray_solve import block_rows

  rows = block_rows(7056, 9, 3, 4096)
  assert rows[0][0] == 0 and rows[-1][1] == 7056
  assert all(a[1] == b[0] for a, b in zip(rows, rows[1:]))
  assert all(first * 9 % 4096 == 0 for first, _ in rows)


@pytest.mark.slow
def test_the_benchs_ray_section_reports_each_worker_count():
  _require_ray()
  from fqi_mujoco.studies.speed import ray as ray_speed
  from fqi_mujoco.studies.speed import table as speed_table

  section = ray_speed.ray_section([2], quick=True, log=lambda _: None)
  (row,) = section["rows"]
  assert row["workers"] == 2 and len(row["block_mb"]) == 2
  assert row["bytes_per_iteration"] == 3 * section["sets"] * section["actions"] * 8
  assert row["iterations_per_s"] > 0 and section["local_iterations_per_s"] > 0
  assert "| 2 | " in speed_table.ray_table(section)
