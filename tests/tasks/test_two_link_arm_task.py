"""The two-link arm task: its start states, time limit, wrap, saturation and reward (14)."""

from dm_control import suite
from dm_control.rl import control
import numpy as np
import pytest

from fqi_mujoco import tasks
from fqi_mujoco.tasks import two_link_arm

_FIVE_DEG = np.deg2rad(5.0)


def _env(**task_kwargs):
  return tasks.load("two_link_arm", "stabilize", task_kwargs=task_kwargs)


def test_random_start_covers_the_state_domain():
  env = _env(random=3)
  starts = np.array([env.physics.state() for _ in range(200) if env.reset()])
  assert np.all(np.abs(starts[:, :2]) <= np.pi) and np.all(np.abs(starts[:, 2:]) <= 2 * np.pi)
  assert starts[:, 2:].max() > 5 and starts[:, :2].min() < -2.5


def test_observation_names():
  assert list(_env().observation_spec()) == ["angles", "velocities"]


def test_timestep_and_time_limit():
  env = _env(initial_state=[-np.pi, -np.pi, 0, 0])
  assert env.control_timestep() == pytest.approx(0.05)
  ts, steps = env.reset(), 0
  while not ts.last():
    ts, steps = env.step(np.zeros(2)), steps + 1
  assert steps == 200  # 10 s at 20 Hz.


@pytest.mark.parametrize("faces, expected", [("inside", 0.0), ("outside", -1.0)])
def test_state_on_goal_faces_after_the_wrap(faces, expected):
  # Every corner of the box: angles at +-5 deg held by zero torque from zero velocity.
  for a1 in (-_FIVE_DEG, _FIVE_DEG):
    for a2 in (-_FIVE_DEG, _FIVE_DEG):
      env = _env(initial_state=[a1, a2, 0, 0], goal_faces=faces)
      env.reset()
      ts = env.step(np.zeros(2))
      np.testing.assert_array_equal(ts.observation["angles"], [a1, a2])  # Exactly on faces.
      assert ts.reward == expected


@pytest.mark.parametrize("faces", two_link_arm.GOAL_FACES)
def test_reward_inside_on_and_outside_every_face(faces):
  bounds = np.array([_FIVE_DEG, _FIVE_DEG, 0.1, 0.1])
  assert two_link_arm.reward(np.zeros(4), goal_faces=faces) == 0.0
  assert two_link_arm.reward(0.5 * bounds, goal_faces=faces) == 0.0
  on_face_reward = 0.0 if faces == "inside" else -1.0
  for p in range(4):
    for sign in (-1, 1):
      state = np.zeros(4)
      state[p] = sign * bounds[p]
      assert two_link_arm.reward(state, goal_faces=faces) == on_face_reward
      state[p] = sign * np.nextafter(bounds[p], np.inf)
      assert two_link_arm.reward(state, goal_faces=faces) == -1.0


def test_reward_is_one_definition_for_batches_and_the_environment():
  env = _env(random=5)
  env.reset()
  states, rewards = [], []
  for _ in range(50):
    rewards.append(env.step(np.array([0.0, 1.0])).reward)
    states.append(env.physics.state())
  np.testing.assert_array_equal(two_link_arm.reward(np.array(states)), rewards)
  np.testing.assert_array_equal(env.task.transition_rewards(None, None, np.array(states)), rewards)


def test_wrap_and_saturation():
  angles = np.array([-np.pi, np.pi, 3 * np.pi / 2, -3 * np.pi / 2, 7.0, _FIVE_DEG])
  wrapped = two_link_arm.wrap_angles(angles)
  assert np.all((wrapped >= -np.pi) & (wrapped < np.pi))
  np.testing.assert_allclose(np.cos(wrapped), np.cos(angles), atol=1e-12)
  assert wrapped[0] == -np.pi and wrapped[1] == -np.pi and wrapped[-1] == _FIVE_DEG
  inside = np.random.default_rng(0).uniform(-np.pi, np.pi, 1000)
  np.testing.assert_array_equal(two_link_arm.wrap_angles(inside), inside)  # Bit-identical.
  states = two_link_arm.normalize_states([[4.0, -4.0, 7.0, -7.0], [0, 0, 6.0, -6.0]])
  np.testing.assert_array_equal(states[:, 2:], [[2 * np.pi, -2 * np.pi], [6.0, -6.0]])


def test_environment_applies_wrap_and_saturation():
  start, action = [np.pi - 0.01, 0, 2 * np.pi, 2 * np.pi], np.array([1.5, 1.0])
  raw = _env(initial_state=start)
  raw.reset()
  raw.physics.set_control(action)
  raw.physics.step(5)  # One control period without the task's normalisation.
  raw_state = np.concatenate([raw.physics.data.qpos, raw.physics.data.qvel])
  assert raw_state[0] > np.pi and raw_state[2:].max() > 2 * np.pi

  env = _env(initial_state=start)
  env.reset()
  ts = env.step(action)
  np.testing.assert_array_equal(ts.observation["angles"], two_link_arm.wrap_angles(raw_state[:2]))
  np.testing.assert_array_equal(
    ts.observation["velocities"], np.clip(raw_state[2:], -2 * np.pi, 2 * np.pi)
  )
  np.testing.assert_array_equal(env.physics.data.qvel, ts.observation["velocities"])


@pytest.mark.parametrize(
  "action, match",
  [
    (np.zeros(3), "shape"),
    (np.array([np.nan, 0.0]), "finite"),
    (np.array([0.0, np.inf]), "finite"),
    (np.array([1.6, 0.0]), "lie in"),
    (np.array([0.0, -1.01]), "lie in"),
  ],
)
def test_bad_action_raises_before_physics_moves(action, match):
  env = _env(random=0)
  env.reset()
  before = env.physics.get_state().copy()
  with pytest.raises(ValueError, match=match):
    env.step(action)
  np.testing.assert_array_equal(env.physics.get_state(), before)


def test_non_finite_physics_state_raises():
  env = _env(random=0)
  env.reset()
  env.physics.data.qvel[0] = np.inf
  with pytest.raises(control.PhysicsError):
    env.step(np.zeros(2))


@pytest.mark.parametrize(
  "kwargs, match",
  [
    ({"initial_state": [0, 0, 0]}, "shape"),
    ({"initial_state": [0, 0, 7.0, 0]}, "velocities"),
    ({"initial_state": [np.nan, 0, 0, 0]}, "finite"),
    ({"goal_faces": "on"}, "goal_faces"),
  ],
)
def test_bad_task_arguments(kwargs, match):
  with pytest.raises(ValueError, match=match):
    _env(**kwargs)


def test_unknown_names_list_the_known_ones():
  with pytest.raises(ValueError, match="two_link_arm"):
    tasks.load("three_link_arm", "stabilize")
  with pytest.raises(ValueError, match="stabilize"):
    tasks.load("two_link_arm", "swing")


def test_visualize_reward_colours_the_goal():
  env = tasks.load(
    "two_link_arm", "stabilize", task_kwargs={"initial_state": [0, 0, 0, 0]}, visualize_reward=True
  )
  env.reset()
  env.step(np.zeros(2))
  in_goal = env.physics.named.model.mat_rgba["goal"].copy()
  env.step(np.array([1.5, 1.0]))
  env.step(np.array([1.5, 1.0]))
  assert not np.array_equal(env.physics.named.model.mat_rgba["goal"], in_goal)


def test_opt_in_registration_with_dm_control_suite(monkeypatch):
  monkeypatch.setattr(suite, "_DOMAINS", dict(suite._DOMAINS))
  with pytest.raises(ValueError):
    suite.load("two_link_arm", "stabilize")
  tasks.register_with_dm_control_suite()
  tasks.register_with_dm_control_suite()  # Idempotent.
  env = suite.load("two_link_arm", "stabilize", task_kwargs={"random": 0})
  assert isinstance(env.task, two_link_arm.Stabilize)
  env.reset()
  assert env.step(np.zeros(2)).reward in (-1.0, 0.0)


def test_environment_kwargs_reach_the_environment():
  # As dm_control's suite passes them: flat observations, and n_sub_steps's own check.
  env = tasks.load("two_link_arm", "stabilize", environment_kwargs={"flat_observation": True})
  observation = env.reset().observation
  assert list(observation) == ["observations"] and observation["observations"].shape == (4,)
  with pytest.raises(ValueError, match="n_sub_steps"):
    tasks.load("two_link_arm", "stabilize", environment_kwargs={"n_sub_steps": 3})
