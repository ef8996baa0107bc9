"""The planners' targets file: typed once, checked against the registry, and its text,
check and shown number all come from a target's bounds."""

import json
import pathlib

import pytest
import targets

from fqi_mujoco.errors import ValidationError

_ROOT = pathlib.Path(__file__).resolve().parents[2]


def _write(tmp_path, rows):
  path = tmp_path / "targets.json"
  path.write_text(json.dumps({"targets": rows}))
  return path


def test_the_committed_targets_load_and_name_registered_problems():
  loaded = targets.load(_ROOT / "docs" / "results" / "data" / "targets.json")
  assert {t.kind for t in loaded} == {"mean", "held", "time"}
  assert any(t.problem == "acrobot/swingup" and t.min_at_least == 100 for t in loaded)


def test_a_mean_target_is_met_only_when_every_bound_holds():
  target = targets.Target(problem="pendulum/swingup", mean_at_least=800, min_above=0)
  assert target.text() == ">= 800, every episode above 0"
  assert target.met({"mean": 800.0, "min": 0.5})
  assert not target.met({"mean": 900.0, "min": 0.0})  # Its worst episode fails the bound.
  assert not target.met({"mean": 799.9, "min": 500.0})
  assert target.measured({"mean": 812.25, "min": 3.0}) == "812.2 (min 3.0)"


def test_a_time_target_judges_the_first_start():
  target = targets.Target(problem="two_link_arm/stabilize", entry="ilqg", in_goal_by_s=3.0)
  assert target.met({"starts": [{"time_to_goal_s": 2.5}]})
  assert not target.met({"starts": [{"time_to_goal_s": None}]})
  assert target.measured({"starts": [{"time_to_goal_s": None}]}) == "never"


def test_a_target_judges_its_planners_rows_with_or_without_settings():
  anyone = targets.Target(problem="two_link_arm/stabilize", held_at_least=29)
  ilqg = targets.Target(problem="two_link_arm/stabilize", entry="ilqg", in_goal_by_s=3.0)
  arm = "two_link_arm/stabilize"
  for controller in ("ilqg", "ilqg[horizon_s=0.3]", "mpc", "cem[samples=64]"):
    assert anyone.judges({"controller": controller, "problem": arm})
  assert ilqg.judges({"controller": "ilqg[horizon_s=0.3,iterations=2]", "problem": arm})
  assert not ilqg.judges({"controller": "mpc", "problem": arm})
  assert not ilqg.judges({"controller": "ilqg", "problem": "pendulum/swingup"})
  # Not planners: LQR, fuzzy Q-iteration, a user's entry.
  for controller in ("lqr", "fqi[action_levels=5]", "mine.module:make"):
    assert not anyone.judges({"controller": controller, "problem": arm})


@pytest.mark.parametrize(
  ("row", "words"),
  [
    ({"problem": "acrobot/swing", "mean_at_least": 1}, "problem must be a registered problem"),
    ({"problem": "acrobot/swingup", "mean_atleast": 1}, "unknown key(s) ['mean_atleast']"),
    ({"problem": "acrobot/swingup", "min_at_least": 1}, "a target states mean_at_least"),
    ({"problem": "acrobot/swingup", "mean_at_least": 1, "held_at_least": 2}, "a target states"),
    ({"problem": "acrobot/swingup", "mean_at_least": "400"}, "mean_at_least must be a number"),
    ({"problem": "acrobot/swingup", "entry": "sac", "mean_at_least": 1}, "entry must be one of"),
    ({"problem": "two_link_arm/stabilize", "in_goal_by_s": 3.0}, "name entry"),
  ],
)
def test_a_bad_target_is_refused_by_name(tmp_path, row, words):
  with pytest.raises(ValidationError) as e:
    targets.load(_write(tmp_path, [row]))
  assert "targets.json target 0" in str(e.value)
  assert words in str(e.value)
