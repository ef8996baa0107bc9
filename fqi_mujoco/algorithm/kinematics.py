"""Position-dependent quantities (body frames, site and geom positions) for a batch of states.

MuJoCo computes them in `mj_kinematics`; this runs it state by state in a tight loop over
one MjData, which costs a few microseconds a state, and copies out only what was asked
for. The values are MuJoCo's own, bit for bit, as a task reading `physics.named.data`
after a step sees them.
"""

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from fqi_mujoco.algorithm import state

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


def positions(
  model: Any, states: np.ndarray, picks: Mapping[str, tuple[str, Any]]
) -> dict[str, np.ndarray]:
  """For each state, `mj_kinematics`, then each pick `name: (field, index)` of MjData.

  Args:
    model: an MjModel or a dm_control model wrapper.
    states: (n, D) x = (qpos, qvel).
    picks: e.g. {"pole_zz": ("xmat", (2, 8))}: data.xmat[2, 8] for each state.

  Returns:
    name -> (n, ...) float64 array of the picked values.
  """
  model = state.raw_model(model)
  data = mujoco.MjData(model)
  spec = state.QPOS_QVEL
  states = np.ascontiguousarray(states, dtype=np.float64)
  probe = {name: np.asarray(getattr(data, field)[index]) for name, (field, index) in picks.items()}
  out = {name: np.empty((len(states), *value.shape)) for name, value in probe.items()}
  fields = [(out[name], getattr(data, field), index) for name, (field, index) in picks.items()]
  for k in range(len(states)):
    mujoco.mj_setState(model, data, states[k], spec)
    mujoco.mj_kinematics(model, data)
    for target, source, index in fields:
      target[k] = source[index]
  return out
