"""The planners' LQR catch on acrobot: its control is the tuned LQR entry's, its check agrees
with that entry run in the real environment, and a planner with it holds the upright."""

import mujoco
import numpy as np
import pytest

from fqi_mujoco import controllers, problems
from fqi_mujoco.algorithm.planners import lqr_catch
from fqi_mujoco.controllers.contract import Checked
from fqi_mujoco.controllers.lqr import LQR
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import goals
from fqi_mujoco.scoring import score as scoring

ACROBOT = problems.get("acrobot", "swingup")
NEAR = np.array([0.083, 0.113, -0.243, -0.214])  # A state a planner passed, in the basin.
DOWN = np.array([np.pi - 0.1, 0.0, 0.0, 0.0])  # Hanging: no regulator about the top holds it.


def _prepared(name: str):
  made = controllers.entry(name).make(ACROBOT)
  made.prepare(ACROBOT.environment())
  return made


def _entry_run(x0: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
  """The LQR entry, stepped in the dm_control environment from x0: (rewards, last state)."""
  env = ACROBOT.environment()
  regulator = LQR(goal=ACROBOT.goal)
  regulator.prepare(env)
  env.reset()
  with env.physics.reset_context():
    env.physics.data.qpos[:] = x0[:2]
    env.physics.data.qvel[:] = x0[2:]
  rewards = []
  for _ in range(steps):
    x = np.concatenate([env.physics.data.qpos, env.physics.data.qvel])
    rewards.append(env.step(regulator(x)).reward)
  return np.array(rewards), np.concatenate([env.physics.data.qpos, env.physics.data.qvel])


def test_the_catchs_control_is_the_tuned_lqr_entrys():
  made = _prepared("mpc[catch=lqr,samples=4,horizon_s=0.1]")
  catch = made.controller.catch
  regulator = LQR(goal=ACROBOT.goal)
  regulator.prepare(ACROBOT.environment())
  states = np.random.default_rng(0).normal(size=(50, 4)) * [0.3, 0.3, 1.0, 1.0]
  for x in states:
    # The same linearisation and Riccati solution: equal up to LAPACK's rounding.
    np.testing.assert_allclose(catch.action(x), regulator(x), rtol=1e-9, atol=1e-9)
  made.controller.close()


def test_the_linear_level_is_the_largest_on_which_no_control_saturates():
  made = _prepared("mpc[catch=lqr,samples=4,horizon_s=0.1]")
  catch = made.controller.catch
  # Points on the ellipsoid e' P e = c: e = c^(1/2) L^-T z, P = L L', |z| = 1.
  lower = np.linalg.cholesky(catch.cost_to_go)
  z = np.random.default_rng(1).normal(size=(20_000, 4))
  z /= np.linalg.norm(z, axis=1, keepdims=True)
  e = np.sqrt(catch.linear_level) * np.linalg.solve(lower.T, z.T).T
  np.testing.assert_allclose(np.einsum("nd,de,ne->n", e, catch.cost_to_go, e), catch.linear_level)
  controls = np.abs(e @ catch.gain.T)
  assert controls.max() <= catch.high[0] * (1 + 1e-9)
  assert controls.max() >= 0.99 * catch.high[0]  # Attained: no larger level would do.
  # Inside INSIDE of it, one control period of the regulator on the model lowers e' P e:
  # the margin the module's docstring claims for the model's nonlinearity.
  for x in np.sqrt(lqr_catch.INSIDE) * e[:2000]:  # On e' P e = INSIDE c.
    catch.data.qpos[:], catch.data.qvel[:] = x[:2], x[2:]
    catch.data.ctrl[:] = catch.action(x)
    mujoco.mj_step(catch.model, catch.data, nstep=catch.n_substeps)
    after = np.concatenate([catch.data.qpos, catch.data.qvel])
    assert catch.value(after) < catch.value(x)
  made.controller.close()


def test_the_check_that_stops_once_inside_gives_the_whole_runs_verdict():
  made = _prepared("mpc[catch=lqr,samples=4,horizon_s=0.1]")
  catch = made.controller.catch
  rng = np.random.default_rng(3)
  states = [NEAR, DOWN, np.zeros(4)]
  states += list(rng.normal(size=(60, 4)) * [0.002, 0.005, 0.02, 0.05])
  verdicts = [catch.captures(x) for x in states]
  assert verdicts == [catch.captures_slowly(x) for x in states]
  assert 5 <= sum(verdicts) <= len(states) - 5  # Both verdicts are among them.
  made.controller.close()


def test_the_check_agrees_with_the_lqr_entry_run_in_the_environment():
  made = _prepared("mpc[catch=lqr,samples=4,horizon_s=0.1]")
  catch = made.controller.catch
  assert catch.horizon == 200 and catch.physics_steps_per_check == 200
  assert catch.captures(NEAR)
  rewards, last = _entry_run(NEAR, 200)
  assert catch.value(last) <= lqr_catch.INSIDE * catch.linear_level
  assert rewards[-50:].min() > 0.999
  assert not catch.captures(DOWN)
  rewards, last = _entry_run(DOWN, 200)
  assert catch.value(last) > lqr_catch.INSIDE * catch.linear_level
  made.controller.close()


def test_a_planner_with_the_catch_holds_the_upright_and_acts_as_the_lqr_there():
  made = _prepared("mpc[catch=lqr,samples=4,horizon_s=0.1]")
  entry = made.controller
  env = ACROBOT.environment()
  env.reset()
  with env.physics.reset_context():
    env.physics.data.qpos[:] = NEAR[:2]
    env.physics.data.qvel[:] = NEAR[2:]
  rewards = []
  for _ in range(300):
    x = np.concatenate([env.physics.data.qpos, env.physics.data.qvel])
    u = entry(x)
    np.testing.assert_array_equal(u, entry.catch.action(x))
    rewards.append(env.step(u).reward)
  assert min(rewards[-100:]) > 0.999
  last = np.concatenate([env.physics.data.qpos, env.physics.data.qvel])
  error = goals.wrapped_error(last, ACROBOT.goal)
  assert np.abs(error).max() < 1e-3
  # From the hanging state the planner acts, not the catch.
  entry.reset()
  assert not entry.catch.captures(DOWN)
  made.controller.close()


def test_the_check_is_counted_in_the_physics_steps_of_a_control_step():
  plain = controllers.entry("mpc[samples=4,horizon_s=0.1]").make(ACROBOT)
  caught = controllers.entry("mpc[catch=lqr,samples=4,horizon_s=0.1,catch_horizon_s=0.5]").make(
    ACROBOT
  )
  env = ACROBOT.environment()
  steps = plain.prepare(env).online_steps_per_control_step
  prepared = caught.prepare(env)
  assert prepared.online_steps_per_control_step == steps + 50
  assert prepared.settings["catch"] == "lqr" and prepared.settings["catch_horizon_s"] == 0.5
  plain.controller.close()
  caught.controller.close()


@pytest.mark.parametrize(
  "name, message",
  [
    ("mpc[catch='pid']", "catch must be one of ['none', 'lqr'], got 'pid'"),
    ("cem[catch=lqr,catch_horizon_s=0]", "catch_horizon_s must be a finite number > 0, got 0"),
  ],
)
def test_a_bad_catch_is_refused_naming_it(name, message):
  with pytest.raises(ValidationError, match=message.replace("[", r"\[")):
    controllers.entry(name).make(ACROBOT)


def test_a_catch_horizon_of_no_whole_control_steps_is_refused_at_prepare():
  made = controllers.entry("mpc[catch=lqr,samples=4,horizon_s=0.1,catch_horizon_s=0.015]").make(
    ACROBOT
  )
  with pytest.raises(ValidationError, match="catch_horizon_s must be a multiple of Ts, got 0.015"):
    made.prepare(ACROBOT.environment())
  made.controller.close()


def test_the_real_time_agent_runs_the_entrys_catch_and_reports_it():
  made = controllers.entry("mpc[catch=lqr,samples=4,horizon_s=0.1]").make(ACROBOT)
  assert isinstance(made, Checked)
  row, first = scoring.score_controller(made, ACROBOT, episodes=1, seed=100, real_time="agent")
  rt = row["real_time"]
  # From a random start the LQR about the top holds nothing; its check runs every step.
  assert rt["caught_steps"] == 0 and rt["catch_ms_median"] > 0
  assert rt["plans"] > 0 and len(first.actions) == 1000
  made.controller.close()
