"""Open-loop roll-outs of control sequences on a planner's own model, counted.

Every planner (`predictive_sampling`, `cross_entropy`, `ilqg`) simulates through one of
these: a persistent `mujoco.rollout.Rollout` thread pool with one MjData per thread, made
once, and the initial full physics state of a reset MjData, read once, so a plan allocates
no MjData and re-reads no template (the planner's overhead over the raw roll-outs, which
`fqi-mujoco bench` measures). Each call adds the physics steps it simulated to
`physics_steps`, the count the budget mode (`benchmark --budgets`) holds a planner to.
"""

import os

import mujoco
from mujoco import rollout
import numpy as np

from fqi_mujoco.algorithm import state

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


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
    x = np.asarray(x, dtype=float)
    initial = self.initial(x[None] if x.ndim == 1 else x)
    per_physics_step = np.repeat(controls, self.n_substeps, axis=1)  # Held for each step.
    out, _ = self._pool.rollout(
      self.model, self._datas, initial, per_physics_step, nstep=h * self.n_substeps
    )
    self.physics_steps += k * h * self.n_substeps
    return out[:, self.n_substeps - 1 :: self.n_substeps, self._x]

  def close(self) -> None:
    self._pool.close()
