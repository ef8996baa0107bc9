"""0.6.0's module paths that moved keep working for one release: each warns, naming the new
place, and is the new module itself (so a name read through it is the same object)."""

import importlib
import sys

import pytest

_MOVED = {
  "fqi_mujoco.algorithm.predictive_sampling": "fqi_mujoco.algorithm.planners.predictive_sampling",
  "fqi_mujoco.algorithm.cross_entropy": "fqi_mujoco.algorithm.planners.cross_entropy",
  "fqi_mujoco.algorithm.ilqg": "fqi_mujoco.algorithm.planners.ilqg",
  "fqi_mujoco.studies.scoring": "fqi_mujoco.scoring.score",
  "fqi_mujoco.studies.budgets": "fqi_mujoco.studies.benchmark.budgets",
  "fqi_mujoco.studies.aggregate": "fqi_mujoco.studies.benchmark.aggregate",
  "fqi_mujoco.studies.robustness_criteria": "fqi_mujoco.studies.robustness.criteria",
  "fqi_mujoco.studies.robustness_intervals": "fqi_mujoco.studies.robustness.intervals",
  "fqi_mujoco.studies.robustness_scores": "fqi_mujoco.studies.robustness.scores",
  "fqi_mujoco.studies.perturbations": "fqi_mujoco.studies.robustness.perturbations",
  "fqi_mujoco.studies.planner_tuning": "fqi_mujoco.studies.tuning.planners",
  "fqi_mujoco.studies.speed_table": "fqi_mujoco.studies.speed.table",
  "fqi_mujoco.studies.planner_speed": "fqi_mujoco.studies.speed.planners",
  "fqi_mujoco.studies.timing": "fqi_mujoco.studies.speed.timing",
}


@pytest.mark.parametrize("old", sorted(_MOVED))
def test_an_old_path_warns_and_is_the_new_module(old):
  sys.modules.pop(old, None)
  with pytest.warns(DeprecationWarning, match=f"{old} moved to {_MOVED[old]}"):
    module = importlib.import_module(old)
  assert module is importlib.import_module(_MOVED[old])


@pytest.mark.parametrize(
  ("package", "names"),
  [
    ("fqi_mujoco.studies.benchmark", ["run", "markdown_report", "markdown_table"]),
    ("fqi_mujoco.studies.robustness", ["run", "markdown_tables", "scores", "RobustnessCell"]),
    ("fqi_mujoco.studies.tuning", ["GRIDS", "label", "sweep"]),
    ("fqi_mujoco.studies.speed", ["run"]),
  ],
)
def test_a_study_that_became_a_folder_keeps_its_names(package, names):
  module = importlib.import_module(package)
  assert all(callable(getattr(module, n)) or getattr(module, n) for n in names)


def test_the_preset_tables_of_0_6_read_the_registrations_with_a_warning():
  from fqi_mujoco import problems
  from fqi_mujoco.problems import presets

  with pytest.warns(DeprecationWarning, match="presets.MPC moved"):
    table = presets.MPC
  assert table["acrobot/swingup"] == dict(problems.get("acrobot", "swingup").presets)["mpc"]
  with pytest.warns(DeprecationWarning):
    assert "acrobot/swingup" not in presets.ILQG
