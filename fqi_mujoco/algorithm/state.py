"""MuJoCo's state as fuzzy Q-iteration sees it, x = (qpos, qvel), in one place.

Every read and write of x goes through `mj_getState` / `mj_setState` with state specs, as
`mujoco.rollout` does, so no module indexes qpos and qvel into a state vector by hand.
"""

from typing import Any

import mujoco
import numpy as np

from fqi_mujoco.errors import ValidationError

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

QPOS_QVEL = int(mujoco.mjtState.mjSTATE_QPOS) | int(mujoco.mjtState.mjSTATE_QVEL)
FULL_PHYSICS = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
# As ints: a numpy integer never equals a pybind11 enum member.
_UNSUPPORTED_JOINTS = (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL))


def raw_model(model: Any) -> mujoco.MjModel:
  """The `mujoco.MjModel` behind a dm_control model wrapper, or the model itself."""
  return model.ptr if hasattr(model, "ptr") else model


def _raw_data(data: Any) -> mujoco.MjData:
  return data.ptr if hasattr(data, "ptr") else data


def state_size(model: Any) -> int:
  """D = nq + nv, for a model whose (qpos, qvel) a product partition can cover.

  Raises:
    ValidationError: the model has free or ball joints (quaternion coordinates).
  """
  model = raw_model(model)
  bad = [
    model.joint(i).name or str(i)
    for i in range(model.njnt)
    if int(model.jnt_type[i]) in _UNSUPPORTED_JOINTS
  ]
  if bad:
    raise ValidationError(
      f"the model's state must be coordinates a partition can cover; "
      f"free and ball joints are not: {bad}"
    )
  return int(model.nq + model.nv)


def get_state(model: Any, data: Any) -> np.ndarray:
  """(D,) x = (qpos, qvel) of `data`."""
  model, data = raw_model(model), _raw_data(data)
  out = np.empty(mujoco.mj_stateSize(model, QPOS_QVEL))
  mujoco.mj_getState(model, data, out, QPOS_QVEL)
  return out


def set_state(model: Any, data: Any, x: np.ndarray) -> None:
  """Writes (D,) x = (qpos, qvel) into `data` (derived quantities are not recomputed)."""
  model, data = raw_model(model), _raw_data(data)
  x = np.ascontiguousarray(x, dtype=np.float64)
  size = mujoco.mj_stateSize(model, QPOS_QVEL)
  if x.shape != (size,):
    raise ValidationError(f"state must have shape ({size},) (qpos then qvel), got {x.shape}")
  mujoco.mj_setState(model, data, x, QPOS_QVEL)


def physics_state(physics: Any) -> np.ndarray:
  """(D,) x = (qpos, qvel) of a dm_control Physics."""
  return get_state(physics.model, physics.data)


def set_physics_state(physics: Any, x: np.ndarray) -> None:
  """Sets a dm_control Physics to x = (qpos, qvel) and recomputes what depends on it."""
  with physics.reset_context():
    set_state(physics.model, physics.data, x)


def component_slice(model: Any, spec: int, component: int) -> slice:
  """Where `component` (a set of mjtState bits inside `spec`) lies in a `spec` state vector.

  MuJoCo concatenates a spec's components in the order of their bits, so a component starts
  after the size of all lower bits of the spec.
  """
  model = raw_model(model)
  if spec & component != component:
    raise ValidationError(f"component {component} is not part of state spec {spec}")
  lowest = component & -component
  start = mujoco.mj_stateSize(model, spec & (lowest - 1))
  return slice(start, start + mujoco.mj_stateSize(model, component))


def full_states(model: Any, states: np.ndarray) -> np.ndarray:
  """(n, nfull) full physics states of a freshly reset MjData with (qpos, qvel) = states.

  Time, activations, mocap poses and the rest are as `mj_resetData` leaves them, which is
  what `mujoco.rollout` needs as its initial states.
  """
  model = raw_model(model)
  scratch = mujoco.MjData(model)
  template = np.empty(mujoco.mj_stateSize(model, FULL_PHYSICS))
  mujoco.mj_getState(model, scratch, template, FULL_PHYSICS)
  out = np.tile(template, (len(states), 1))
  out[:, component_slice(model, FULL_PHYSICS, QPOS_QVEL)] = states
  return out


def qpos_qvel_of(model: Any, full: np.ndarray) -> np.ndarray:
  """(..., D) the (qpos, qvel) part of (..., nfull) full physics states."""
  return full[..., component_slice(raw_model(model), FULL_PHYSICS, QPOS_QVEL)]
