"""The consistency study: levels, rewards, resumable cells, and Ray beside the local engine."""

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions, builder, closed_loop, q_iteration
from fqi_mujoco.algorithm.fuzzy_model import factored
from fqi_mujoco.algorithm.policy import InterpolatedPolicy
from fqi_mujoco.problems import paper_setup
from fqi_mujoco.runner import cells
from fqi_mujoco.storage import saved_model
from fqi_mujoco.storage.results_dir import check_listed_files
from fqi_mujoco.studies import consistency
from fqi_mujoco.tasks import two_link_arm


def test_levels_insert_midpoints_on_the_circle_too():
  assert [consistency.partition_sizes(level) for level in (0, 1, 2)] == [7056, 97344, 1440000]
  angles, velocities = consistency.level_cores(1)
  assert len(angles) == 24 and len(velocities) == 13
  np.testing.assert_allclose(np.rad2deg(angles)[-1], 155.0)  # Between 130 and 180 = -180.
  np.testing.assert_allclose(np.rad2deg(velocities)[:3], [-360, -270, -180])
  # Every level keeps the cores of the level before.
  coarse, _ = consistency.level_cores(0)
  assert np.isin(np.round(coarse, 12), np.round(angles, 12)).all()


def test_starts_and_the_quadratic_reward():
  x = consistency.starts()
  assert x.shape == (31, 4) and np.array_equal(x[0], [-np.pi, -np.pi, 0, 0])
  assert np.all(x[1:, 2:] == 0) and len({tuple(r) for r in x}) == 31
  nxt = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, -2.0, 3.0, 4.0], [np.pi + 0.5, 0.0, 0.0, 0.0]])
  rho = consistency.quadratic_rewards(nxt, None, nxt)
  np.testing.assert_allclose(rho, [0.0, -(1 + 4 + 0.05 * 9 + 0.05 * 16), -((0.5 - np.pi) ** 2)])


def test_refined_time_step_keeps_the_horizon_and_the_integration():
  cell = consistency.StudyCell(2, consistency.REWARDS, refined_ts=True)
  assert cell.ts == pytest.approx(0.0125) and cell.gamma == pytest.approx(0.98**0.25)
  env = tasks.load("two_link_arm", "stabilize", task_kwargs={"control_timestep": 0.025})
  assert env.control_timestep() == 0.025 and env.physics.timestep() == pytest.approx(0.005)
  fixed = consistency.StudyCell(2, consistency.REWARDS)
  assert fixed.ts == 0.05 and fixed.gamma == 0.98 and fixed.key != cell.key


def _run_cli(*args):
  code = (
    "import sys; from fqi_mujoco.cli import main as cli; status = cli.main(sys.argv[1:]); "
    "print('RAY_IMPORTED', 'ray' in sys.modules); sys.exit(status)"
  )
  result = subprocess.run(
    [sys.executable, "-c", code, *args],
    capture_output=True,
    text=True,
    timeout=900,
    env={**os.environ, "MUJOCO_GL": "disable"},
  )
  assert result.returncode == 0, result.stderr
  return result


@pytest.fixture(scope="module")
def local_study(tmp_path_factory):
  out = tmp_path_factory.mktemp("study")
  result = _run_cli("study", "consistency", "--levels", "0", "--out", str(out))
  return out, result


@pytest.mark.slow
def test_local_study_writes_its_files_without_ray(local_study):
  out, result = local_study
  assert "RAY_IMPORTED False" in result.stdout
  payload = json.loads((out / "study.json").read_text())
  rows = payload["cells"]
  assert [(r["level"], r["reward"], r["ts_mode"]) for r in rows] == [
    (0, "box", "fixed"),
    (0, "quadratic", "fixed"),
  ]
  for r in rows:
    assert r["sets"] == 7056 and r["starts"] == 31
    assert r["converged"] and -1 / (1 - 0.98) <= r["mean_box_return"] <= 0
    assert len(r["box_returns"]) == 31
  box = rows[0]
  # Where the two definitions part: an independent run of the same protocol counts 26 of
  # the 31 starts held from their first entry under the box reward at level 0.
  assert (box["held_at_end"], box["held_from_first_entry"]) == (29, 26)
  # The box reward's theta* is a discounted count of -1s: within [-1 / (1 - gamma), 0].
  assert -50 <= box["theta_min"] <= box["theta_max"] <= 0
  assert (out / "consistency.png").stat().st_size > 0
  assert "| 0 | 0.05 | box | 7,056 |" in (out / "consistency.md").read_text()


@pytest.mark.parametrize(
  "inside, at_end, from_first_entry",
  [
    ([False, True, True, False, True, True], True, False),  # Chatters, then settles.
    ([False, False, True, True], True, True),
    ([False, False, False, True], True, True),  # Arrives at the last step.
    ([False, True, False, False], False, False),
  ],
)
def test_the_two_held_definitions(inside, at_end, from_first_entry):
  n = len(inside)
  trajectory = closed_loop.Trajectory(
    times=np.arange(n) * 0.05,
    states=np.zeros((n, 4)),
    actions=np.zeros((n - 1, 2)),
    rewards=np.zeros(n - 1),
    in_goal=np.array(inside),
    gamma=0.98,
  )
  assert (trajectory.time_to_goal_s is not None) == at_end  # held_at_end counts these.
  assert trajectory.stays_in_goal == from_first_entry  # held_from_first_entry these.


@pytest.mark.slow
def test_a_rerun_resumes_from_the_kept_cells(local_study):
  out, _ = local_study
  again = _run_cli("study", "consistency", "--levels", "0", "--out", str(out))
  assert "already done with the same settings" in again.stderr


def _require_ray():
  if not cells.ray_available():
    if os.environ.get("CI"):
      pytest.fail("Ray is not installed on this CI machine: install the project with '.[ray]'")
    pytest.skip("Ray is not installed (pip install -e '.[ray]'): the optional engine is untested")


@pytest.mark.slow
def test_ray_build_is_bit_identical_to_the_local_build():
  _require_ray()
  import ray

  from fqi_mujoco.runner import ray_engine

  part = consistency.partition(0)
  make = lambda: tasks.load("two_link_arm", "stabilize")  # noqa: E731
  env = make()
  acts = actions.bound_levels(env.action_spec())
  chunk = 1 << 14  # Small chunks, so that the 63,504 transitions make four blocks.
  local = builder.build_model(env, part, acts, chunk_size=chunk)
  assert len(ray_engine.block_bounds(local.n_transitions, 4, chunk)) == 4
  ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
  try:
    notes = []
    distributed = ray_engine.build_model(
      make, part, acts, chunks=4, chunk_size=chunk, log=notes.append
    )
    assert notes == [
      "ray: 63,504 transitions in 4 blocks: [(0, 16384), (16384, 32768), (32768, 49152), "
      "(49152, 63504)]"
    ]
    compact = ray_engine.build_model(
      make, part, acts, chunks=4, chunk_size=chunk, layout="factored"
    )
  finally:
    ray.shutdown()
  for name in ("rewards", "next_states", "indptr", "indices", "degrees", "clipped"):
    np.testing.assert_array_equal(getattr(distributed, name), getattr(local, name), err_msg=name)
  # The factored layout's blocks, assembled, are the local model factored.
  expected = factored(local)
  for name in ("rewards", "lower", "upper", "clipped"):
    np.testing.assert_array_equal(getattr(compact, name), getattr(expected, name), err_msg=name)


@pytest.mark.slow
def test_ray_study_cells_equal_the_local_ones(local_study, tmp_path):
  _require_ray()
  out, _ = local_study
  result = _run_cli(
    "study", "consistency", "--levels", "0", "--out", str(tmp_path), "--ray", "--build-chunks", "2"
  )
  assert "RAY_IMPORTED True" in result.stdout
  local = json.loads((out / "study.json").read_text())["cells"]
  remote = json.loads((tmp_path / "study.json").read_text())["cells"]
  assert cells.without_timings(remote) == cells.without_timings(local)


def test_arm_control_timestep_must_be_positive():
  with pytest.raises(ValueError, match="control_timestep"):
    two_link_arm.stabilize(control_timestep=0.0)


@pytest.mark.slow
def test_a_refined_ts_cell_runs_at_its_ts_and_scores_on_the_base_grid(monkeypatch):
  coarse = paper_setup.arm_partition((-180, -90, 0, 5, 90), (-360, 0, 360))
  monkeypatch.setattr(consistency, "partition", lambda level: coarse)
  (row,) = consistency.StudyCell(1, ("box",), refined_ts=True).run()["cells"]
  assert (row["ts"], row["ts_mode"]) == (0.025, "refined")
  assert row["gamma"] == pytest.approx(0.98**0.5)
  # The same cell written out: the model at Ts = 0.025 s, its solve, and the paper's x0
  # run for 10 s, scored by the box reward at every 0.05 s (every second step).
  env = tasks.load("two_link_arm", "stabilize", task_kwargs={"control_timestep": 0.025})
  acts = actions.bound_levels(env.action_spec())
  model = builder.build_model(env, coarse, acts)
  theta = q_iteration.serial_q_iteration(model, gamma=row["gamma"], eps=1e-8).theta
  assert row["iterations"] > 0 and theta.min() == pytest.approx(row["theta_min"])
  long = tasks.load(
    "two_link_arm", "stabilize", task_kwargs={"control_timestep": 0.025, "time_limit": 10.0}
  )
  policy = InterpolatedPolicy(coarse, theta, acts)
  x0 = np.array(paper_setup.X0)
  trajectory = closed_loop.closed_loop(long, policy, x0, seconds=10.0, gamma=row["gamma"])
  assert len(trajectory.actions) == 400
  on_grid = two_link_arm.in_goal(trajectory.states[2::2])  # t = 0.05, 0.10, ..., 10.0 s.
  expected = np.sum(0.98 ** np.arange(200) * np.where(on_grid, 0.0, -1.0))
  assert row["box_returns"][0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.slow
def test_ray_leaderboard_cells_equal_the_local_ones(tmp_path):
  _require_ray()
  common = [
    "leaderboard",
    "--quick",
    "--no-video",
    "--problems",
    "pendulum/swingup,cartpole/balance",
  ]
  local = _run_cli(*common, "--out", str(tmp_path / "local"))
  remote = _run_cli(*common, "--out", str(tmp_path / "ray"), "--ray")
  assert "RAY_IMPORTED False" in local.stdout and "RAY_IMPORTED True" in remote.stdout
  rows = {
    where: json.loads((tmp_path / where / "leaderboard.json").read_text())["rows"]
    for where in ("local", "ray")
  }
  assert cells.without_timings(rows["ray"]) == cells.without_timings(rows["local"])
  for row in rows["local"]:
    for where in ("local", "ray"):
      np.testing.assert_array_equal(
        saved_model.load(tmp_path / where / row["model_file"]).theta,
        saved_model.load(tmp_path / "local" / row["model_file"]).theta,
      )


@pytest.mark.slow
def test_a_killed_study_resumes_to_the_clean_runs_cells(local_study, tmp_path):
  clean, _ = local_study
  out = tmp_path / "s"
  command = [sys.executable, "-m", "fqi_mujoco", "study", "consistency", "--levels", "0"]
  process = subprocess.Popen([*command, "--out", str(out), "--quiet"], stderr=subprocess.PIPE)
  deadline = time.monotonic() + 120
  while not (tmp_path / ".s.partial").exists() and time.monotonic() < deadline:
    time.sleep(0.01)
  time.sleep(2.0)  # Inside the cell: building or solving.
  process.kill()
  process.communicate()
  assert not out.exists()  # A first run killed leaves no finished-looking folder.
  _run_cli("study", "consistency", "--levels", "0", "--out", str(out))
  cells_of = lambda folder: json.loads((folder / "study.json").read_text())["cells"]  # noqa: E731
  assert cells.without_timings(cells_of(out)) == cells.without_timings(cells_of(clean))
  assert check_listed_files(out, manifest="study.json") == []
  assert sorted(p.name for p in tmp_path.iterdir()) == ["s"]
