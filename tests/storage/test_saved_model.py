"""The saved-model format: round trip, refusals that name the file, and the fingerprint."""

import json
import zipfile

from dm_control.rl import control
import numpy as np
import pytest

from fqi_mujoco import tasks
from fqi_mujoco.algorithm.policy import InterpolatedPolicy
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.storage import saved_model
from fqi_mujoco.tasks import two_link_arm
from support.problems import arm_env, small_model


def _save(path, theta=None, env=None):
  model = small_model()
  env = env or arm_env()
  theta = np.zeros((model.n_sets, model.n_actions)) if theta is None else theta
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


def test_round_trip(tmp_path):
  model, env = small_model(), arm_env()
  theta = np.random.default_rng(3).normal(size=(model.n_sets, model.n_actions))
  loaded = saved_model.load(_save(tmp_path / "m.npz", theta, env))
  np.testing.assert_array_equal(loaded.theta, theta)
  np.testing.assert_array_equal(loaded.partition.cores, model.partition.cores)
  np.testing.assert_array_equal(loaded.actions, model.actions)
  assert [d.period for d in loaded.partition.dimensions] == [
    d.period for d in model.partition.dimensions
  ]
  assert (loaded.gamma, loaded.eps, loaded.iterations, loaded.converged) == (0.98, 1e-6, 12, True)
  assert loaded.task_kwargs == {"goal_faces": "inside"} and loaded.control_timestep == 0.05
  loaded.check_matches(env)
  states = model.next_states[:30]
  np.testing.assert_array_equal(
    loaded.policy()(states), InterpolatedPolicy(model.partition, theta, model.actions)(states)
  )
  # Written atomically: the temporary file (".m.XXXX.partial.npz") is gone.
  assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]


def _rewrite(path, target, **changes):
  """A copy of the saved .npz at target with some arrays replaced."""
  with np.load(path) as f:
    arrays = {k: f[k] for k in f.files}
  arrays.update(changes)
  np.savez(target, **arrays)
  return target


@pytest.mark.parametrize(
  "bad, match",
  [
    (np.nan, "non-finite"),
    (np.inf, "non-finite"),
    (1j, "real numbers"),
  ],
)
def test_non_finite_or_complex_theta_is_refused(tmp_path, bad, match):
  path = _save(tmp_path / "m.npz")
  theta = np.zeros((small_model().n_sets, 9), dtype=complex if bad == 1j else float)
  theta[3, 4] = bad
  damaged = _rewrite(path, tmp_path / "damaged.npz", theta=theta)
  with pytest.raises(ValidationError, match=match) as error:
    saved_model.load(damaged)
  assert "damaged.npz" in str(error.value)


def test_files_that_are_not_saved_models_are_refused(tmp_path):
  path = _save(tmp_path / "m.npz")
  cases = {
    "array.npy": (lambda p: np.save(p, np.zeros(3)), "npy array"),
    "picture.png": (lambda p: p.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(64)), "PNG"),
    "results.json": (lambda p: p.write_text(json.dumps({"n_sets": 3})), "JSON"),
    "noise.npz": (lambda p: p.write_bytes(np.random.default_rng(0).bytes(500)), "unrecognised"),
    "truncated.npz": (
      lambda p: p.write_bytes(path.read_bytes()[: path.stat().st_size // 2]),
      "truncated",
    ),
  }
  for name, (make, match) in cases.items():
    target = tmp_path / name
    make(target)
    with pytest.raises(ValidationError, match=match) as error:
      saved_model.load(target)
    message = str(error.value)
    assert name in message and "pickle" not in message, message
  foreign = tmp_path / "foreign.npz"
  np.savez(foreign, theta=np.zeros(3))
  with pytest.raises(ValidationError, match="missing"):
    saved_model.load(foreign)
  with pytest.raises(ValidationError, match="does not exist"):
    saved_model.load(tmp_path / "none.npz")
  with pytest.raises(ValidationError, match="not a file"):
    saved_model.load(tmp_path)
  not_an_object = _rewrite(path, tmp_path / "list.npz", task_kwargs_json=np.array("[1, 2]"))
  with pytest.raises(ValidationError, match="JSON object"):
    saved_model.load(not_an_object)
  assert zipfile.is_zipfile(path)  # The good file itself was left alone.


def _with(change):
  """The arm's environment with one change made to its compiled model."""

  def make():
    env = arm_env()
    change(env.physics.model)
    return env

  return make


_DYNAMICS_CHANGES = {
  "jnt_stiffness": _with(lambda m: m.jnt_stiffness.__setitem__(0, 0.5)),
  "qpos_spring": _with(lambda m: m.qpos_spring.__setitem__(1, 0.3)),
  "opt.viscosity": _with(lambda m: setattr(m.opt, "viscosity", 0.01)),
  "opt.density": _with(lambda m: setattr(m.opt, "density", 1.2)),
  "opt.disableflags": _with(lambda m: setattr(m.opt, "disableflags", m.opt.disableflags | 1 << 6)),
  "body_mass": _with(lambda m: m.body_mass.__setitem__(2, m.body_mass[2] * 1.01)),
  "dof_damping": _with(lambda m: m.dof_damping.__setitem__(0, 0.081)),
  "control period": lambda: control.Environment(
    two_link_arm.Physics.from_xml_string(*two_link_arm.get_model_and_assets()),
    two_link_arm.Stabilize(),
    control_timestep=0.1,
  ),
}


@pytest.mark.parametrize("name", sorted(_DYNAMICS_CHANGES))
def test_fingerprint_refuses_other_dynamics(tmp_path, name):
  loaded = saved_model.load(_save(tmp_path / "m.npz"))
  other = _DYNAMICS_CHANGES[name]()
  with pytest.raises(ValidationError, match="fingerprint"):
    loaded.check_matches(other)


def test_fingerprint_ignores_what_only_changes_pictures(tmp_path):
  loaded = saved_model.load(_save(tmp_path / "m.npz"))
  env = arm_env()
  env.physics.model.mat_rgba[0] = (1, 0, 0, 1)
  env.physics.model.geom_rgba[1] = (0, 1, 0, 1)
  env.physics.model.cam_pos[0] += 0.1
  env.physics.model.light_diffuse[0] = 0.3
  loaded.check_matches(env)
  # The goal's colour changes every step with visualize_reward: still the same dynamics.
  shown = tasks.load("two_link_arm", "stabilize", visualize_reward=True)
  before = shown.physics.model.mat_rgba.copy()
  shown.reset()
  shown.step([0.0, 0.0])
  assert not np.array_equal(shown.physics.model.mat_rgba, before)  # The colour did change.
  loaded.check_matches(shown)


def test_save_refuses_bad_paths_and_theta(tmp_path):
  with pytest.raises(ValidationError, match=".npz"):
    _save(tmp_path / "m.txt")
  theta = np.zeros((small_model().n_sets, 9))
  theta[0, 0] = np.nan
  with pytest.raises(ValidationError, match="finite"):
    _save(tmp_path / "m.npz", theta)
  assert not list(tmp_path.iterdir())
