"""The contract every entry of the benchmark keeps, built-in or a user's.

  make(problem, options) -> controller     # or make(): a factory that needs neither
  controller.prepare(env) -> Preparation   # offline: solve, linearise, train, on the nominal env
                                           # (None: no offline work)
  controller.reset()                       # at the start of each episode
  controller(state) -> action              # each control step; state: (qpos, qvel) observed

`make` is told apart by its signature (`entries.py`): one that can be called with no
arguments is called so; otherwise it is called with the problem it is scored on
(`problems.Problem`: its task, its protocol's success rule, its name for per-problem
settings) and the run's `EntryOptions` (a learned entry's budget, seed and models folder).
A maker whose cells depend on that budget says so: a built-in is a `maker.Maker` with
`learned=True`; a user's function may carry the attribute `make.learned = True`.

`state` is the observed (qpos, qvel), a float array in MuJoCo's order: what a real
controller's sensors give, never the plant itself. A model-based controller keeps its own
copy of the nominal model from `prepare` (`own_model(env)`) and never reads the plant's
`env.physics` afterwards, so that a plant perturbed later (the robustness criteria) does
not leak into it. The action is checked at every step (`algorithm.action_check`): a finite
array of the actuators' shape, clipped to their range where it leaves it (counted as
`clipped_steps`). The runner measures each call's wall time and the preparation's wall
time and peak memory; the controller reports what only it knows, in `Preparation`.
"""

from collections.abc import Callable
import copy
import dataclasses
import pathlib
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from dm_control.rl import control
import mujoco
import numpy as np

from fqi_mujoco.algorithm import state
from fqi_mujoco.errors import ValidationError

if TYPE_CHECKING:  # Only for the annotation: problems import nothing from here.
  from fqi_mujoco.problems import Problem

__all__ = [
  "Controller",
  "EntryOptions",
  "Factory",
  "Preparation",
  "json_safe",
  "model_name",
  "own_model",
  "DEFAULT_TRAIN_STEPS",
]

DEFAULT_TRAIN_STEPS = 100_000  # A learned entry's budget, environment steps.


@dataclasses.dataclass(frozen=True)
class Preparation:
  """What an entry's offline work used, and what each control step will cost it.

  Attributes:
    offline_transitions: simulator transitions (control periods) simulated offline.
    online_steps_per_control_step: physics steps simulated per control step when acting
      (a sampling planner's K x H x substeps; 0 for a policy that only evaluates).
    settings: the entry's settings, for the report: numbers, strings, booleans, None,
      and lists and dicts of them (numpy scalars and arrays are turned into these).
    earlier_offline_s: wall seconds of offline work done before prepare whose result it
      loaded (a saved model's recorded training time); the runner adds them to prepare's
      measured time, so a reused model reports what it cost.
    files: the files it wrote or loaded that a results folder keeps with its row (a
      learned entry's saved model and its record).
    curve: a learned entry's learning curve (`sac_models.Curve`: its `thinned()` is
      plotted), None for none.
  """

  offline_transitions: int = 0
  online_steps_per_control_step: int = 0
  settings: dict[str, Any] = dataclasses.field(default_factory=dict)
  earlier_offline_s: float = 0.0
  files: tuple[pathlib.Path, ...] = ()
  curve: Any = None


@runtime_checkable
class Controller(Protocol):
  """An entry of the benchmark: what `make(problem, options)` returns.

  The runner calls `prepare` once on the nominal environment, then, for each episode or
  start, `reset` and one call a control step. A controller that is a plain object with
  these three methods is one; it need not inherit from this class.
  """

  def prepare(self, env: control.Environment) -> Preparation | None:
    """Offline work on the nominal environment (solve, linearise, train), before any run.

    Args:
      env: the problem's nominal environment; copy its model (`own_model`) rather than
        keep `env.physics`, which a perturbed plant replaces later.

    Returns:
      Preparation | None: what the work used and what each step will cost; None for no
        offline work.
    """
    ...

  def reset(self) -> None:
    """Called at the start of each episode or start (clear a warm start, a filter)."""
    ...

  def __call__(self, state: np.ndarray) -> np.ndarray:
    """The action at one control step.

    Args:
      state: (nq + nv,) the observed (qpos, qvel), MuJoCo's order.

    Returns:
      np.ndarray: (nu,) the actuators' controls; clipped to their range where it leaves
        it, and counted.
    """
    ...


@dataclasses.dataclass(frozen=True)
class EntryOptions:
  """What an entry is told beyond the problem: a learned entry's training.

  Attributes:
    train_steps: its training budget, environment steps.
    train_seed: its training's seed.
    models: the folder its trained models are saved in (and reused from), None for none.
    train: False: use a saved model only, never train (the robustness runs).
    log: where its training's plain progress lines go.
    reuse: a folder of models trained elsewhere (a tuning sweep's, another benchmark's);
      one trained with the entry's settings is copied into `models` instead of training.
  """

  train_steps: int = DEFAULT_TRAIN_STEPS
  models: pathlib.Path | None = None
  train_seed: int = 0
  train: bool = True
  log: Callable[[str], object] = lambda _: None
  reuse: pathlib.Path | None = None

  def model_path(self, entry: str, problem: "Problem") -> pathlib.Path | None:
    """Where `entry`'s model of `problem` from `train_seed` is saved:
    MODELS/ENTRY-seedN--DOMAIN-TASK.zip (one folder holds every seed's)."""
    if self.models is None:
      return None
    return self.models / f"{entry}-seed{self.train_seed}--{problem.domain}-{problem.task}.zip"


class Factory(Protocol):
  """Makes a fresh controller for a problem: the signature of every entry's maker."""

  def __call__(self, problem: "Problem", options: EntryOptions) -> Controller: ...


def json_safe(value: Any, where: str = "settings") -> Any:
  """The value as JSON holds it: numpy scalars as numbers, arrays and tuples as lists,
  non-finite floats as strings ("inf", "nan").

  Raises:
    ValidationError: a part JSON cannot hold (an object, a set, a dict key that is not a
      string), named by its path (`settings['gains'][2]`).
  """
  if isinstance(value, np.generic):
    value = value.item()
  elif isinstance(value, np.ndarray):
    value = value.tolist()
  if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
    return value
  if isinstance(value, float):
    return value if np.isfinite(value) else str(value)
  if isinstance(value, (list, tuple)):
    return [json_safe(v, f"{where}[{i}]") for i, v in enumerate(value)]
  if isinstance(value, dict):
    out = {}
    for key, v in value.items():
      if not isinstance(key, str):
        raise ValidationError(f"{where} has the key {key!r}; JSON's keys are strings")
      out[key] = json_safe(v, f"{where}[{key!r}]")
    return out
  raise ValidationError(
    f"{where} is {type(value).__name__} {value!r:.60}, which JSON cannot hold; give numbers, "
    f"strings, booleans, None, or lists and dicts of them"
  )


def own_model(env: control.Environment) -> tuple[mujoco.MjModel, mujoco.MjData]:
  """A copy of env's MjModel, with its own MjData: the controller's nominal model."""
  model = copy.copy(state.raw_model(env.physics.model))
  return model, mujoco.MjData(model)


def model_name(model: Any) -> str:
  """The MJCF model's name (`<mujoco model="...">`), e.g. "cart-pole"."""
  return bytes(state.raw_model(model).names).split(b"\0", 1)[0].decode()
