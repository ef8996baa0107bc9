"""The contract every entry of the benchmark keeps, built-in or a user's.

  factory() -> controller
  controller.prepare(env) -> Preparation   # offline: solve, linearise, train, on the nominal env
  controller.reset()                       # at the start of each episode
  controller(state) -> action              # each control step; state: (qpos, qvel) observed

`state` is the observed (qpos, qvel), a float array in MuJoCo's order: what a real
controller's sensors give, never the plant itself. A model-based controller keeps its own
copy of the nominal model from `prepare` (`own_model(env)`) and never reads the plant's
`env.physics` afterwards, so that a plant perturbed later (the robustness criteria) does
not leak into it. The runner measures each call's wall time and the preparation's wall
time and peak memory; the controller reports what only it knows, in `Preparation`.
"""

import copy
import dataclasses
from typing import Any, Protocol, runtime_checkable

from dm_control.rl import control
import mujoco
import numpy as np

from fqi_mujoco.algorithm import state

__all__ = ["Controller", "Factory", "Preparation", "own_model", "model_name"]


@dataclasses.dataclass(frozen=True)
class Preparation:
  """What an entry's offline work used, and what each control step will cost it.

  Attributes:
    offline_transitions: simulator transitions (control periods) simulated offline.
    online_steps_per_control_step: physics steps simulated per control step when acting
      (a sampling planner's K x H x substeps; 0 for a policy that only evaluates).
    settings: the entry's settings, for the report.
    earlier_offline_s: wall seconds of offline work done before prepare whose result it
      loaded (a saved model's recorded training time); the runner adds them to prepare's
      measured time, so a reused model reports what it cost.
  """

  offline_transitions: int
  online_steps_per_control_step: int = 0
  settings: dict[str, Any] = dataclasses.field(default_factory=dict)
  earlier_offline_s: float = 0.0


@runtime_checkable
class Controller(Protocol):
  """An entry of the benchmark (see the module docstring)."""

  def prepare(self, env: control.Environment) -> Preparation: ...

  def reset(self) -> None: ...

  def __call__(self, state: np.ndarray) -> np.ndarray: ...


class Factory(Protocol):
  """Makes a fresh controller: the entry a user registers as `package.module:factory`."""

  def __call__(self) -> Controller: ...


def own_model(env: control.Environment) -> tuple[mujoco.MjModel, mujoco.MjData]:
  """A copy of env's MjModel, with its own MjData: the controller's nominal model."""
  model = copy.copy(state.raw_model(env.physics.model))
  return model, mujoco.MjData(model)


def model_name(model: Any) -> str:
  """The MJCF model's name (`<mujoco model="...">`), e.g. "cart-pole"."""
  return bytes(state.raw_model(model).names).split(b"\0", 1)[0].decode()
