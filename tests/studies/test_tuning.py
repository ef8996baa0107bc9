"""The baselines' tuning sweeps: each setting scored on the tuning seeds, SAC's models kept."""

import json

import numpy as np
import pytest

from fqi_mujoco import problems
from fqi_mujoco.algorithm import closed_loop
from fqi_mujoco.controllers.lqr import LQR
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import paper_setup
from fqi_mujoco.studies.tuning import baselines as tuning
from support.cli import main_in_process


def test_the_arms_tuning_starts_are_not_among_its_scored_starts():
  scored = {tuple(np.round(x, 9)) for x in np.array(paper_setup.STARTS)}
  tuned = {tuple(np.round(x, 9)) for x in paper_setup.TUNING_STARTS}
  assert len(tuned) == 5 and not scored & tuned


def test_an_lqr_row_is_the_settings_mean_return_on_the_tuning_starts(tmp_path):
  table = tuning.sweep(
    "lqr", problem_names=["two_link_arm/stabilize"], setting_indices=[8], log=lambda _: None,
    out=tmp_path / "lqr.json",
  )  # fmt: skip
  (row,) = table.splitlines()[2:]
  arm = problems.get("two_link_arm", "stabilize")
  lqr = LQR(q_scale=10.0, r_scale=10.0, goal=arm.goal)
  lqr.prepare(arm.environment())
  env, seconds = arm.environment(), paper_setup.SECONDS
  runs = [
    closed_loop.closed_loop(env, lqr, x0, seconds=seconds, gamma=paper_setup.GAMMA)
    for x0 in paper_setup.TUNING_STARTS
  ]
  returns = [run.discounted_return for run in runs]
  assert row.startswith("| q_scale 10, r_scale 10 | two_link_arm/stabilize | ")
  assert row.split(" | ")[2] == f"{np.mean(returns):.1f}"
  # The file keeps the same row, in the planners' sweeps' format (the site renders it).
  (kept,) = json.loads((tmp_path / "lqr.json").read_text())["rows"]
  assert kept["settings"] == {"q_scale": 10.0, "r_scale": 10.0}
  assert kept["mean"] == pytest.approx(np.mean(returns), abs=1e-9)


@pytest.mark.slow
def test_the_sac_sweep_trains_each_setting_once_and_resumes_from_its_models(tmp_path):
  arm = ["two_link_arm/stabilize"]
  first = tuning.sweep("sac", problem_names=arm, models=tmp_path, train_steps=200, log=print)
  labels = [row.split(" | ")[0].lstrip("| ") for row in first.splitlines()[2:]]
  assert labels == [
    "defaults",
    "use_sde True, train_freq 64, gradient_steps 64",
    "learning_starts 10000",
  ]
  models = sorted(p.name for p in tmp_path.glob("*.zip"))
  assert models == [
    "sac-defaults-seed0--two_link_arm-stabilize.zip",
    "sac-learning_starts_10000-seed0--two_link_arm-stabilize.zip",
    "sac-use_sde_True_train_freq_64_gradient_steps_64-seed0--two_link_arm-stabilize.zip",
  ]
  stamps = {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()}
  again = tuning.sweep("sac", problem_names=arm, models=tmp_path, train_steps=200, log=print)
  assert [r.split(" | ")[2] for r in again.splitlines()[2:]] == [
    r.split(" | ")[2] for r in first.splitlines()[2:]
  ]
  assert {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()} == stamps  # Loaded, not retrained.


def test_bad_sweep_arguments_are_clear_errors(capsys, tmp_path, monkeypatch):
  with pytest.raises(ValidationError, match="entry must be one of"):
    tuning.sweep("ppo")
  with pytest.raises(ValidationError, match=r"settings: index 3 is not in 0..2"):
    tuning.sweep("sac", setting_indices=[3])
  with pytest.raises(ValidationError, match="problems: 'cartpole/balance' is not one of"):
    tuning.sweep("sac", problem_names=["cartpole/balance"])
  a_file = tmp_path / "a_file"
  a_file.write_text("")
  for argv, needle in (
    (["sac", "--settings", "1,x"], "--settings: must be comma-separated integers, got '1,x'"),
    (["sac", "--train-steps", "0"], "--train-steps: must be >= 1, got '0'"),
    (["lqr", "--train-steps", "5"], "--train-steps applies only to the entries that train"),
    (["mpc", "--models", str(tmp_path)], "--models applies only to the entries that train"),
    # Checked before any training, not at the first save 25 minutes later.
    (["sac", "--models", str(a_file)], "exists and is not a folder"),
    (["sac", "--problems", "cartpole/balance"], "is not one of"),
  ):
    assert main_in_process(monkeypatch, ["tune", *argv]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], lines


def test_every_swept_horizon_is_a_whole_number_of_its_problems_control_steps():
  # A sweep stops at the first value its problem cannot take: none may be there.
  from fqi_mujoco.algorithm import durations
  from fqi_mujoco.studies.tuning import planners

  for key, (base, coordinates, names) in planners.SWEEPS.items():
    for name in names:
      period = problems.get(*name.split("/")).environment().control_timestep()
      values = dict(coordinates).get("horizon_s", [])
      values = values.get(name, []) if isinstance(values, dict) else values
      for horizon in [base.get("horizon_s", 1.0), *values]:
        durations.whole_steps(horizon, period, message=f"{key} on {name}: {horizon}")


def test_the_last_coordinate_takes_the_smallest_value_within_the_tie_except_at_a_stated_grid():
  from fqi_mujoco.studies.tuning import planners

  def tried(entry, key, means):
    return {planners._name(entry, {key: v}): m for v, m in means.items()}

  means = {16: 640.0, 32: 652.0, 128: 662.9}  # 652.0 is within 2% of 662.9; 640.0 is not.
  for entry, last, chosen in (("mpc", True, 32), ("mpc", False, 128), ("fqi-scale", True, 128)):
    rows = tried(entry, "samples", means)
    assert planners._chosen(entry, {}, "samples", [16, 32, 128], rows, last) == chosen, entry
  # The stated-grid sweep scores fuzzy Q-iteration entries, at its own base grid.
  base, coordinates, names = planners.SWEEPS["fqi-scale"]
  name = planners._name("fqi-scale", base)
  assert name.startswith("fqi[") and "sizes=(21, 51, 21, 33)" in name
  assert names == ["cartpole/swingup"] and [k for k, _ in coordinates] == ["action_levels", "gamma"]
