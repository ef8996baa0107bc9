"""Robustness: each perturbation does what it says, zero is no perturbation, seeds repeat,
the controller's model stays nominal, and the command writes its scores."""

import json

import mujoco
import numpy as np
import pytest

from fqi_mujoco import controllers, problems, tasks
from fqi_mujoco.algorithm import closed_loop, state
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import model_parameters
from fqi_mujoco.problems.protocol import Run
from fqi_mujoco.runner import cells
from fqi_mujoco.storage.results_dir import check_listed_files
from fqi_mujoco.studies.robustness import criteria as robustness_criteria
from fqi_mujoco.studies.robustness import perturbations
from fqi_mujoco.studies.robustness import study as robustness
from fqi_mujoco.studies.robustness.criteria import Perturbation, run_one
from fqi_mujoco.tasks import two_link_arm
from support.cli import decode_mp4, require_gl, run

_ARM = problems.get("two_link_arm", "stabilize")
_PENDULUM = problems.get("pendulum", "swingup")
_CARTPOLE = problems.get("cartpole", "balance")


class _Applied(perturbations.Wrapper):
  """Records the action that reaches the plant (the innermost step)."""

  def __init__(self, env):
    super().__init__(env)
    self.applied = []

  def step(self, action):
    self.applied.append(np.array(action, dtype=float))
    return self._env.step(action)


def _arm_env():
  env = tasks.load("two_link_arm", "stabilize", task_kwargs={"time_limit": 10.0})
  env.reset()
  return env


def test_measurement_noise_has_its_sigma_on_the_velocities_only():
  env = perturbations.MeasurementNoise(perturbations.Measured(_arm_env()), sigma=0.3, seed=[1, 2])
  true = state.physics_state(env.physics)
  seen = np.array([env.observed_state() for _ in range(20_000)])
  np.testing.assert_array_equal(seen[:, :2], np.broadcast_to(true[:2], (20_000, 2)))
  noise = seen[:, 2:] - true[2:]
  np.testing.assert_allclose(noise.mean(axis=0), 0.0, atol=0.3 * 4 / np.sqrt(20_000))
  np.testing.assert_allclose(noise.std(axis=0), 0.3, rtol=0.03)
  assert abs(np.corrcoef(noise.T)[0, 1]) < 0.05  # Independent per velocity.


def test_low_pass_filter_is_the_first_order_recursion():
  env = _arm_env()
  filtered = perturbations.LowPass(perturbations.Measured(env), alpha=0.3)
  rng = np.random.default_rng(0)
  expected = None
  for _ in range(30):
    seen = filtered.observed_state()
    velocity = state.physics_state(env.physics)[2:]
    expected = velocity if expected is None else 0.3 * velocity + 0.7 * expected
    np.testing.assert_allclose(seen[2:], expected, rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(seen[:2], state.physics_state(env.physics)[:2])
    filtered.step(rng.uniform(-1.0, 1.0, 2))
  filtered.reset()
  assert filtered._filtered is None  # A new episode starts the filter afresh.


def test_torque_response_is_the_recursion_then_clipped():
  inner = _Applied(_arm_env())
  env = perturbations.TorqueResponse(inner, k=1.6)
  spec = env.action_spec()
  desired = np.array([[0.5, -0.5], [1.0, -1.0], [-0.5, 0.2], [1.5, 1.5], [0.0, 0.0]])
  previous = np.zeros(2)
  for u in desired:
    env.step(u)
    previous = np.clip(previous + 1.6 * (u - previous), spec.minimum, spec.maximum)
    np.testing.assert_array_equal(inner.applied[-1], previous)
  np.testing.assert_allclose(inner.applied[0], [0.8, -0.8], rtol=1e-15)  # Overshoot.
  assert inner.applied[1][1] == -1.0  # The elbow's -1.12 clipped to its range.


def test_torque_noise_has_its_sigma_and_is_clipped_to_the_range():
  inner = _Applied(_arm_env())
  spec = inner.action_spec()
  env = perturbations.TorqueNoise(inner, sigma=0.1, seed=3)
  for _ in range(4000):
    env.step(np.zeros(2))
  noise = np.array(inner.applied)
  np.testing.assert_allclose(noise.std(axis=0), 0.1, rtol=0.05)
  loud = perturbations.TorqueNoise(_Applied(_arm_env()), sigma=5.0, seed=3)
  for _ in range(200):
    loud.step(np.zeros(2))
  applied = np.array(loud._env.applied)
  assert applied.max() == spec.maximum.max() and applied.min() == spec.minimum.min()


def test_delay_shows_the_state_a_known_number_of_physics_steps_old():
  # An independent twin: the arm's model stepped one physics step at a time by hand, its
  # angles wrapped at each control step as the task does; the delayed reading must be the
  # twin's state 7 physics steps back (1 control period and 2 physics steps).
  env = _arm_env()
  delayed = perturbations.Delay(perturbations.Measured(env), physics_steps=7)
  model = mujoco.MjModel.from_xml_string(two_link_arm.get_model_and_assets()[0])
  data = mujoco.MjData(model)
  x0 = np.array([0.3, -1.0, 0.5, 0.0])
  state.set_physics_state(env.physics, x0)
  state.set_state(model, data, x0)
  mujoco.mj_forward(model, data)
  twin = [x0]
  rng = np.random.default_rng(1)
  for _ in range(12):
    seen = delayed.observed_state()
    np.testing.assert_array_equal(seen, twin[max(0, len(twin) - 1 - 7)])
    u = rng.uniform(-1.0, 1.0, 2)
    delayed.step(u)
    data.ctrl[:] = u
    for j in range(5):
      mujoco.mj_step(model, data)
      x = state.get_state(model, data)
      if j == 4:  # The task normalises at the control step; the sensor reads it so.
        x = two_link_arm.normalize_states(x[None])[0]
        state.set_state(model, data, x)
      twin.append(two_link_arm.normalize_states(x[None])[0])
    np.testing.assert_array_equal(state.physics_state(env.physics), twin[-1])


@pytest.mark.parametrize(
  "parameter, edit",
  [
    ("upper_arm.mass", [('mass="1.25"', 'mass="1.625"')]),
    ("forearm.inertia",
     [('diaginertia="0.001 0.043 0.043"', 'diaginertia="0.0013 0.0559 0.0559"')]),
    ("upper_arm.damping", [('damping="0.08"', 'damping="0.104"')]),
    (
      "upper_arm.length",
      [
        ('<inertial pos="0.2 0 0" mass="1.25"', '<inertial pos="0.26 0 0" mass="1.25"'),
        ('fromto="0 0 0 0.4 0 0" size="0.025"', 'fromto="0 0 0 0.52 0 0" size="0.025"'),
        ('<site name="elbow" pos="0.4 0 0"', '<site name="elbow" pos="0.52 0 0"'),
        ('<body name="forearm" pos="0.4 0 0">', '<body name="forearm" pos="0.52 0 0">'),
      ],
    ),
  ],
)  # fmt: skip
def test_a_scaled_parameter_is_the_model_compiled_with_it(parameter, edit):
  # 1.3 times the parameter, then mj_setConst, against MuJoCo compiling the edited MJCF.
  xml = two_link_arm.get_model_and_assets()[0]
  for old, new in edit:
    assert xml.count(old) == 1, old
    xml = xml.replace(old, new)
  compiled = mujoco.MjModel.from_xml_string(xml)
  env = _arm_env()
  chosen = model_parameters.scaled(env.physics, parameter, 1.3)
  model = state.raw_model(env.physics.model)
  fields = [f.strip().split("[")[0].split(" ")[-1] for f in chosen.fields.split(",")]
  fields = [f for f in fields if hasattr(model, f)]
  derived = ["body_subtreemass", "body_invweight0", "dof_invweight0", "actuator_acc0", "dof_M0"]
  for field in {*fields, *derived, "body_mass", "body_inertia", "body_pos", "body_ipos"}:
    np.testing.assert_allclose(
      getattr(model, field), getattr(compiled, field), rtol=1e-12, atol=1e-15, err_msg=field
    )


def test_suite_parameters_are_each_bodys_mass_and_each_damped_joint():
  names = [p.name for p in model_parameters.parameters_of(_CARTPOLE.environment().physics.model)]
  assert names == ["cart.mass", "pole_1.mass", "slider.damping", "hinge_1.damping"]
  env = _CARTPOLE.environment()
  before = state.raw_model(env.physics.model).body_inertia.copy()
  model_parameters.scaled(env.physics, "pole_1.mass", 0.5)
  model = state.raw_model(env.physics.model)
  np.testing.assert_array_equal(model.body_inertia[2], before[2] * 0.5)
  np.testing.assert_array_equal(model.body_inertia[1], before[1])
  with pytest.raises(ValidationError, match="unknown model parameter 'pole.mass'"):
    model_parameters.scaled(env.physics, "pole.mass", 1.1)
  with pytest.raises(ValidationError, match="factor must be positive"):
    model_parameters.scaled(env.physics, "cart.mass", 0.0)


def _prepared(name, problem):
  controller = controllers.entry(name).make(problem)
  controller.prepare(problem.environment())
  return controller


def _run(random, x0):
  return Run(0, random, None if x0 is None else tuple(x0))


def _unperturbed(controller, problem, random, x0):
  """The run with no wrapper at all: the controller reads the plant directly."""
  plant = Perturbation("nominal", 1.0).plant(problem, _run(random, x0))
  controller.reset()
  time_step = plant.reset()
  steps, gamma = None, 1.0
  if x0 is not None:
    state.set_physics_state(plant.physics, plant.task.normalize_states(x0[None])[0])
    steps, gamma, time_step = 200, 0.98, None
  act = lambda _: controller(state.physics_state(plant.physics))  # noqa: E731
  return closed_loop.run_steps(plant, act, time_step=time_step, steps=steps, gamma=gamma)


@pytest.mark.parametrize("problem", [_ARM, _CARTPOLE], ids=lambda p: p.name)
def test_a_perturbation_of_zero_is_bit_identical_to_none(problem):
  controller = _prepared("lqr", problem)
  x0 = np.array([0.4, -0.3, 0.0, 0.0]) if problem is _ARM else None
  reference = _unperturbed(controller, problem, 7, x0)
  zero = [
    Perturbation("delay", 0.0),
    Perturbation("measurement_noise", 0.0),
    Perturbation("torque_noise", 0.0),
    Perturbation("torque_response", 1.0),
  ]
  names = [p.name for p in model_parameters.parameters_of(problem.environment().physics.model)]
  zero += [Perturbation("model", 1.0, name) for name in names]
  for p in zero:
    trajectory, _ = run_one(controller, problem, p, _run(7, x0), noise_seed=(7, 1, 0))
    np.testing.assert_array_equal(trajectory.states, reference.states, err_msg=str(p))
    np.testing.assert_array_equal(trajectory.actions, reference.actions, err_msg=str(p))
    np.testing.assert_array_equal(trajectory.rewards, reference.rewards, err_msg=str(p))


def test_the_same_seed_gives_the_same_run_and_another_seed_another():
  controller = _prepared("lqr", _ARM)
  x0 = np.array([0.4, -0.3, 0.0, 0.0])
  for p in (Perturbation("measurement_noise", 0.2), Perturbation("torque_noise", 0.05)):
    runs = [
      run_one(controller, _ARM, p, _run(3, x0), noise_seed=s)[0]
      for s in ((3, 2, 4), (3, 2, 4), (3, 2, 5))
    ]
    np.testing.assert_array_equal(runs[0].states, runs[1].states)
    assert not np.array_equal(runs[0].states, runs[2].states)


@pytest.mark.slow  # Among the slowest of the fast loop's: the whole suite runs it.
def test_a_perturbed_plant_never_reaches_the_controllers_model():
  lqr, mpc = _prepared("lqr", _ARM), _prepared("mpc", _ARM)
  gain = lqr.controller._gain.copy()
  planned = mpc.controller._planner.rollouts.model
  nominal_mass = planned.body_mass.copy()
  x0 = np.array([0.4, -0.3, 0.0, 0.0])
  for controller in (lqr, mpc):
    _, plant = run_one(
      controller, _ARM, Perturbation("model", 1.5, "upper_arm.mass"), _run(0, x0),
      noise_seed=(0, 1, 20),
    )  # fmt: skip
    assert state.raw_model(plant.physics.model).body_mass[1] == 1.25 * 1.5
  np.testing.assert_array_equal(lqr.controller._gain, gain)
  np.testing.assert_array_equal(planned.body_mass, nominal_mass)
  assert _ARM.environment().physics.model.body_mass[1] == 1.25


def test_success_rules_read_the_registered_joints():
  env = _PENDULUM.environment(random=0)
  env.reset()
  rule = _PENDULUM.success
  states = []
  for angle in np.linspace(-np.pi, np.pi, 41):
    state.set_physics_state(env.physics, np.array([angle, 0.0]))
    states.append(state.physics_state(env.physics))
    inside = env.physics.pole_vertical() >= np.cos(np.deg2rad(30))
    assert rule.mask(np.array(states[-1:]), env)[0] == inside
  cartpole = _CARTPOLE.environment()
  rule = _CARTPOLE.success
  x = np.array([[0.0, 0.2, 0, 0], [0.0, 0.21, 0, 0], [1.79, 0.0, 0, 0], [1.81, 0.0, 0, 0]])
  assert rule.mask(x, cartpole).tolist() == [True, False, True, False]  # 12 deg, 1.8 m rails.


@pytest.mark.slow
def test_the_command_writes_scores_runs_and_plots(tmp_path):
  payload = robustness.run(
    tmp_path / "r",
    controllers=["lqr", "support.user_entry:make"],
    problems=[_ARM],
    criteria=["torque_response", "delay"],
    steps=3,
    starts=5,
    videos=False,
  )
  runs = payload["runs"]
  # Nominal 5 starts, then 3 values x 5 starts per criterion, per controller.
  assert len(runs) == 2 * (5 + 2 * 3 * 5)
  keys = {"controller", "problem", "criterion", "parameter", "value", "start", "seed",
          "success", "return", "clipped_steps", "control_steps"}  # fmt: skip
  assert all(set(r) == keys for r in runs)
  lqr = [r for r in runs if r["controller"] == "lqr" and r["criterion"] == "delay"]
  assert sorted({r["value"] for r in lqr}) == [0.0, 10.0, 20.0]
  assert {r["seed"] for r in lqr} == {100, 101, 102, 103, 104}
  (score,) = [s for s in payload["scores"] if s["controller"] == "lqr"]
  expected = 100 * np.mean([r["success"] for r in lqr])
  assert score["delay"] == pytest.approx(expected)
  assert score["overall"] == pytest.approx((score["delay"] + score["torque_response"]) / 2)
  nominal = [r["success"] for r in runs if r["controller"] == "lqr" and r["criterion"] == "nominal"]
  assert score["nominal_success"] == 100 * np.mean(nominal)
  # The same scores with rliable's intervals over the starts: the points are the scores.
  (interval,) = [s for s in payload["intervals"] if s["controller"] == "lqr"]
  for name in ("delay", "torque_response", "overall"):
    point, low, high = interval[name]
    assert point == pytest.approx(score[name]) and low <= point <= high
  assert (tmp_path / "r" / "robustness-two_link_arm-stabilize.png").stat().st_size > 0
  assert "| lqr |" in (tmp_path / "r" / "robustness.md").read_text()
  assert (
    json.loads((tmp_path / "r" / "robustness.json").read_text())["controller_model"] == "nominal"
  )
  assert check_listed_files(tmp_path / "r", manifest="robustness.json") == []


@pytest.mark.slow
def test_local_and_ray_cells_agree(tmp_path):
  common = dict(controllers=["lqr"], problems=[_ARM], criteria=["torque_noise"], steps=3, starts=5)
  local = robustness.run(tmp_path / "local", videos=False, **common)
  remote = robustness.run(
    tmp_path / "ray", videos=False, runner=cells.Runner(engine="ray"), **common
  )
  assert cells.without_timings(local["runs"]) == cells.without_timings(remote["runs"])
  assert local["scores"] == remote["scores"]


@pytest.mark.parametrize(
  "kwargs, match",
  [
    ({"steps": 4}, "steps must be an odd integer >= 3"),
    ({"starts": 4}, "starts must be an integer from 5 to 31"),
    ({"criteria": ["delay", "wind"]}, "criteria must be among model, measurement_noise"),
    ({"criteria": ["delay", "delay"]}, "criteria must be listed once each"),
    ({"controllers": ["nope"]}, "must be one of"),
  ],
)
def test_bad_input_is_refused_before_any_work(tmp_path, kwargs, match):
  arguments = {"controllers": ["lqr"], "problems": [_ARM], "videos": False, **kwargs}
  with pytest.raises(ValidationError, match=match):
    robustness.run(tmp_path / "r", **arguments)
  assert not (tmp_path / "r").exists()


def test_a_values_runs_are_the_same_in_a_coarser_grid(tmp_path):
  def runs(steps):
    cell = robustness.RobustnessCell(
      controllers.entry("lqr"), _ARM, "torque_noise", steps, 5, 100, str(tmp_path)
    )
    return {(round(r["value"], 9), r["start"]): r for r in cell.run()["runs"]}

  coarse, fine = runs(3), runs(5)
  assert set(coarse) < set(fine)
  assert all(coarse[k] == fine[k] for k in coarse)
  assert len({fine[(v, 0)]["return"] for v in (0.05, 0.1, 0.15, 0.2)}) == 4


@pytest.mark.slow
def test_the_command_line_films_each_controllers_best_and_worst_perturbed_run(tmp_path):
  require_gl()
  out = tmp_path / "r"
  result = run(
    "robustness", "--out", str(out), "--controllers", "lqr", "--problems",
    "two_link_arm/stabilize", "--criteria", "torque_response", "--steps", "3", "--quiet",
  )  # fmt: skip
  assert "| lqr | 100.0 |" in result.stdout  # The table: nominal success first.
  payload = json.loads((out / "robustness.json").read_text())
  best, worst = payload["extremes"]["lqr"]["best"], payload["extremes"]["lqr"]["worst"]
  assert best["return"] >= worst["return"] and best["criterion"] == "torque_response"
  for which in ("best", "worst"):
    frames, fps = decode_mp4(out / "videos" / f"lqr--{which}.mp4")
    assert fps == 20 and len(frames) == 201 and frames.std() > 0  # 10 s at 20 fps, x0 too.
  assert check_listed_files(out, manifest="robustness.json") == []


def test_each_criterions_values_hold_its_unperturbed_value_exactly():
  unperturbed = {"model": 1.0, "measurement_noise": 0.0, "torque_noise": 0.0,
                 "torque_response": 1.0, "delay": 0.0}  # fmt: skip
  for criterion, nominal in unperturbed.items():
    for steps in (3, 5, 21):
      grid = robustness_criteria.values(criterion, steps)
      assert len(grid) == steps and nominal in grid, (criterion, steps)
  assert robustness_criteria.values("torque_noise", 5)[3] == 0.15  # Not 0.15000000000000002.
  assert robustness_criteria.values("delay", 21) == [float(d) for d in range(21)]
