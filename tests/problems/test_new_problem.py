"""Adding a task is one registration: with no other change, a dm_control task registered
here gets benchmark rows for the model-based entries, a robustness row and a Gymnasium id
that passes Gymnasium's checker."""

import numpy as np
import pytest

from fqi_mujoco import problems
from fqi_mujoco.problems import Problem, Success, goals, suite_rewards
from fqi_mujoco.studies.benchmark import study as benchmark
from fqi_mujoco.studies.robustness import study as robustness

_GYM_ID = "fqi_mujoco/CartpoleBalanceSparse-v0"


@pytest.fixture
def registered():
  # A suite task no registration knows, with a short episode so that the planner is quick.
  problem = problems.register(
    Problem(
      "cartpole",
      "balance_sparse",
      sizes=(5, 9, 5, 7),
      velocity_bounds=(5.0, 15.0),
      action_repeat=5,
      task_kwargs=(("time_limit", 1.0),),
      success=Success("pole_and_rails", angle_deg=12.0, pole="hinge_1", cart="slider"),
      goal=goals.CARTPOLE,  # The model-based entries' goal: the registration names it.
      rewards=suite_rewards.cartpole_sparse,
      gym_id=_GYM_ID,
    )
  )
  yield problem
  problems.unregister("cartpole", "balance_sparse")


@pytest.mark.slow  # The sampling planner's episodes: a few seconds.
def test_a_registered_task_gets_benchmark_rows(registered, tmp_path):
  payload = benchmark.run(
    tmp_path / "b", controllers=["lqr", "mpc"], problems=[registered], episodes=2, videos=False
  )
  rows = {r["controller"]: r for r in payload["rows"]}
  assert set(rows) == {"lqr", "mpc"}
  for row in rows.values():
    assert row["problem"] == "cartpole/balance_sparse" and row["control_steps"] == 200
    assert len(row["returns"]) == 2 and all(np.isfinite(row["returns"]))
  assert rows["lqr"]["mean"] == pytest.approx(100.0)  # Balanced for every step of 1 s.


def test_a_registered_task_gets_a_robustness_row(registered, tmp_path):
  payload = robustness.run(
    tmp_path / "r", controllers=["lqr"], problems=[registered], criteria=["delay"], steps=3,
    videos=False,
  )  # fmt: skip
  (row,) = payload["scores"]
  assert row["problem"] == "cartpole/balance_sparse" and row["nominal_success"] == 100.0
  assert row["delay"] is not None


def test_a_registered_task_gets_a_gymnasium_id(registered):
  import gymnasium  # The gym extra, which the README's test command installs.
  from gymnasium.utils.env_checker import check_env

  import fqi_mujoco.gymnasium_envs  # noqa: F401  # Registers the ids, and any registered later.

  env = gymnasium.make(_GYM_ID)
  check_env(env.unwrapped, skip_render_check=True)
  observation, _ = env.reset(seed=3)
  assert observation.shape == (5,)
