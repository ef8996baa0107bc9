"""The MJCF arm is eq. (10): inertia, bias forces and one control period against the ODE."""

import itertools

import mujoco
from mujoco import rollout
import numpy as np
import pytest

from fqi_mujoco import models
from fqi_mujoco.tasks import two_link_arm_ode
from support.ode import integrate_arm_ode

_TS = 0.05  # s
_CORNER_TORQUES = np.array(list(itertools.product((-1.5, 0.0, 1.5), (-1.0, 0.0, 1.0))))


def _model(timestep: float | None = None) -> mujoco.MjModel:
  model = mujoco.MjModel.from_xml_string(models.read("two_link_arm.xml"))
  if timestep is not None:
    model.opt.timestep = timestep
  return model


def _random_states(n: int, seed: int) -> np.ndarray:
  rng = np.random.default_rng(seed)
  return np.concatenate(
    [rng.uniform(-np.pi, np.pi, (n, 2)), rng.uniform(-2 * np.pi, 2 * np.pi, (n, 2))], 1
  )


def _one_period(model: mujoco.MjModel, states: np.ndarray, torques: np.ndarray) -> np.ndarray:
  """Raw MuJoCo (no wrap, no saturation) over Ts from each state under each torque."""
  nstep = int(round(_TS / model.opt.timestep))
  data = mujoco.MjData(model)
  spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
  initial = np.zeros((len(states), mujoco.mj_stateSize(model, spec)))
  initial[:, 1:3], initial[:, 3:5] = states[:, :2], states[:, 2:]  # [time, qpos, qvel, ...]
  control = np.repeat(torques[:, None, :], nstep, axis=1)
  out, _ = rollout.rollout(model, data, initial, control, nstep=nstep)
  return out[:, -1, 1:5]


@pytest.fixture(scope="module")
def transitions():
  """1000 random states x 9 corner torques, and the ODE's exact next states."""
  states = np.repeat(_random_states(1000, seed=0), len(_CORNER_TORQUES), axis=0)
  torques = np.tile(_CORNER_TORQUES, (1000, 1))
  return states, torques, integrate_arm_ode(states, torques, _TS)


def test_default_timestep_divides_control_period():
  model = _model()
  assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
  assert abs(_TS / model.opt.timestep - round(_TS / model.opt.timestep)) < 1e-12


def test_one_period_matches_ode(transitions):
  states, torques, exact = transitions
  error = np.abs(_one_period(_model(), states, torques) - exact).max()
  assert error <= 1e-5, error


def test_refined_timestep_matches_ode_to_integration_error(transitions):
  # A modelling difference (inertia, damping) would not shrink with the step.
  states, torques, exact = transitions
  error = np.abs(_one_period(_model(timestep=1e-3), states, torques) - exact).max()
  assert error <= 1e-8, error


def test_disabled_constraint_stage_changes_nothing(transitions):
  states, torques, _ = transitions
  with_constraints = _model()
  with_constraints.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
  np.testing.assert_array_equal(
    _one_period(with_constraints, states, torques), _one_period(_model(), states, torques)
  )


def test_mass_matrix_and_bias_forces_are_eqs_11_and_12():
  model = _model()
  data = mujoco.MjData(model)
  full = np.zeros((2, 2))
  for state in _random_states(200, seed=1):
    data.qpos[:], data.qvel[:] = state[:2], state[2:]
    mujoco.mj_forward(model, data)
    mujoco.mj_fullM(model, data, full)
    np.testing.assert_allclose(full, two_link_arm_ode.inertia_matrix(state[1]), rtol=0, atol=1e-10)
    c_times_velocity = two_link_arm_ode.coriolis_damping_matrix(state[1], state[2:]) @ state[2:]
    np.testing.assert_allclose(
      data.qfrc_bias - data.qfrc_passive, c_times_velocity, rtol=0, atol=1e-10
    )


def test_table_i_inertias_not_toolbox_ones():
  # The toolbox's m l^2 / 3 (0.0667, 0.0427) would fail the 1e-10 checks above; pin Table I.
  model = _model()
  np.testing.assert_array_equal(model.body("upper_arm").inertia[2], 0.066)
  np.testing.assert_array_equal(model.body("forearm").inertia[2], 0.043)


def test_named_cameras_and_sites():
  # That every element has a name is checked for every task in test_suite_invariants.py.
  model = _model()
  assert {model.camera(i).name for i in range(model.ncam)} >= {"top", "angled"}
  assert {model.site(i).name for i in range(model.nsite)} >= {"elbow", "tip"}
