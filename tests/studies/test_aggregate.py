"""The aggregate across tasks: the normalisation's ends, rliable's statistics on rows whose
answer is known, and the section in a benchmark's manifest, table and page."""

import json

import numpy as np
import pytest

from fqi_mujoco import problems
from fqi_mujoco.studies.benchmark import aggregate
from fqi_mujoco.studies.benchmark import study as benchmark

_ARM = problems.get("two_link_arm", "stabilize")
_BALANCE = problems.get("cartpole", "balance")


def test_the_arm_normalises_never_to_0_and_staying_in_the_box_to_1():
  never = -(1 - 0.98**200) / 0.02
  assert never == pytest.approx(-49.1, abs=0.05)
  scores = aggregate.normalised({"returns": [never, 0.0, never / 2]}, _ARM)
  np.testing.assert_allclose(scores, [0.0, 1.0, 0.5], atol=1e-12)
  assert aggregate.normalised({"returns": [1000.0, 250.0]}, _BALANCE) == [1.0, 0.25]


def _row(entry, problem, scores):
  return {"controller": entry, "problem": problem, "normalised": list(scores)}


@pytest.mark.slow  # Among the slowest of the fast loop's: the whole suite runs it.
def test_a_dominating_entry_improves_with_probability_one():
  rng = np.random.default_rng(0)
  rows = []
  for task in ("a/x", "b/y"):
    rows += [
      _row("good", task, 0.8 + 0.1 * rng.random(6)),
      _row("bad", task, 0.1 * rng.random(6)),
    ]
  rows.append(_row("good", "c/z", [0.5] * 4))  # Not every entry ran it: left out.
  section = aggregate.aggregate(rows, {})
  assert section["tasks"] == ["a/x", "b/y"]
  assert section["runs_per_task"] == {"good": 6, "bad": 6}
  assert section["left_out"] == [{"task": "c/z", "why": "not every entry ran it"}]
  good = section["entries"]["good"]
  scores = np.array([r["normalised"] for r in rows[:4] if r["controller"] == "good"]).T
  assert good["mean"][0] == pytest.approx(scores.mean())
  assert good["iqm"][1] <= good["iqm"][0] <= good["iqm"][2]
  assert good["optimality_gap"][0] == pytest.approx(1 - scores.mean())
  assert section["probability_of_improvement"]["good"]["bad"] == [1.0, 1.0, 1.0]
  assert section["probability_of_improvement"]["bad"]["good"][0] == 0.0
  profile = section["performance_profile"]
  assert profile["good"]["fraction"][0] == 1.0 and profile["bad"]["fraction"][-1] == 0.0
  # The same rows give the same intervals.
  assert aggregate.aggregate(rows, {})["entries"] == section["entries"]


def test_a_task_with_another_run_count_is_left_out_and_named():
  rows = [_row(e, "a/x", [0.5, 0.6, 0.7]) for e in ("p", "q")]
  rows += [_row(e, "b/y", [0.5] * 3) for e in ("p", "q")]
  rows += [_row(e, "arm/s", [0.2] * 5) for e in ("p", "q")]
  section = aggregate.aggregate(rows, {})
  assert section["left_out"] == [{"task": "arm/s", "why": "5 runs, not 3"}]


@pytest.mark.slow  # Among the slowest of the fast loop's: the whole suite runs it.
def test_the_benchmark_writes_its_aggregate(tmp_path):
  payload = benchmark.run(
    tmp_path / "b", controllers=["lqr", "mpc[samples=4,horizon_s=0.2]"], problems=[_BALANCE],
    episodes=2, videos=False,
  )  # fmt: skip
  section = payload["aggregate"]
  assert section["tasks"] == ["cartpole/balance"]
  assert set(section["entries"]) == {"lqr", "mpc[samples=4,horizon_s=0.2]"}
  for row in payload["rows"]:
    np.testing.assert_allclose(row["normalised"], np.array(row["returns"]) / 1000)
  written = json.loads((tmp_path / "b" / "benchmark.json").read_text())
  assert written["aggregate"]["entries"] == section["entries"]
  assert "P(row improves on column)" in (tmp_path / "b" / "benchmark.md").read_text()
  assert 'id="aggregate"' in (tmp_path / "b" / "index.html").read_text()
  assert (tmp_path / "b" / "aggregate.png").stat().st_size > 0
