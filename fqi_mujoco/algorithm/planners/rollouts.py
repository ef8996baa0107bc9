"""Open-loop roll-outs of control sequences on a planner's own model, counted.

Every planner (`predictive_sampling`, `cross_entropy`, `ilqg`) simulates through one of
these: a persistent `mujoco.rollout.Rollout` thread pool with one MjData per thread, made
once, and the initial full physics state of a reset MjData, read once, so a plan allocates
no MjData and re-reads no template (the planner's overhead over the raw roll-outs, which
`fqi-mujoco bench` measures). Each call adds the physics steps it simulated to
`physics_steps`, the count the budget mode (`benchmark --budgets`) holds a planner to.

A small batch (iLQG's line search steps its few candidates one control step at a time)
runs on the calling thread: handing a few microseconds of physics to a pool costs a few
hundred microseconds of dispatch. The shapes are prepared here, so `mujoco.rollout`'s
own checks and tiling are skipped (`skip_checks`).
"""

import os
from typing import Any

import mujoco
from mujoco import rollout
import numpy as np

from fqi_mujoco.algorithm import state

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

# Below this many physics steps a call runs on the calling thread (measured on cartpole:
# 8 single steps take 77 us there, 405 us on a pool of 2).
SERIAL_BELOW = 256


class Rollouts:
  """Roll-outs of control steps (each control held for `n_substeps` physics steps).

  Args:
    model: the planner's own MjModel (whose state is (qpos, qvel)).
    n_substeps: physics steps per control step.
    threads: roll-out threads (default the usable cores).
  """

  def __init__(self, model: mujoco.MjModel, *, n_substeps: int, threads: int | None = None):
    self.model, self.n_substeps = model, n_substeps
    threads = threads or len(os.sched_getaffinity(0))
    self._pool = rollout.Rollout(nthread=threads)
    self._datas = [mujoco.MjData(model) for _ in range(threads)]
    self._serial = rollout.Rollout(nthread=0)
    self._serial_data = [mujoco.MjData(model)]
    self._template = np.empty(mujoco.mj_stateSize(model, state.FULL_PHYSICS))
    mujoco.mj_getState(model, self._datas[0], self._template, state.FULL_PHYSICS)
    self._x = state.component_slice(model, state.FULL_PHYSICS, state.QPOS_QVEL)
    self.physics_steps = 0

  def initial(self, x: np.ndarray) -> np.ndarray:
    """(n, nfull) full physics states of a reset MjData at (n, D) states x = (qpos, qvel)."""
    out = np.tile(self._template, (len(x), 1))
    out[:, self._x] = x
    return out

  def run(self, x: np.ndarray, controls: np.ndarray) -> np.ndarray:
    """(K, H, D) the states after each control step of (K, H, nu) controls.

    Args:
      x: (D,) one state every roll-out starts from, or (K, D) one each.
      controls: (K, H, nu) each roll-out's control at each control step.
    """
    k, h, _ = controls.shape
    nstep = h * self.n_substeps
    x = np.asarray(x, dtype=float)
    initial = self.initial(np.broadcast_to(x, (k, len(x))) if x.ndim == 1 else x)
    # Each control held for its physics steps.
    per_physics_step = np.ascontiguousarray(np.repeat(controls, self.n_substeps, axis=1))
    out = np.empty((k, nstep, len(self._template)))
    sensors = np.empty((k, nstep, self.model.nsensordata))
    pool, datas = (
      (self._serial, self._serial_data) if k * nstep < SERIAL_BELOW else (self._pool, self._datas)
    )
    models: Any = [self.model] * k
    pool.rollout(
      models, datas, initial, per_physics_step, nstep=nstep, skip_checks=True, state=out,
      sensordata=sensors,
    )  # fmt: skip
    self.physics_steps += k * nstep
    return out[:, self.n_substeps - 1 :: self.n_substeps, self._x]

  def close(self) -> None:
    self._pool.close()
    self._serial.close()
