"""The contract checked at every call into an entry, with errors that name the entry.

`Checked` stands between the runner and a controller. It turns `prepare`'s None into "no
offline work", checks that prepare returned a `Preparation` and makes its settings
JSON-safe before any episode runs. For an entry that is not ours (`own=False`: a user's
module or a third party's package), an exception raised in the entry's own code becomes an
`EntryError` of one line naming the entry and the method, with the entry's own traceback
frames under it (ours are dropped: they are not what its author needs). A built-in's
exception is our bug and keeps its whole traceback. Not only an Exception: a `SystemExit`
(a `sys.exit()` in the entry) or any other BaseException but KeyboardInterrupt is the
entry's error too, so an entry cannot end the run, nor end it with status 0 and nothing
written. Each control step's call is watched (`watchdog`): one that stalls is named on
stderr, and one past the run's call timeout is ended as the entry's error. The actions
themselves are checked by the control loop (`algorithm.action_check`); `in_context` names
the entry, the problem and the episode or start in what it raises.
"""

from collections.abc import Callable, Iterator
import contextlib
import dataclasses
import pathlib
import traceback
from typing import Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm.action_check import BadAction
from fqi_mujoco.controllers import watchdog
from fqi_mujoco.controllers.interface import Preparation, json_safe
from fqi_mujoco.errors import EntryError, ValidationError

__all__ = ["Checked", "checked_controller", "entry_frames", "in_context"]

_PACKAGE = pathlib.Path(__file__).resolve().parents[2]  # fqi_mujoco/
_METHODS = ("prepare", "reset", "__call__")


def entry_frames(error: BaseException) -> str:
  """The error's traceback without the frames of this package: the entry's own code."""
  frames = [
    f
    for f in traceback.extract_tb(error.__traceback__)
    if not pathlib.Path(f.filename).resolve().is_relative_to(_PACKAGE)
  ]
  lines = traceback.format_list(frames)
  return "Traceback (the entry's own frames):\n" + "".join(lines) if lines else ""


def raised(name: str, call: str, error: BaseException) -> EntryError:
  """`name`'s code raised `error` in `call`: one line, and its own frames."""
  what = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
  return EntryError(f"{name}: {call} raised {what}", entry_frames(error))


def checked_controller(name: str, controller: Any, made_by: str) -> Any:
  """The controller a factory returned, refused unless it has the contract's methods.

  Raises:
    EntryError: None, or an object without prepare(env), reset() and __call__(state).
  """
  if controller is None:
    raise EntryError(f"{name}: {made_by} returned None; a factory returns a controller")
  missing = [m for m in _METHODS if not callable(getattr(controller, m, None))]
  if missing:
    kind = type(controller).__name__
    shown = ", ".join("a __call__(state)" if m == "__call__" else f"{m}()" for m in missing)
    raise EntryError(
      f"{name}: {made_by} returned a {kind} without {shown}; a controller has "
      f"prepare(env), reset() and __call__(state)"
    )
  return controller


def checked_preparation(prepared: Any) -> Preparation:
  """prepare's result as a Preparation with JSON-safe settings (None: no offline work).

  Raises:
    ValidationError: not a Preparation, counts that are not whole numbers, or settings
      JSON cannot hold.
  """
  if prepared is None:
    return Preparation()
  if not isinstance(prepared, Preparation):
    raise ValidationError(
      f"prepare(env) returned {type(prepared).__name__} {prepared!r:.60}; it returns a "
      f"Preparation, or None for no offline work"
    )
  if not all(isinstance(f, (str, pathlib.Path)) for f in prepared.files):
    raise ValidationError(f"Preparation.files must be paths, got {prepared.files!r:.60}")
  if not isinstance(prepared.settings, dict):
    raise ValidationError(f"Preparation.settings must be a dict, got {prepared.settings!r:.60}")
  earlier = validation.number(
    "Preparation.earlier_offline_s", prepared.earlier_offline_s, unit="seconds"
  )
  return dataclasses.replace(
    prepared,
    offline_transitions=validation.integer(
      "Preparation.offline_transitions", prepared.offline_transitions, low=0
    ),
    online_steps_per_control_step=validation.integer(
      "Preparation.online_steps_per_control_step", prepared.online_steps_per_control_step, low=0
    ),
    settings=json_safe(prepared.settings, "Preparation.settings"),
    earlier_offline_s=float(earlier),
    files=tuple(pathlib.Path(f) for f in prepared.files),
  )


class Checked:
  """A controller behind the contract's checks (see the module docstring).

  Args:
    controller: what the entry's factory made.
    name: the entry's name, for messages ("myctl:make").
    own: whether the entry is this package's (its exceptions are then left alone).
    call_timeout_s: a control step's call still running after this is ended as the
      entry's error (None: never; a stalled call is still named on stderr).
  """

  def __init__(self, controller: Any, name: str, *, own: bool, call_timeout_s: float | None = None):
    self.controller, self.name, self.own = controller, name, own
    self.call_timeout_s = watchdog.check_timeout(call_timeout_s)
    self.step = 0  # The control step of the episode's next call.
    self.preparation: Preparation | None = None  # What `prepare` returned, checked.

  def _call(
    self, call: str, method: Callable[..., Any], *args: Any, step: int | None = None
  ) -> Any:
    if self.own:
      return method(*args)
    try:
      return method(*args)
    except KeyboardInterrupt:
      raise
    except ValidationError as e:  # A contract check below (a bad action) is not its code.
      if isinstance(e, (BadAction, EntryError)):
        raise
      raise raised(self.name, _at(call, step), e) from None
    except BaseException as e:  # The entry's own code (a sys.exit() too): its error, not ours.
      raise raised(self.name, _at(call, step), e) from None

  def prepare(self, env: control.Environment) -> Preparation:
    prepared = self._call("prepare(env)", self.controller.prepare, env)
    try:
      self.preparation = checked_preparation(prepared)
    except ValidationError as e:
      raise EntryError(f"{self.name}: {e}") from None
    return self.preparation

  def reset(self) -> None:
    self.step = 0
    self._call("reset()", self.controller.reset)

  def __call__(self, state: np.ndarray) -> Any:
    step, self.step = self.step, self.step + 1
    watchdog.begin(self.name, "__call__(state)", step, self.call_timeout_s)
    try:
      return self._call("__call__(state)", self.controller, state, step=step)
    finally:
      watchdog.end()


def _at(call: str, step: int | None) -> str:
  return call if step is None else f"{call} at control step {step}"


@contextlib.contextmanager
def in_context(name: str, where: str) -> Iterator[None]:
  """Errors of the entry `name` raised inside, with `where` (problem, episode) in front.

  A bad action becomes an EntryError naming the entry, `where` and the control step.
  """
  try:
    with watchdog.where(where):
      yield
  except BadAction as e:
    step = "" if e.step is None else f", control step {e.step}"
    raise EntryError(f"{name} on {where}{step}: {e.what}") from None
  except EntryError as e:
    prefix = f"{name}: "
    message = str(e).removeprefix(prefix)
    raise EntryError(f"{name} on {where}: {message}", e.details) from None
