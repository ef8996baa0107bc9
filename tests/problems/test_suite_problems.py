"""Registered problems on dm_control's own tasks: partitions, refusals, transitions, scores."""

import warnings

from dm_control import mujoco as dm_mujoco
from dm_control import suite
from dm_control.rl import control
from dm_control.suite import base
import numpy as np
import pytest

from fqi_mujoco import problems
from fqi_mujoco.algorithm import builder, fuzzy_model, physics_partition, relabel
from fqi_mujoco.algorithm.physics_partition import Spacing
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import solving, suite_rewards
from fqi_mujoco.storage import saved_model
from fqi_mujoco.studies import evaluation, leaderboard
from support import reference


def _small(problem):
  return problem.with_overrides(sizes=[5 if i % 2 == 0 else 6 for i in range(len(problem.sizes))])


@pytest.mark.parametrize("key", sorted(problems.PROBLEMS), ids="/".join)
def test_every_registered_problem_builds_solves_and_evaluates(key, tmp_path):
  problem = leaderboard.quick_problem(problems.PROBLEMS[key])
  with warnings.catch_warnings():
    warnings.simplefilter("ignore", fuzzy_model.ClippedStatesWarning)  # 5 cores a dimension.
    solved = solving.solve(problem)
  assert solved.model.n_sets == 5 ** len(problem.sizes)
  path = saved_model.save_result(
    tmp_path / "m.npz",
    solved.result,
    solved.model,
    domain=problem.domain,
    task=problem.task,
    task_kwargs=dict(problem.task_kwargs),
    env=solved.env,
  )
  saved = saved_model.load(path)
  assert saved.action_repeat == problem.action_repeat
  assert saved.n_qpos == solved.env.physics.model.nq
  scored = evaluation.evaluate(saved, episodes=1, seed=0)
  for kind in ("interpolated", "greedy"):
    ((expected, _),) = reference.protocol_returns(saved, kind, [0])
    assert scored.scores[kind].returns == (expected,)


@pytest.mark.parametrize("repeat", [1, 2])
@pytest.mark.parametrize("key", sorted(problems.PROBLEMS), ids="/".join)
def test_sampled_transitions_equal_env_step(key, repeat):
  # State and reward, bit for bit, with batch rewards, for one and two control steps a
  # transition: the arm normalises (wraps, saturates) after every step, as env.step does.
  problem = _small(problems.PROBLEMS[key]).with_overrides(action_repeat=repeat)
  env = problem.environment()
  partition, acts = problem.partition(env), problem.actions(env)
  with warnings.catch_warnings():
    warnings.simplefilter("ignore", fuzzy_model.ClippedStatesWarning)
    model = builder.build_model(
      env,
      partition,
      acts,
      action_repeat=problem.action_repeat,
      rewards=problem.batch_rewards(env),
    )
  rows = np.random.default_rng(0).choice(
    model.n_transitions, min(400, model.n_transitions), replace=False
  )
  states, rewards = reference.transitions(
    problem.environment(), partition, acts, problem.action_repeat, rows=rows
  )
  np.testing.assert_array_equal(model.next_states[rows], states)
  np.testing.assert_array_equal(model.rewards.ravel()[rows], rewards)


def test_shared_physics_reuses_the_model_with_the_other_reward():
  balance = _small(problems.get("cartpole", "balance"))
  swingup = _small(problems.get("cartpole", "swingup"))
  first = solving.solve(balance)
  reused = solving.solve(swingup, model=first.model)
  fresh = solving.solve(swingup)
  np.testing.assert_array_equal(reused.model.rewards, fresh.model.rewards)
  np.testing.assert_array_equal(reused.model.next_states, fresh.model.next_states)
  # Balance and swingup differ only in their starts; a sparse task has another reward,
  # which relabelling computes as a fresh build would.
  sparse = suite.load("cartpole", "balance_sparse")
  rewards = suite_rewards.cartpole_sparse(sparse)
  relabelled = relabel.relabel_rewards(first.model, sparse, rewards=rewards)
  with warnings.catch_warnings():
    warnings.simplefilter("ignore", fuzzy_model.ClippedStatesWarning)
    built = builder.build_model(
      sparse, first.model.partition, first.model.actions, action_repeat=5, rewards=rewards
    )
  np.testing.assert_array_equal(relabelled.rewards, built.rewards)
  assert not np.array_equal(relabelled.rewards, first.model.rewards)


def test_partition_comes_from_the_physics():
  env = suite.load("cartpole", "swingup")
  dims = physics_partition.state_dimensions(env.physics.model)
  assert [d.name for d in dims] == ["slider", "hinge_1", "slider'", "hinge_1'"]
  slider, hinge = dims[0], dims[1]
  assert slider.bounds == (-1.8, 1.8) and slider.period is None  # A ranged joint.
  assert hinge.period == pytest.approx(2 * np.pi) and hinge.bounds is None  # Unlimited hinge.
  part = physics_partition.partition_from_physics(
    env.physics, sizes=(5, 6, 5, 7), velocity_bounds=(5.0, 15.0), spacing=Spacing.PACKED
  )
  cores = [d.cores for d in part.dimensions]
  assert cores[0][0] == -1.8 and cores[0][-1] == 1.8 and cores[0][2] == 0.0
  assert part.dimensions[1].cyclic and cores[1][0] == -np.pi and 0.0 in cores[1]
  assert cores[3][0] == -15.0 and cores[3][-1] == 15.0
  # Packed: the inner gaps are smaller than the outer ones.
  assert np.diff(cores[3])[3] < np.diff(cores[3])[0]


def test_unlimited_slide_needs_bounds_and_free_joints_are_refused():
  slide = dm_mujoco.Physics.from_xml_string(
    '<mujoco><worldbody><body name="b"><joint name="x" type="slide"/>'
    '<geom size=".1"/></body></worldbody></mujoco>'
  )
  with pytest.raises(ValidationError, match="'x' is a slide without a range"):
    physics_partition.partition_from_physics(slide, sizes=(3, 3), velocity_bounds=1.0)
  part = physics_partition.partition_from_physics(
    slide, sizes=(3, 3), velocity_bounds=1.0, position_bounds={"x": (-1.0, 1.0)}
  )
  assert part.shape == (3, 3)
  free = dm_mujoco.Physics.from_xml_string(
    '<mujoco><worldbody><body name="b"><freejoint name="f"/><geom size=".1"/></body>'
    "</worldbody></mujoco>"
  )
  with pytest.raises(ValidationError, match="free and ball joints"):
    physics_partition.state_dimensions(free.model)


class _Task(base.Task):
  def get_observation(self, physics):
    return {"qpos": physics.data.qpos.copy()}

  def get_reward(self, physics):
    return 0.0


def _env(xml):
  return control.Environment(dm_mujoco.Physics.from_xml_string(xml), _Task(), time_limit=1)


_FILTERED = """<mujoco><worldbody><body name="b"><joint name="x" type="slide" range="-1 1"/>
<geom size=".1"/></body></worldbody><actuator><general name="a" joint="x" dyntype="filter"
dynprm="0.1" ctrlrange="-1 1"/></actuator></mujoco>"""
_MOCAP = """<mujoco><worldbody><body name="target" mocap="true"><geom size=".1"/></body>
<body name="b"><joint name="x" type="slide" range="-1 1"/><geom size=".1"/></body></worldbody>
<actuator><motor name="a" joint="x" ctrlrange="-1 1"/></actuator></mujoco>"""


@pytest.mark.parametrize(
  "make, match",
  [
    (lambda: _env(_FILTERED), r"activation state \(na = 1, actuators \['a'\]\)"),
    (lambda: _env(_MOCAP), r"mocap bodies \['target'\]"),
    (lambda: suite.load("reacher", "easy"), "changes the model from one episode to the next"),
  ],
  ids=["activation", "mocap", "reacher"],
)
def test_state_outside_qpos_qvel_is_refused(make, match):
  env = make()
  sizes = [3] * (env.physics.model.nq + env.physics.model.nv)
  part = physics_partition.partition_from_physics(
    env.physics, sizes=sizes, velocity_bounds=1.0, position_bounds={}
  )
  with pytest.raises(ValidationError, match=match):
    builder.build_model(env, part, np.array([[-1.0] * env.action_spec().shape[0]]))


def test_a_model_is_built_from_the_episodes_dynamics_not_the_xml():
  # finger's episode set-up sets the hinge damping; a model built before any reset used
  # the XML's value. build_model resets first: a never-reset env gives the reset one's model.
  fresh = suite.load("finger", "spin", task_kwargs={"random": 0})
  xml_damping = float(fresh.physics.named.model.dof_damping["hinge"][0])
  reset = suite.load("finger", "spin", task_kwargs={"random": 0})
  reset.reset()
  assert float(reset.physics.named.model.dof_damping["hinge"][0]) != xml_damping
  sizes = [3] * (fresh.physics.model.nq + fresh.physics.model.nv)
  part = physics_partition.partition_from_physics(fresh.physics, sizes=sizes, velocity_bounds=5.0)
  acts = np.array([[0.0, 0.0], [1.0, -1.0]])
  with warnings.catch_warnings():
    warnings.simplefilter("ignore", fuzzy_model.ClippedStatesWarning)
    from_fresh = builder.build_model(fresh, part, acts)
    from_reset = builder.build_model(reset, part, acts)
  np.testing.assert_array_equal(from_fresh.next_states, from_reset.next_states)
  assert float(fresh.physics.named.model.dof_damping["hinge"][0]) != xml_damping


def test_clipped_next_states_are_reported_and_warned_about():
  env = suite.load("pendulum", "swingup")
  tight = physics_partition.partition_from_physics(env.physics, sizes=(8, 5), velocity_bounds=0.5)
  with pytest.warns(fuzzy_model.ClippedStatesWarning, match=r"hinge' \d+\.\d%"):
    model = builder.build_model(env, tight, np.array([[-1.0], [0.0], [1.0]]))
  assert model.clipped[0] == 0.0  # The angle is cyclic: nothing to clip.
  outside = np.abs(model.next_states[:, 1]) > 0.5
  assert model.clipped[1] == pytest.approx(outside.mean())


@pytest.mark.slow
def test_evaluation_protocol_is_seeded_and_at_the_suites_rate(tmp_path):
  # A model whose period is 4 of the suite's control steps, scored at the suite's own
  # rate: 1000 steps of 0.02 s, each with its own action, as the twin runs it.
  problem = leaderboard.quick_problem(problems.get("pendulum", "swingup"))
  solved = solving.solve(problem.with_overrides(action_repeat=4))
  path = saved_model.save_result(
    tmp_path / "p.npz",
    solved.result,
    solved.model,
    domain="pendulum",
    task="swingup",
    task_kwargs={},
    env=solved.env,
  )
  saved = saved_model.load(path)
  assert saved.action_repeat == 4 and saved.model_control_period == pytest.approx(0.08)
  first = evaluation.evaluate(saved, episodes=3, seed=4)
  again = evaluation.evaluate(saved_model.load(path), episodes=3, seed=4)
  assert first.as_dict() == again.as_dict()
  assert first.as_dict()["seeds"] == [4, 5, 6]
  for kind in ("interpolated", "greedy"):
    expected = reference.protocol_returns(saved, kind, [4, 5, 6])
    assert [steps for _, steps in expected] == [1000, 1000, 1000]
    assert first.scores[kind].returns == tuple(r for r, _ in expected)


def test_unknown_problem_lists_the_registered_ones():
  with pytest.raises(ValidationError, match="pendulum/swingup"):
    problems.get("pendulum", "spin")


def test_copied_dm_control_constants_are_dm_controls_own():
  # dm_control keeps these private; suite_rewards copies them. A change upstream fails here.
  from dm_control.suite import cartpole, pendulum

  assert suite_rewards.PENDULUM_COSINE_BOUND == pendulum._COSINE_BOUND
  assert suite_rewards.CARTPOLE_CART_RANGE == cartpole.Balance._CART_RANGE
  assert suite_rewards.CARTPOLE_ANGLE_COSINE_RANGE == cartpole.Balance._ANGLE_COSINE_RANGE
  env = suite.load("pendulum", "swingup", task_kwargs={"random": 3})
  env.reset()
  pole = env.physics.model.name2id("pole", "body")
  assert env.physics.data.xmat[pole, suite_rewards.XMAT_ZZ] == env.physics.pole_vertical()


def test_an_unregistered_suite_task_gets_its_batch_reward_by_the_suites_own_names():
  def ad_hoc(domain, task):
    return problems.ad_hoc(domain, task, sizes=(3, 3, 3, 3), velocity_bounds=1.0)

  assert ad_hoc("acrobot", "swingup_sparse").rewards is suite_rewards.acrobot_sparse
  assert ad_hoc("cartpole", "balance").rewards is suite_rewards.cartpole
  assert ad_hoc("cartpole", "swingup_sparse").rewards is suite_rewards.cartpole_sparse
  # The registered problems name theirs; Problem.settings (a result's key) leaves it out,
  # since it is get_reward for many transitions at once, bit for bit.
  assert problems.get("acrobot", "swingup").rewards is suite_rewards.acrobot
  assert "rewards" not in problems.get("acrobot", "swingup").settings()
