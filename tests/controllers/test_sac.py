"""The learned entry: SAC trains through Gymnasium, saves its model, and scores by the protocol.

These need the optional extra `.[rl]` (Stable-Baselines3, torch); CI installs it, so a
missing extra fails here instead of hiding behind a skip.
"""

import importlib.util
import json

import numpy as np
import pytest

from fqi_mujoco import controllers, problems
from fqi_mujoco.controllers import sac
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.scoring import score as scoring
from fqi_mujoco.storage.results_dir import check_listed_files
from fqi_mujoco.studies.benchmark import study as benchmark

# End-to-end runs of many seconds each: outside the fast loop, in CI.
pytestmark = pytest.mark.slow

_ARM = problems.get("two_link_arm", "stabilize")


def test_the_rl_extra_is_installed():
  assert sac.available(), "pip install -e '.[rl]' (CI installs it)"


def test_a_short_training_saves_a_model_that_scores_through_the_protocol(tmp_path):
  # 300 steps: one and a half of the arm's 10 s training episodes.
  payload = benchmark.run(
    tmp_path / "b", controllers=["sac"], problems=[_ARM], starts=2, videos=False, train_steps=300
  )
  (row,) = payload["rows"]
  assert row["offline_transitions"] == 300 and row["settings"]["train_steps"] == 300
  assert row["settings"]["loaded_saved_model"] is False
  assert len(row["learning_curve"]["steps"]) == 1  # One finished training episode.
  assert row["learning_curve"]["steps"][0] == 200
  model = tmp_path / "b" / "models" / "sac-seed0--two_link_arm-stabilize.zip"
  record = json.loads(model.with_suffix(".json").read_text())
  assert record["settings"]["train_steps"] == 300 and record["train_seconds"] > 0
  assert (tmp_path / "b" / "learning.png").stat().st_size > 0
  assert 'src="learning.png"' in (tmp_path / "b" / "index.html").read_text()
  assert check_listed_files(tmp_path / "b", manifest="benchmark.json") == []
  # The saved model, loaded by a fresh entry (no training), scores the same returns.
  options = controllers.EntryOptions(train_steps=300, models=model.parent)
  again, _ = scoring.score("sac", _ARM, episodes=1, seed=0, starts=2, options=options)
  assert again["settings"]["loaded_saved_model"] is True
  assert again["returns"] == row["returns"]
  # Another budget is another model: the saved one is not reused for it.
  other = sac.SoftActorCritic(_ARM, train_steps=301, model_path=model)
  assert other._load_saved() is False


def test_training_is_reproducible_from_its_seed():
  def actions(seed):
    controller = sac.SoftActorCritic(_ARM, train_steps=150, seed=seed)
    controller.prepare(_ARM.environment())
    return np.array([controller(np.array([0.5, -1.0, 0.2, 0.1 * k])) for k in range(5)])

  np.testing.assert_array_equal(actions(0), actions(0))
  assert not np.array_equal(actions(0), actions(1))


def test_the_policy_sees_the_tasks_observation_computed_from_the_state():
  # Cartpole's observation (cart position, pole cos/sin, velocities) is not the state: the
  # controller computes it on its own copy of the task from the observed (qpos, qvel).
  problem = problems.get("cartpole", "swingup")
  controller = sac.SoftActorCritic(problem, train_steps=1)
  controller.prepare(problem.environment())
  env = problem.environment(random=3)
  time_step = env.reset()
  rng = np.random.default_rng(0)
  for _ in range(20):
    state = np.concatenate([env.physics.data.qpos, env.physics.data.qvel])
    flat = np.concatenate([np.ravel(v) for v in time_step.observation.values()])
    np.testing.assert_array_equal(controller.observation(state), flat)
    time_step = env.step(rng.uniform(-1, 1, 1))


def test_bad_budgets_and_a_missing_extra_are_clear_errors(monkeypatch):
  for bad in (0, -5, 1.5, True):
    with pytest.raises(ValidationError, match="train_steps must be a positive integer"):
      sac.SoftActorCritic(_ARM, train_steps=bad)
  real = importlib.util.find_spec
  monkeypatch.setattr(
    importlib.util, "find_spec", lambda name, *a: None if name == "torch" else real(name, *a)
  )
  with pytest.raises(ValidationError, match=r"needs Stable-Baselines3 and torch: pip install"):
    controllers.entry("sac").make(_ARM)


def test_nothing_imports_the_extra_until_sac_is_asked_for():
  import subprocess
  import sys

  code = (
    "import sys; from fqi_mujoco import controllers; from fqi_mujoco.studies import benchmark, "
    "robustness; "
    "controllers.entry('lqr'); print(sorted(m for m in ('torch', 'stable_baselines3') "
    "if m in sys.modules))"
  )
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
  assert result.returncode == 0, result.stderr
  assert result.stdout.strip() == "[]"


def test_hyperparameters_reach_the_library_and_decide_the_saved_model(tmp_path):
  model = tmp_path / "m.zip"
  tuned = {"learning_starts": 50, "use_sde": True, "train_freq": 4, "gradient_steps": 4}
  controller = sac.SoftActorCritic(_ARM, train_steps=100, hyperparameters=tuned, model_path=model)
  controller.prepare(_ARM.environment())
  policy = controller._policy
  assert (policy.learning_starts, policy.use_sde, policy.gradient_steps) == (50, True, 4)
  assert policy.train_freq.frequency == 4
  record = json.loads(model.with_suffix(".json").read_text())
  assert record["settings"]["hyperparameters"] == dict(sorted(tuned.items()))
  again = sac.SoftActorCritic(_ARM, train_steps=100, hyperparameters=dict(tuned), model_path=model)
  assert again.has_saved_model()
  # The defaults are another setting: the saved model is not theirs. With no overrides the
  # settings carry no "hyperparameters" key, as the records saved before overrides did.
  plain = sac.SoftActorCritic(_ARM, train_steps=100, model_path=model)
  assert not plain.has_saved_model() and "hyperparameters" not in plain.settings()


@pytest.mark.parametrize(
  ("bad", "message"),
  [
    ([("gamma", 0.9)], "hyperparameters must be a dict"),
    ({"policy": "CnnPolicy"}, "'policy' is not one of"),
    ({"gamma": "0.9"}, "gamma must be float, got '0.9'"),
    ({"learning_starts": True}, "learning_starts must be int, got True"),
    ({"use_sde": 1}, "use_sde must be bool, got 1"),
  ],
)
def test_bad_hyperparameters_are_clear_errors(bad, message):
  with pytest.raises(ValidationError, match=message):
    sac.SoftActorCritic(_ARM, hyperparameters=bad)


def test_a_benchmark_reuses_a_model_trained_elsewhere_and_reports_its_training_time(tmp_path):
  # A tuning sweep's folder: models named by their setting. The benchmark's entry finds the
  # one whose record has its settings, copies it into OUT/models and does not train.
  sweep = tmp_path / "sweep"
  hyperparameters = _ARM.preset("sac")["hyperparameters"]
  other = sac.SoftActorCritic(
    _ARM, train_steps=200, model_path=sweep / "sac-x--two_link_arm-stabilize.zip"
  )
  other.prepare(_ARM.environment())  # The library's defaults: not the benchmark's setting.
  trained = sac.SoftActorCritic(
    _ARM,
    train_steps=200,
    hyperparameters=dict(hyperparameters),
    model_path=sweep / "sac-y--two_link_arm-stabilize.zip",
  )
  trained.prepare(_ARM.environment())
  payload = benchmark.run(
    tmp_path / "b", controllers=["sac"], problems=[_ARM], starts=2, videos=False, train_steps=200,
    models=sweep,
  )  # fmt: skip
  (row,) = payload["rows"]
  assert row["settings"]["loaded_saved_model"] is True
  assert row["settings"]["hyperparameters"] == dict(sorted(hyperparameters.items()))
  copied = tmp_path / "b" / "models" / "sac-seed0--two_link_arm-stabilize.zip"
  assert copied.read_bytes() == (sweep / "sac-y--two_link_arm-stabilize.zip").read_bytes()
  assert row["offline_s"] >= trained.train_seconds > 0
  assert check_listed_files(tmp_path / "b", manifest="benchmark.json") == []
  # Nothing there with its settings: it trains (the wrong budget's model is not taken).
  fresh = sac.SoftActorCritic(
    _ARM, train_steps=201, model_path=tmp_path / "c" / "m.zip", reuse_from=sweep
  )
  assert fresh.prepare(_ARM.environment()).settings["loaded_saved_model"] is False
  assert fresh.has_saved_model()
  assert sorted(p.name for p in sweep.iterdir()) == [
    "sac-x--two_link_arm-stabilize.json", "sac-x--two_link_arm-stabilize.zip",
    "sac-y--two_link_arm-stabilize.json", "sac-y--two_link_arm-stabilize.zip",
  ]  # fmt: skip


def test_each_training_seed_is_its_own_model_cell_and_row_pooled_by_the_aggregate(tmp_path):
  payload = benchmark.run(
    tmp_path / "b", controllers=["sac", "lqr"], problems=[_ARM], starts=2, videos=False,
    train_steps=150, train_seeds=[1, 2],
  )  # fmt: skip
  sac_rows = [r for r in payload["rows"] if r["controller"] == "sac"]
  assert [r["train_seed"] for r in sac_rows] == [1, 2]
  assert [r["settings"]["seed"] for r in sac_rows] == [1, 2]
  (lqr,) = [r for r in payload["rows"] if r["controller"] == "lqr"]
  assert "train_seed" not in lqr  # No seed decides a planner's result: one row.
  for s in (1, 2):
    model = tmp_path / "b" / "models" / f"sac-seed{s}--two_link_arm-stabilize.zip"
    assert json.loads(model.with_suffix(".json").read_text())["settings"]["seed"] == s
    cell = tmp_path / "b" / "cells" / f"sac-seed{s}--two_link_arm-stabilize.json"
    assert json.loads(cell.read_text())["settings"]["train_seed"] == s
  # The aggregate's runs of sac are both seeds' starts: 2 x 2, against lqr's 2.
  section = payload["aggregate"]
  assert section["runs_per_task"] == {"sac": 4, "lqr": 2}
  assert section["entries"]["sac"]["training_seeds"] == 2
  table = (tmp_path / "b" / "benchmark.md").read_text()
  assert "| sac (seed 1) |" in table and "| sac (seed 2) |" in table
  assert "sac (2 training seeds" in table
  for bad in ([-1], [1.0], [True], [], [0, 0], 1):
    with pytest.raises(ValidationError, match="train_seeds must be"):
      benchmark.run(tmp_path / "c", controllers=["sac"], problems=[_ARM], train_seeds=bad)


def test_bad_reuse_folders_are_clear_errors(tmp_path):
  with pytest.raises(ValidationError, match="reuse_from needs a model_path"):
    sac.SoftActorCritic(_ARM, reuse_from=tmp_path)
  with pytest.raises(ValidationError, match="is not a folder"):
    sac.SoftActorCritic(_ARM, model_path=tmp_path / "m.zip", reuse_from=tmp_path / "none")
  with pytest.raises(ValidationError, match="models must be a folder of trained models"):
    benchmark.run(tmp_path / "b", controllers=["sac"], problems=[_ARM], models=tmp_path / "none")
