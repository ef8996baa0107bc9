"""The reproduction's headline figures (docs/reproduction.md), pinned bit for bit: a change
of layout or of the code around the algorithms must leave them exactly as they were
measured."""

import hashlib
import json

import numpy as np
import pytest

import fqi_mujoco as fqi
from fqi_mujoco.studies import reproduce


def _digest(array: np.ndarray) -> str:
  return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


@pytest.mark.slow
def test_the_papers_experiment_reproduces_bit_for_bit(tmp_path):
  # The README's Reproduction table: theta*'s residual, Fig. 4's iterations, Fig. 3's run.
  out = tmp_path / "results"
  results = reproduce.run(reproduce.Settings(out=out, video=False))
  assert results["theta_star_residual"] == 8.309797294714372e-11
  assert (results["serial"]["iterations"], results["serial"]["iterations_to_tolerance"]) == (
    218,
    193,
  )
  assert (results["parallel"]["iterations"], results["parallel"]["iterations_to_tolerance"]) == (
    333,
    301,
  )
  assert results["closed_loop"]["discounted_return"] == -32.512571962216626
  assert results["closed_loop"]["time_to_goal_s"] == 2.65
  serial = np.load(out / "theta_serial.npz")["theta"]
  parallel = np.load(out / "theta_parallel.npz")["theta"]
  assert _digest(serial) == "c68a9dfb4f7a72f8c52a320b414a923b2112677bc7cc9be3da4e7d38f5cab6ca"
  assert _digest(parallel) == "4dc2268f24c158e8fb553b46592ca0e1c72606d6befb12bbc17952fe6baf3426"


@pytest.mark.slow
def test_the_benchmarks_arm_rows_reproduce_bit_for_bit():
  # The README's benchmark rows on the arm: LQR 31/31 at -22.9, fqi 29/31 at -26.2.
  arm = fqi.problem("two_link_arm/stabilize")
  for entry, mean, successes, returns in (
    ("lqr", -22.88909760076022, 31, "3b0289096dad9a352c19e06371f8132860d02fc57ae00f5f81e9e5d3c"
     "62075c3"),
    ("fqi", -26.218160139017805, 29, "84ed5f2a936a153ab0d5b745d20f1d37a2cbef1e795ddb606fa694d5a"
     "0986be9"),
  ):  # fmt: skip
    row, _ = fqi.score(entry, arm)
    assert (row["mean"], row["successes"]) == (mean, successes), entry
    assert hashlib.sha256(json.dumps(row["returns"]).encode()).hexdigest() == returns, entry
