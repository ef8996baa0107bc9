"""The command line on dm_control's own tasks: solve, evaluate, rollout, leaderboard."""

import json
import shutil
import subprocess
import sys
import time

import numpy as np
from PIL import Image
import pytest

from fqi_mujoco.storage import saved_model
from fqi_mujoco.storage.results_dir import ResultsDirectory, check_listed_files
from support import reference
from support.cli import child_env, decode_mp4, main_in_process, require_gl, run

# End-to-end runs of many seconds each: outside the fast loop, in CI.
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
  path = tmp_path_factory.mktemp("pendulum") / "p.npz"
  result = run(
    "solve",
    "--domain",
    "pendulum",
    "--task",
    "swingup",
    "--sizes",
    "21,15",
    "--velocity-bounds",
    "10",
    "--out",
    str(path),
    "--quiet",
  )
  return path, result


def test_solve_a_suite_problem_with_overrides(pendulum):
  path, result = pendulum
  assert "pendulum/swingup" in result.stdout and "315 x 3" in result.stdout
  saved = saved_model.load(path)
  assert (saved.domain, saved.task, saved.partition.shape) == ("pendulum", "swingup", (21, 15))
  assert [d.name for d in saved.partition.dimensions] == ["hinge", "hinge'"]
  assert saved.partition.dimensions[1].cores[-1] == 10.0 and saved.n_qpos == 1


def test_evaluate_writes_scores(pendulum, tmp_path):
  path, _ = pendulum
  out = tmp_path / "scores.json"
  video = tmp_path / "first.mp4"
  result = run(
    "evaluate", str(path), "--episodes", "2", "--seed", "3", "--json", str(out),
    "--video", str(video), "--width", "160", "--height", "120", "--fps", "25",
  )  # fmt: skip
  scores = json.loads(out.read_text())
  assert scores["seeds"] == [3, 4]
  saved = saved_model.load(path)
  for kind in ("interpolated", "greedy"):
    entry = scores["policies"][kind]
    expected = [r for r, _ in reference.protocol_returns(saved, kind, [3, 4])]
    assert entry["returns"] == expected
    assert entry["mean"] == pytest.approx(np.mean(expected)) and entry["min"] == min(expected)
    assert f"mean {np.mean(expected):.1f}" in result.stdout
  frames, fps = decode_mp4(video)  # The first episode's first 10 s, at 25 frames a second.
  assert fps == pytest.approx(25) and frames.shape == (251, 120, 160, 3)


def test_rollout_takes_as_many_numbers_as_the_state(pendulum, tmp_path):
  path, _ = pendulum
  out = tmp_path / "r.json"
  run("rollout", str(path), "--x0", "0.1,0", "--seconds", "1", "--json", str(out))
  states = np.array(json.loads(out.read_text())["states"])
  assert states.shape == (51, 2)  # 1 s at the suite's 0.02 s.
  for args, needle in ((["--x0", "1,2,3"], "2 numbers (hinge, hinge')"), ([], "--x0 is needed")):
    failed = run("rollout", str(path), *args, check=False)
    assert failed.returncode == 2 and needle in failed.stderr, failed.stderr


@pytest.mark.parametrize(
  "task, extra, needle",
  [("swingup", ["--angle-cores=0,90"], "only for two_link_arm"), ("spin", [], "registered")],
)
def test_arm_options_and_unknown_problems_are_refused(task, extra, needle, tmp_path):
  output = str(tmp_path / "x.npz")
  args = ["solve", "--domain", "pendulum", "--task", task, *extra, "--out", output]
  result = run(*args, check=False)
  assert result.returncode == 2 and needle in result.stderr, result.stderr


# One `leaderboard --quick` run, with its videos, that the leaderboard's tests start from
# (each on a copy): three runs of the same grid would check nothing more.
_QUICK = "pendulum/swingup,cartpole/balance,cartpole/swingup,point_mass/easy"


@pytest.fixture(scope="module")
def quick_board(tmp_path_factory):
  require_gl()
  out = tmp_path_factory.mktemp("quick") / "board"
  run("leaderboard", "--out", str(out), "--quick", "--problems", _QUICK)
  return out


def _copy(board, tmp_path):
  out = tmp_path / "board"
  shutil.copytree(board, out)
  return out


def test_leaderboard_quick_writes_everything_and_resumes(quick_board, tmp_path):
  out = _copy(quick_board, tmp_path)
  board = json.loads((out / "leaderboard.json").read_text())
  assert [r["problem"] for r in board["rows"]] == _QUICK.split(",")
  swingup = board["rows"][2]
  assert swingup["model_reused"] and swingup["sets"] == 5**4
  assert "| cartpole/swingup | 625 |" in (out / "leaderboard.md").read_text()
  with Image.open(out / "returns.png") as image:
    assert image.format == "PNG"
  frames, fps = decode_mp4(out / "videos" / "pendulum_swingup.mp4")
  assert fps == pytest.approx(25) and frames.shape[1:] == (240, 320, 3)
  again = run("leaderboard", "--out", str(out), "--quick", "--problems", _QUICK, "--no-video")
  # Three cells: pendulum, point mass, and the cartpoles' one (a shared model).
  assert again.stderr.count("already done with the same settings") == 3


def _wait_for(path_glob, folder, timeout=120):
  deadline = time.monotonic() + timeout
  while time.monotonic() < deadline:
    found = list(folder.glob(path_glob))
    if found:
      return found
    time.sleep(0.02)
  raise AssertionError(f"{path_glob} never appeared in {folder}")


def _start(*args):
  return subprocess.Popen(
    [sys.executable, "-m", "fqi_mujoco", *args],
    stdout=subprocess.PIPE,
    stderr=subprocess.PIPE,
    env=child_env(),
  )


def test_leaderboard_reuses_a_cell_only_with_the_files_it_computed(quick_board, tmp_path):
  out = _copy(quick_board, tmp_path)
  both = "cartpole/balance,cartpole/swingup"  # One cell, cartpole-balance+swingup.
  quick = ["leaderboard", "--out", str(out), "--quick", "--no-video", "--problems", both]
  model = out / "models" / "cartpole_balance.npz"
  assert saved_model.load(model).theta.shape[0] == 5**4
  # The full cartpole/balance alone (another cell, the same model file), killed once it has
  # saved its 78,771-set model, before its end: its stage keeps the quick cell's record.
  full = _start(
    "leaderboard", "--out", str(out), "--no-video", "--episodes", "1",
    "--problems", "cartpole/balance",
  )  # fmt: skip
  staged = tmp_path / ".board.partial" / "models" / "cartpole_balance.npz"
  deadline = time.monotonic() + 240
  while time.monotonic() < deadline and not (staged.is_file() and staged.stat().st_size > 100_000):
    time.sleep(0.05)
  full.kill()
  full.communicate()
  assert saved_model.load(staged).theta.shape[0] > 5**4
  again = run(*quick)
  assert "already done" not in again.stderr  # Its model file is not the one it computed.
  board = json.loads((out / "leaderboard.json").read_text())
  assert [r["sets"] for r in board["rows"]] == [5**4, 5**4]
  assert saved_model.load(model).theta.shape[0] == 5**4
  assert check_listed_files(out, manifest="leaderboard.json") == []
  assert sorted(p.name for p in tmp_path.iterdir()) == ["board"]


def test_leaderboard_keeps_nothing_of_problems_it_no_longer_lists(quick_board, tmp_path):
  out = _copy(quick_board, tmp_path)
  run("leaderboard", "--out", str(out), "--quick", "--no-video", "--problems", "pendulum/swingup")
  files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
  assert not any("point_mass" in name for name in files), files
  assert check_listed_files(out, manifest="leaderboard.json") == []


# LQR, then an entry that sleeps 5 ms a step (1000 steps an episode): a benchmark long
# enough to interrupt inside its second cell.
_BENCHMARK = ["benchmark", "--no-video", "--controllers", "lqr,support.slow_entry:make",
              "--problems", "cartpole/balance", "--episodes", "1"]  # fmt: skip


def test_leaderboard_study_and_benchmark_refuse_a_second_writer(tmp_path, monkeypatch, capsys):
  # The lock, tested in this process: a run holds the folder; each command then refuses it
  # in one line, before any work, and leaves the holder's folder alone.
  for command in (
    ["leaderboard", "--quick", "--no-video", "--problems", "pendulum/swingup"],
    ["study", "consistency", "--levels", "0", "--rewards", "box"],
    _BENCHMARK,
  ):
    out = tmp_path / command[0]
    with ResultsDirectory(out) as holder:
      assert main_in_process(monkeypatch, [*command, "--out", str(out)]) == 2
      (line,) = capsys.readouterr().err.strip().splitlines()
      assert "another fqi-mujoco run is writing" in line
      holder.commit({})
    assert check_listed_files(out) == []


def test_leaderboard_refuses_a_folder_with_a_users_file(tmp_path):
  out = tmp_path / "board"
  out.mkdir()
  (out / "notes.txt").write_text("mine")
  result = run("leaderboard", "--out", str(out), "--quick", "--no-video", check=False)
  assert result.returncode == 2 and "notes.txt" in result.stderr
  assert (out / "notes.txt").read_text() == "mine"
  dot = run("leaderboard", "--out", ".", "--quick", "--no-video", check=False)
  assert dot.returncode == 2 and "current directory" in dot.stderr


def test_solve_and_rollout_options_reach_the_model_and_the_policy(tmp_path):
  out = tmp_path / "arm.npz"
  run(
    "solve", "--out", str(out), "--sizes", "6,6,5,5", "--velocity-bounds", "6.283185307179586",
    "--spacing", "packed", "--action-repeat", "2", "--goal-faces", "outside", "--quiet",
  )  # fmt: skip
  saved = saved_model.load(out)
  assert saved.action_repeat == 2 and saved.task_kwargs == {"goal_faces": "outside"}
  velocity = saved.partition.dimensions[2].cores
  np.testing.assert_allclose(velocity, 2 * np.pi * np.sign(u := np.linspace(-1, 1, 5)) * u**2)
  for policy in ("interpolated", "greedy"):
    path = tmp_path / f"{policy}.json"
    run("rollout", str(out), "--policy", policy, "--seconds", "1", "--json", str(path))
    actions = np.array(json.loads(path.read_text())["actions"])
    levels = np.isin(actions, [-1.5, 0.0, 1.5, -1.0, 1.0]).all(axis=1)
    # Greedy applies one of the 9 discrete actions; interpolated blends them.
    assert levels.all() if policy == "greedy" else not levels.all()


def test_a_killed_benchmark_resumes_to_a_clean_runs_rows(tmp_path):
  clean, out = tmp_path / "clean", tmp_path / "killed"
  run(*_BENCHMARK, "--out", str(clean), "--quiet")
  process = _start(*_BENCHMARK, "--out", str(out), "--quiet")
  _wait_for("cells/lqr--cartpole-balance.json", tmp_path / ".killed.partial")
  process.kill()  # Inside the slow entry's cell: one cell kept, one not.
  process.communicate()
  assert not out.exists()
  again = run(*_BENCHMARK, "--out", str(out))
  assert again.stderr.count("already done with the same settings") == 1
  rows = {
    name: json.loads((tmp_path / name / "benchmark.json").read_text())["rows"]
    for name in ("clean", "killed")
  }
  timing = ("offline_s", "online_ms_median", "online_ms_p99", "peak_mb")
  strip = lambda r: {k: v for k, v in r.items() if k not in timing}  # noqa: E731
  assert [strip(r) for r in rows["killed"]] == [strip(r) for r in rows["clean"]]
  assert check_listed_files(out, manifest="benchmark.json") == []
  assert sorted(p.name for p in tmp_path.iterdir()) == ["clean", "killed"]
