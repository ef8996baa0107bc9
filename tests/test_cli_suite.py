"""The command line on dm_control's own tasks: solve, evaluate, rollout, leaderboard."""

import json

import numpy as np
from PIL import Image
import pytest

from fqi_mujoco.storage import saved_model
from support.cli import decode_mp4, require_gl, run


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
    "--output",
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
  result = run("evaluate", str(path), "--episodes", "2", "--seed", "3", "--json", str(out))
  scores = json.loads(out.read_text())
  assert scores["seeds"] == [3, 4]
  for kind in ("interpolated", "greedy"):
    entry = scores["policies"][kind]
    assert len(entry["returns"]) == 2 and entry["min"] <= entry["mean"] <= entry["max"]
    assert kind in result.stdout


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
  args = ["solve", "--domain", "pendulum", "--task", task, *extra, "--output", output]
  result = run(*args, check=False)
  assert result.returncode == 2 and needle in result.stderr, result.stderr


def test_leaderboard_quick_writes_everything_and_resumes(tmp_path):
  require_gl()
  out = tmp_path / "board"
  chosen = "pendulum/swingup,cartpole/balance,cartpole/swingup"
  run("leaderboard", "--out", str(out), "--quick", "--problems", chosen)
  board = json.loads((out / "leaderboard.json").read_text())
  assert [r["problem"] for r in board["rows"]] == chosen.split(",")
  swingup = board["rows"][2]
  assert swingup["model_reused"] and swingup["sets"] == 5**4
  assert "| cartpole/swingup | 625 |" in (out / "leaderboard.md").read_text()
  with Image.open(out / "returns.png") as image:
    assert image.format == "PNG"
  frames, fps = decode_mp4(out / "videos" / "pendulum_swingup.mp4")
  assert fps == pytest.approx(25) and frames.shape[1:] == (240, 320, 3)
  again = run("leaderboard", "--out", str(out), "--quick", "--problems", chosen, "--no-video")
  assert again.stderr.count("already done with the same settings") == 2
