"""Policies from theta and closed-loop roll-outs."""

import numpy as np
import pytest

from fqi_mujoco.algorithm import closed_loop, q_iteration
from fqi_mujoco.algorithm.policy import GreedyPolicy, InterpolatedPolicy
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import paper_setup
from support import reference
from support.problems import arm_env, paper_model, small_model


@pytest.fixture(scope="module")
def paper_theta():
  return q_iteration.serial_q_iteration(paper_model(), gamma=paper_setup.GAMMA, eps=1e-6).theta


def test_interpolated_policy_stabilises_the_arm_from_x0(paper_theta):
  model = paper_model()
  policy = InterpolatedPolicy(model.partition, paper_theta, model.actions)
  trajectory = closed_loop.closed_loop(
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
  rng = np.random.default_rng(4)
  states = np.concatenate(
    [
      model.next_states[:20],
      np.stack(
        [
          rng.uniform(-4, 4, 30),
          rng.uniform(-4, 4, 30),
          rng.uniform(-7, 7, 30),
          rng.uniform(-7, 7, 30),
        ],
        -1,
      ),
    ]
  )
  # Against eq. (15) written out densely: Q(x, u_j) = sum_i mu_i(x) theta[i, j].
  q = reference.dense_memberships(model.partition, states) @ theta
  np.testing.assert_allclose(greedy.q_values(states), q, rtol=0, atol=1e-12)
  np.testing.assert_array_equal(greedy(states), model.actions[np.argmax(q, 1)])
  # An observation is not the state: refused with a pointer to bound_to(env), which reads
  # (qpos, qvel) from the physics instead.
  env = arm_env(random=0)
  time_step = env.reset()
  for observed in (time_step, time_step.observation):
    with pytest.raises(ValidationError, match="bound_to"):
      greedy(observed)
  bound = greedy.bound_to(env)
  np.testing.assert_array_equal(bound(time_step), greedy(env.physics.state()))
  with pytest.raises(ValueError, match="theta"):
    GreedyPolicy(model.partition, theta[:, :3], model.actions)


def test_a_trajectory_too_large_for_memory_is_refused_up_front():
  model = small_model()
  policy = InterpolatedPolicy(model.partition, np.zeros((model.n_sets, 9)), model.actions)
  seconds = 1e12  # 2e13 control steps: hundreds of terabytes of trajectory.
  with pytest.raises(ValidationError, match="trajectory of .* needs about"):
    closed_loop.closed_loop(
      arm_env(time_limit=seconds), policy, np.zeros(4), seconds=seconds, gamma=0.9
    )


def test_evaluation_bad_arguments():
  model = small_model()
  policy = InterpolatedPolicy(model.partition, np.zeros((model.n_sets, 9)), model.actions)
  with pytest.raises(ValueError, match="initial_state"):
    closed_loop.closed_loop(arm_env(), policy, np.zeros(3), seconds=1, gamma=0.9)
  with pytest.raises(ValueError, match="seconds"):
    closed_loop.closed_loop(arm_env(), policy, np.zeros(4), seconds=0.07, gamma=0.9)
  with pytest.raises(ValueError, match="time limit"):
    closed_loop.closed_loop(arm_env(time_limit=1), policy, np.zeros(4), seconds=2, gamma=0.9)


def test_trajectory_head_keeps_the_first_seconds_whole():
  model = small_model()
  policy = InterpolatedPolicy(model.partition, np.zeros((model.n_sets, 9)), model.actions)
  env = arm_env(time_limit=2.0)
  full = closed_loop.closed_loop(env, policy, np.zeros(4), seconds=2.0, gamma=0.98)
  head = full.head(0.5)
  assert len(head.actions) == 10 and head.times[-1] == pytest.approx(0.5)
  np.testing.assert_array_equal(head.states, full.states[:11])
  np.testing.assert_array_equal(head.rewards, full.rewards[:10])
  np.testing.assert_array_equal(head.in_goal, full.in_goal[:11])
  assert full.head(99.0).times[-1] == full.times[-1]  # Longer than the trajectory: all of it.
  assert len(full.head(0.0).actions) == 1  # At least one step, so a video has two frames.
