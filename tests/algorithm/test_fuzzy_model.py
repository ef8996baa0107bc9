"""The model builder: batched MuJoCo transitions equal the environment's own steps."""

from dm_control import mujoco, suite
from dm_control.rl import control
from dm_control.suite import base
import numpy as np
import pytest

from fqi_mujoco.algorithm import actions, builder
from fqi_mujoco.algorithm.batch_task import BatchTask
from fqi_mujoco.algorithm.partition import ProductPartition, TriangularPartition
from fqi_mujoco.problems import paper_setup
from support import reference
from support.problems import arm_env, paper_model, small_partition

_DIVERGING_SLIDER = """
<mujoco model="diverging_slider">
  <option timestep="0.01"/>
  <worldbody>
    <body name="cart">
      <joint name="slide" type="slide" axis="1 0 0"/>
      <geom name="cart" type="box" size="0.1 0.1 0.1" mass="1e-6"/>
    </body>
  </worldbody>
  <actuator><motor name="push" joint="slide" gear="1e12" ctrlrange="-1 1"/></actuator>
</mujoco>
"""


class _PlainTask(base.Task):
  def get_observation(self, physics):
    return {"position": physics.data.qpos.copy(), "velocity": physics.data.qvel.copy()}

  def get_reward(self, physics):
    return -float(physics.data.qpos[0] ** 2)


def _compare_to_reference(env, partition, acts):
  model = builder.build_model(env, partition, acts, chunk_size=97)
  next_states, rewards = reference.transitions(env, partition, acts)
  np.testing.assert_array_equal(model.next_states, next_states)
  np.testing.assert_array_equal(model.rewards, rewards)
  dense = reference.dense_memberships(partition, next_states)
  sparse = np.zeros_like(dense)
  rows = np.repeat(np.arange(model.n_transitions), np.diff(model.indptr))
  np.add.at(sparse, (rows, model.indices), model.degrees)
  np.testing.assert_allclose(sparse, dense, rtol=0, atol=1e-14)
  assert np.all(np.diff(model.indptr) <= 2**partition.ndim)
  return model


@pytest.mark.slow  # Among the slowest of the fast loop's: the whole suite runs it.
def test_arm_model_equals_environment_steps():
  env = arm_env()
  model = _compare_to_reference(env, small_partition(), actions.bound_levels(env.action_spec()))
  assert model.n_substeps == 5


def test_generic_suite_task_without_batch_interface():
  # dm_control's own pendulum: rewards come from its get_reward, state from (qpos, qvel).
  env = suite.load("pendulum", "swingup")
  assert not isinstance(env.task, BatchTask)
  partition = ProductPartition(
    [
      TriangularPartition(np.linspace(-np.pi, np.pi, 5, False), 2 * np.pi, "angle"),
      TriangularPartition([-8.0, 0.0, 8.0], None, "velocity"),
    ]
  )
  _compare_to_reference(env, partition, np.array([[-1.0], [0.0], [1.0]]))


def test_paper_model_shape_and_the_nine_goal_pairs():
  model = paper_model()
  assert model.rewards.shape == (7056, 9) and model.next_states.shape == (63504, 4)
  # Zero torque keeps a zero-velocity core with angles in {-5, 0, 5} deg exactly in place:
  # with faces inside, these are the 9 pairs that earn 0.
  assert (model.rewards == 0).sum() == 9
  zero = np.flatnonzero(np.all(model.actions == 0, axis=1))[0]
  for i in np.flatnonzero((model.rewards == 0).any(axis=1)):
    np.testing.assert_array_equal(model.next_states[i * 9 + zero], model.partition.cores[i])


def test_strict_goal_faces_leave_one_goal_pair():
  env = arm_env(goal_faces="outside")
  partition = paper_setup.arm_partition((-180, -5, 0, 5), (-360, 0, 360))
  model = builder.build_model(env, partition, actions.bound_levels(env.action_spec()))
  assert (model.rewards == 0).sum() == 1
  inside = builder.build_model(arm_env(), partition, actions.bound_levels(env.action_spec()))
  assert (inside.rewards == 0).sum() == 9


def test_diverging_transition_names_core_and_action():
  env = control.Environment(
    mujoco.Physics.from_xml_string(_DIVERGING_SLIDER), _PlainTask(), control_timestep=0.05
  )
  partition = ProductPartition(
    [TriangularPartition([-1.0, 1.0], None, "x"), TriangularPartition([-1.0, 1.0], None, "v")]
  )
  with pytest.raises(ValueError, match=r"core 0 .* action 0"):
    builder.build_model(env, partition, np.array([[1.0], [-1.0]]))


@pytest.mark.parametrize(
  "acts, match",
  [
    (np.zeros((2, 3)), "shape"),
    (np.array([[2.0, 0.0]]), "bounds"),
    (np.array([[0.0, 0.0], [0.0, 0.0]]), "distinct"),
    (np.array([[np.nan, 0.0]]), "finite"),
  ],
)
def test_bad_actions(acts, match):
  with pytest.raises(ValueError, match=match):
    builder.build_model(arm_env(), small_partition(), acts)


def test_partition_must_cover_the_state():
  partition = ProductPartition([TriangularPartition([0.0, 1.0])])
  with pytest.raises(ValueError, match="4 state dimensions"):
    builder.build_model(arm_env(), partition, np.zeros((1, 2)))


def test_action_grid_is_the_papers_nine():
  acts = actions.bound_levels(arm_env().action_spec())
  assert acts.shape == (9, 2)
  assert {tuple(a) for a in acts} == {
    (t1, t2) for t1 in (-1.5, 0.0, 1.5) for t2 in (-1.0, 0.0, 1.0)
  }
