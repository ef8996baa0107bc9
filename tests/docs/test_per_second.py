"""The per-second table: each entry's first episode, summed second by second from the
trajectories a benchmark run keeps, and the refusals of files it cannot trust."""

import hashlib
import json

import numpy as np
import pytest
import results_pages

from fqi_mujoco.algorithm.closed_loop import Trajectory
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.storage import trajectory_files
from fqi_mujoco.studies.benchmark import study

PROBLEM = "cartpole/swingup"


def _trajectory(rewards, dt=0.01):
  steps = len(rewards)
  return Trajectory(
    times=np.arange(steps + 1) * dt,
    states=np.zeros((steps + 1, 4)),
    actions=np.zeros((steps, 1)),
    rewards=np.asarray(rewards, dtype=float),
    in_goal=None,
    gamma=1.0,
  )


def _run(tmp_path, entries, *, seeds=None):
  """A benchmark folder: rows, their trajectories and the files record the run writes."""
  rows, files = [], {}
  for i, (controller, rewards) in enumerate(entries.items()):
    name = study.trajectory_path(study.cell_key(controller, PROBLEM))
    path = trajectory_files.save(tmp_path / name, _trajectory(rewards))
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    files[name.removesuffix(".npz")] = {"path": name, "sha256": digest}
    first = 100 if seeds is None else seeds[i]
    rows.append({"controller": controller, "problem": PROBLEM, "seeds": [first, first + 1]})
  (tmp_path / "benchmark.json").write_text(json.dumps({"rows": rows, "files": files}))
  return tmp_path / "benchmark.json"


def test_each_second_is_the_sum_of_its_steps_and_the_return_their_total(tmp_path):
  # 2 s at 100 steps a second: the plan earns 0.25 then 1 a step, the catch 0.5 then 1.
  entries = {
    "mpc": [0.25] * 100 + [1.0] * 100,
    'mpc[catch="lqr"]': [0.5] * 100 + [1.0] * 100,
  }
  lines = results_pages.render("per_second", _run(tmp_path, entries)).splitlines()
  assert lines[0] == "Seed 100, each entry's first episode:"
  assert "| second | (1) | (2) |" in lines
  assert "| 0-1 | 25.0 | 50.0 |" in lines
  assert "| 1-2 | 100.0 | 100.0 |" in lines
  assert "| **return** | **125.0** | **150.0** |" in lines
  assert '- (2) `mpc[catch="lqr"]`' in lines


def test_a_trajectory_that_is_not_the_one_recorded_is_refused(tmp_path):
  path = _run(tmp_path, {"mpc": [1.0] * 100})
  name = study.trajectory_path(study.cell_key("mpc", PROBLEM))
  trajectory_files.save(tmp_path / name, _trajectory([0.0] * 100))  # Rewritten after the run.
  with pytest.raises(ValidationError, match="not the file the run recorded"):
    results_pages.render("per_second", path)
  (tmp_path / name).unlink()
  with pytest.raises(ValidationError, match="not recorded"):
    results_pages.render("per_second", path)


def test_first_episodes_of_other_seeds_are_refused(tmp_path):
  path = _run(tmp_path, {"mpc": [1.0] * 100, "lqr": [1.0] * 100}, seeds=[100, 0])
  with pytest.raises(ValidationError, match="same seed"):
    results_pages.render("per_second", path)


def test_the_committed_cartpole_catch_run_renders_its_rows_returns():
  # Each first episode's summed rewards are the return its row records for that seed.
  path = results_pages._DATA / "planner-catch-cartpole" / "benchmark.json"
  rows = json.loads(path.read_text())["rows"]
  text = results_pages.render("per_second", path)
  (totals,) = [line for line in text.splitlines() if line.startswith("| **return**")]
  assert totals == "| **return** | " + " | ".join(f"**{r['returns'][0]:.1f}**" for r in rows) + " |"
