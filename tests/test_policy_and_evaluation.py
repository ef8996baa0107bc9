"""Policies from theta, closed-loop evaluation, and the saved-model format."""

import numpy as np
import pytest

from fqi_mujoco.algorithm import closed_loop as evaluation
from fqi_mujoco.algorithm import q_iteration
from fqi_mujoco.algorithm.policy import GreedyPolicy, InterpolatedPolicy
from fqi_mujoco.experiments import paper_setup
from fqi_mujoco.storage import saved_model
from support import reference
from support.problems import arm_env, paper_model, small_model


@pytest.fixture(scope="module")
def paper_theta():
  return q_iteration.serial_q_iteration(paper_model(), gamma=paper_setup.GAMMA, eps=1e-6).theta


def test_interpolated_policy_stabilises_the_arm_from_x0(paper_theta):
  model = paper_model()
  policy = InterpolatedPolicy(model.partition, paper_theta, model.actions)
  trajectory = evaluation.closed_loop(
    arm_env(), policy, np.array(paper_setup.X0), seconds=10, gamma=paper_setup.GAMMA
  )
  assert trajectory.time_to_goal_s is not None and trajectory.time_to_goal_s < 5
  assert trajectory.stays_in_goal
  assert trajectory.states.shape == (201, 4) and trajectory.actions.shape == (200, 2)
  np.testing.assert_allclose(trajectory.times[-1], 10.0)
  # The return counts exactly the -1s before the goal was reached for good.
  k = int(round(trajectory.time_to_goal_s / 0.05))
  np.testing.assert_array_equal(trajectory.rewards[k:], 0.0)
  np.testing.assert_allclose(
    trajectory.discounted_return,
    sum(paper_setup.GAMMA**n * r for n, r in enumerate(trajectory.rewards)),
  )


def test_interpolated_policy_is_the_papers_formula(paper_theta):
  model = paper_model()
  policy = InterpolatedPolicy(model.partition, paper_theta, model.actions)
  at_cores = policy(model.partition.cores[:50])
  np.testing.assert_array_equal(at_cores, model.actions[np.argmax(paper_theta[:50], 1)])
  rng = np.random.default_rng(0)
  x = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-6, 6), rng.uniform(-6, 6)])
  mu = reference.dense_memberships(model.partition, x)[0]
  expected = mu @ model.actions[np.argmax(paper_theta, 1)]
  np.testing.assert_allclose(policy(x), expected, rtol=0, atol=1e-12)


def test_greedy_policy_and_input_forms():
  model = small_model()
  theta = np.random.default_rng(2).normal(size=(model.n_sets, model.n_actions))
  greedy = GreedyPolicy(model.partition, theta, model.actions)
  states = model.next_states[:20]
  q = greedy.q_values(states)
  np.testing.assert_array_equal(greedy(states), model.actions[np.argmax(q, 1)])
  env = arm_env(random=0)
  time_step = env.reset()
  state = np.concatenate([time_step.observation["angles"], time_step.observation["velocities"]])
  np.testing.assert_array_equal(greedy(time_step), greedy(state))
  np.testing.assert_array_equal(greedy(time_step.observation), greedy(state))
  with pytest.raises(ValueError, match="theta"):
    GreedyPolicy(model.partition, theta[:, :3], model.actions)


def test_evaluation_bad_arguments():
  model = small_model()
  policy = InterpolatedPolicy(model.partition, np.zeros((model.n_sets, 9)), model.actions)
  with pytest.raises(ValueError, match="initial_state"):
    evaluation.closed_loop(arm_env(), policy, np.zeros(3), seconds=1, gamma=0.9)
  with pytest.raises(ValueError, match="seconds"):
    evaluation.closed_loop(arm_env(), policy, np.zeros(4), seconds=0.07, gamma=0.9)
  with pytest.raises(ValueError, match="time limit"):
    evaluation.closed_loop(arm_env(time_limit=1), policy, np.zeros(4), seconds=2, gamma=0.9)


def _save(path, model, theta, env):
  return saved_model.save(
    path,
    theta=theta,
    partition=model.partition,
    actions=model.actions,
    gamma=0.98,
    eps=1e-6,
    iterations=12,
    converged=True,
    algorithm="serial",
    domain="two_link_arm",
    task="stabilize",
    task_kwargs={"goal_faces": "inside"},
    env=env,
  )


def test_save_load_round_trip(tmp_path):
  model, env = small_model(), arm_env()
  theta = np.random.default_rng(3).normal(size=(model.n_sets, model.n_actions))
  loaded = saved_model.load(_save(tmp_path / "m.npz", model, theta, env))
  np.testing.assert_array_equal(loaded.theta, theta)
  np.testing.assert_array_equal(loaded.partition.cores, model.partition.cores)
  np.testing.assert_array_equal(loaded.actions, model.actions)
  assert [d.period for d in loaded.partition.dimensions] == [
    d.period for d in model.partition.dimensions
  ]
  assert (loaded.gamma, loaded.eps, loaded.iterations, loaded.converged) == (0.98, 1e-6, 12, True)
  assert loaded.task_kwargs == {"goal_faces": "inside"}
  loaded.check_matches(env)
  states = model.next_states[:30]
  np.testing.assert_array_equal(
    loaded.policy()(states), InterpolatedPolicy(model.partition, theta, model.actions)(states)
  )
  assert not list(tmp_path.glob("*.tmp"))  # Written atomically, nothing left behind.


def test_load_refuses_truncated_mismatched_and_foreign_files(tmp_path):
  model, env = small_model(), arm_env()
  path = _save(tmp_path / "m.npz", model, np.zeros((model.n_sets, 9)), env)
  truncated = tmp_path / "truncated.npz"
  truncated.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
  with pytest.raises(ValueError, match="truncated"):
    saved_model.load(truncated)
  foreign = tmp_path / "foreign.npz"
  np.savez(foreign, theta=np.zeros(3))
  with pytest.raises(ValueError, match="missing"):
    saved_model.load(foreign)
  heavier = arm_env()
  heavier.physics.model.body_mass[2] *= 1.01
  with pytest.raises(ValueError, match="fingerprint"):
    saved_model.load(path).check_matches(heavier)
  with pytest.raises(ValueError, match=".npz"):
    _save(tmp_path / "m.txt", model, np.zeros((model.n_sets, 9)), env)
