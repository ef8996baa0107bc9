"""The reproduction's and the benchmark's headline figures, pinned so that a change of
layout or of the code around the algorithms must leave them as they were measured, on any
x86-64 CPU.

What is pinned bit for bit, and why that holds on every CPU:
- theta* (its SHA-256), its Bellman residual and the sweeps' iteration counts. theta is
  built from MuJoCo's transitions (one compiled binary, which picks no kernel by CPU at run
  time), memberships and rewards made of IEEE additions, multiplications, divisions,
  comparisons and remainders (exact in any SIMD width numpy dispatches), and swept by this
  project's numba kernels, which are compiled without fastmath: no reassociation and no
  fused multiply-adds, so the target CPU changes the instructions, not the bits. CI runs
  this file a second time with numba compiling for a generic x86-64 (`.ci/pinned`).
- Counts: iterations, successes, the time to the goal as a whole number of periods.

What is compared to a stated tolerance, and why it cannot be pinned bit for bit:
- LQR's returns: its gain is `scipy.linalg.solve_discrete_are`, LAPACK's, whose kernels
  OpenBLAS picks by CPU at run time (measured: 4e-14 apart in the gain between an AVX-512
  and an AVX2 machine, 3.6e-15 in two returns).
- Every discounted return: gamma ** k is numpy's `power`, a ufunc that numpy dispatches
  by CPU (SVML's on AVX-512, libm's elsewhere), so its last bit may differ.
Relative 1e-12 is a thousand times the differences measured between CPUs, and far below
what any change of behaviour moves: the arm's reward is 0 or -1 a step, so one step that
ends otherwise changes a 10 s return (200 steps, gamma 0.98) by at least 0.98 ** 200 =
0.018, about 6e-4 of a return near -30.
"""

import hashlib
import json
import pathlib

import numpy as np
import pytest

import fqi_mujoco as fqi
from fqi_mujoco.studies import reproduce

# Between CPUs (LAPACK's kernels, numpy's dispatched power): see the module docstring.
RTOL = 1e-12
_BENCHMARK = pathlib.Path(__file__).parents[2] / "docs/results/data/benchmark/benchmark.json"


def _digest(array: np.ndarray) -> str:
  return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


@pytest.mark.slow
def test_the_papers_experiment_reproduces(tmp_path):
  # The Reproduction page's table: theta*'s residual, Fig. 4's iterations, Fig. 3's run.
  out = tmp_path / "results"
  results = reproduce.run(reproduce.Settings(out=out, video=False))
  # Bit for bit: theta and what is computed from it by comparisons and subtractions.
  assert results["theta_star_residual"] == 8.309797294714372e-11
  assert (results["serial"]["iterations"], results["serial"]["iterations_to_tolerance"]) == (
    218,
    193,
  )
  assert (results["parallel"]["iterations"], results["parallel"]["iterations_to_tolerance"]) == (
    333,
    301,
  )
  serial = np.load(out / "theta_serial.npz")["theta"]
  parallel = np.load(out / "theta_parallel.npz")["theta"]
  assert _digest(serial) == "c68a9dfb4f7a72f8c52a320b414a923b2112677bc7cc9be3da4e7d38f5cab6ca"
  assert _digest(parallel) == "4dc2268f24c158e8fb553b46592ca0e1c72606d6befb12bbc17952fe6baf3426"
  # Fig. 3's run reaches the goal at step 53 of 0.05 s: a count.
  assert results["closed_loop"]["time_to_goal_s"] == 2.65
  # Its discounted return (the README's -32.51) passes through numpy's dispatched power.
  assert results["closed_loop"]["discounted_return"] == pytest.approx(
    -32.512571962216626, rel=RTOL, abs=0
  )


def _committed_arm_rows() -> dict[str, dict]:
  rows = json.loads(_BENCHMARK.read_text())["rows"]
  return {
    r["controller"]: r
    for r in rows
    if r["problem"] == "two_link_arm/stabilize" and r.get("budget") is None
  }


@pytest.mark.slow
def test_the_benchmarks_arm_rows_reproduce():
  # The committed benchmark's arm rows (the README's LQR 31/31 at -22.9, fqi 29/31 at
  # -26.2), start by start: LQR's gain is LAPACK's and every return is discounted through
  # numpy's power, so returns are compared to RTOL; the successes are counts, exact.
  committed = _committed_arm_rows()
  arm = fqi.problem("two_link_arm/stabilize")
  for entry, mean, successes in (("lqr", -22.88909760076022, 31), ("fqi", -26.218160139017805, 29)):
    row, _ = fqi.score(entry, arm)
    assert row["successes"] == successes == committed[entry]["successes"], entry
    assert row["mean"] == pytest.approx(mean, rel=RTOL, abs=0), entry
    assert committed[entry]["mean"] == mean, entry
    np.testing.assert_allclose(row["returns"], committed[entry]["returns"], rtol=RTOL, atol=0)
