"""Entries by name: the registered ones (a Python entry-point group) and `module:factory`.

Every entry is made the same way, `make(problem, options)` (`interface.Factory`), and found
the same way:
- a registered name: an entry point of the group `fqi_mujoco.controllers`. The built-ins
  are declared there in this project's pyproject.toml, exactly as another package declares
  its own, so `pip install someone-elses-controllers` adds entries with no change here;
- `package.module:factory`: imported as is (the command line puts the current directory
  on the path first, as `python -m` does).

A factory that can be called with no arguments is called so (the simplest entry a user
writes); any other is called with the problem and the options. An entry's `identity` is
what decides its results besides the problem and the protocol, and a cell whose entry's
identity changed is computed again (`code_identity`); this project's own code and the
libraries key every cell besides (`storage.provenance.code`):
- a built-in: this project's version;
- a user's entry: the SHA-256 of every module of the user's own that its module reaches
  through its imports (the helpers beside it, a package of the user's own);
- a registered entry of another package: its distribution's name and version, and the
  same hashes where it is installed from a folder of sources (an editable install).
A registered name that is also another distribution's entry point is refused: which of
the two would run is not the user's choice to guess.
"""

from collections.abc import Callable, Sequence
import dataclasses
import importlib
import importlib.metadata
import inspect
from typing import Any

from fqi_mujoco.controllers import code_identity, contract
from fqi_mujoco.controllers.entry_text import file_name, join_settings, split_names, split_settings
from fqi_mujoco.controllers.interface import EntryOptions
from fqi_mujoco.controllers.maker import Maker
from fqi_mujoco.errors import EntryError, ValidationError
from fqi_mujoco.storage import provenance

__all__ = [
  "Entry",
  "GROUP",
  "as_entry",
  "check_entries",
  "entry",
  "file_name",
  "registered",
  "split_names",
  "split_settings",
]

GROUP = "fqi_mujoco.controllers"
_OLD_LAYOUT = "fqi_mujoco.experiments"  # 0.4's package of the contract, gone since 0.5.
_OWN_DISTRIBUTION = "fqi-mujoco"


@dataclasses.dataclass(frozen=True)
class Entry:
  """An entry of the benchmark, found by name.

  Attributes:
    name: as given ("lqr", "myctl:make").
    factory: its maker.
    no_arguments: whether the factory is called with no arguments.
    own: whether it is this project's (its exceptions are our bugs, kept whole).
    learned: whether its results depend on the training options (`Maker.learned`).
    identity: what decides its results besides the problem and protocol (JSON-able).
    settings: (name, value) pairs given in brackets, passed to the factory as keywords.
  """

  name: str
  factory: Callable[..., Any]
  no_arguments: bool
  own: bool
  learned: bool
  identity: dict[str, Any]
  settings: tuple[tuple[str, Any], ...] = ()

  @property
  def planner(self) -> bool:
    """Whether it takes a `budget` setting (`Maker.planner`): scored at each budget by
    `benchmark --budgets`."""
    return isinstance(self.factory, Maker) and self.factory.planner

  @property
  def given(self) -> dict[str, Any]:
    """The settings given in brackets, by name."""
    return dict(self.settings)

  @property
  def base_name(self) -> str:
    """Its name without the settings: "mpc" of "mpc[budget=1000]"."""
    return split_settings(self.name)[0]

  def with_settings(self, **more: Any) -> "Entry":
    """The same entry with more settings, named as the command line writes it
    ("mpc[noise=0.1]" with budget=1000 -> "mpc[noise=0.1,budget=1000]").

    Raises:
      ValidationError: a setting given already, or one its maker does not take.
      EntryError: its factory takes no settings.
    """
    twice = sorted(set(more) & set(self.given))
    if twice:
      raise ValidationError(f"{self.name} has a {twice[0]} already")
    settings = (*self.settings, *more.items())
    return _with_settings(self, join_settings(self.base_name, settings), settings)

  @property
  def unbudgeted_name(self) -> str:
    """Its name without a `budget` setting, as the command line writes it: the planner a
    budgeted entry was made from ("mpc[noise=0.1]" of "mpc[noise=0.1,budget=1000]")."""
    return join_settings(self.base_name, tuple(s for s in self.settings if s[0] != "budget"))

  def make(
    self,
    problem: Any,
    options: EntryOptions = EntryOptions(),
    *,
    call_timeout_s: float | None = None,
  ) -> contract.Checked:
    """A fresh controller for `problem`, behind the contract's checks.

    Args:
      call_timeout_s: a control step's call still running after this many seconds is
        ended as the entry's error (`watchdog`); None: never.

    Raises:
      EntryError: the factory raised (a `sys.exit()` too), or returned no controller.
    """
    made_by = f"{_short(self.name)}()" if self.no_arguments else f"{_short(self.name)}(...)"
    try:
      if self.no_arguments:
        made = self.factory()
      else:
        made = self.factory(problem, options, **dict(self.settings))
    except (EntryError, KeyboardInterrupt):
      raise
    except BaseException as e:
      if self.own:
        raise  # Our own refusals (a missing extra) and bugs, unchanged.
      raise contract.raised(self.name, made_by, e) from None
    controller = contract.checked_controller(self.name, made, made_by)
    return contract.Checked(controller, self.name, own=self.own, call_timeout_s=call_timeout_s)


def _short(name: str) -> str:
  return name.rpartition(":")[2] or name


def _no_arguments(name: str, factory: Callable[..., Any]) -> bool:
  """Whether the factory takes no arguments (else it takes (problem, options)).

  Raises:
    EntryError: it can be called neither way.
  """
  try:
    signature = inspect.signature(factory)
  except (TypeError, ValueError):
    return False  # A callable without a signature (a C function): the full one.
  for arguments, no_arguments in (((), True), ((None, None), False)):
    try:
      signature.bind(*arguments)
      return no_arguments
    except TypeError:
      pass
  raise EntryError(
    f"{name}: {_short(name)}{signature} cannot be called as {_short(name)}() or "
    f"{_short(name)}(problem, options); a factory takes no arguments, or those two"
  )


def _distribution(point: importlib.metadata.EntryPoint) -> str:
  dist = point.dist
  return "an unknown distribution" if dist is None else f"{dist.name} {dist.version}"


def _entry_points() -> dict[str, list[importlib.metadata.EntryPoint]]:
  """The group's entry points by name (importlib.metadata lists each distribution once)."""
  points: dict[str, list[importlib.metadata.EntryPoint]] = {}
  for point in importlib.metadata.entry_points(group=GROUP):
    points.setdefault(point.name, []).append(point)
  return points


def _one_point(name: str, points: list[importlib.metadata.EntryPoint]) -> Any:
  """The one entry point of `name`.

  Raises:
    EntryError: two distributions declare it (a third party's `lqr` beside the built-in):
      one would silently shadow the other.
  """
  if len(points) > 1:
    shown = " and ".join(f"{_distribution(p)} ({p.value})" for p in points)
    raise EntryError(
      f"{name}: declared as an entry point of {GROUP} by {shown}; which one runs is not "
      f"to be guessed: uninstall one, or give it another name"
    )
  return points[0]


def registered() -> list[str]:
  """The names registered in the entry-point group: the built-ins and any installed."""
  return sorted(_entry_points())


def _import(name: str, module_name: str) -> Any:
  try:
    return importlib.import_module(module_name)
  except SyntaxError as e:
    where = f"{e.filename}, line {e.lineno}" if e.filename else f"line {e.lineno}"
    message = f"{name}: cannot import {module_name!r}: SyntaxError: {e.msg} ({where})"
    raise EntryError(message) from None
  except ImportError as e:
    missing = getattr(e, "name", None) or ""
    if missing == _OLD_LAYOUT or missing.startswith(f"{_OLD_LAYOUT}."):
      raise EntryError(
        f"{name}: cannot import {module_name!r}: it imports {missing}, 0.4's layout, which "
        f"0.5 replaced; a controller's names are on the package's face: "
        f"from fqi_mujoco import Controller, EntryOptions, Preparation"
      ) from None
    raise EntryError(f"{name}: cannot import {module_name!r}: {e}") from None
  except KeyboardInterrupt:
    raise
  except BaseException as e:  # The module's own code raised (or exited) while imported.
    raise contract.raised(name, f"importing {module_name}", e) from None


def _registered_entry(name: str, point: importlib.metadata.EntryPoint) -> Entry:
  distribution = point.dist
  own = distribution is not None and distribution.name == _OWN_DISTRIBUTION
  try:
    factory = point.load()
  except (ImportError, AttributeError) as e:
    raise EntryError(f"{name}: its entry point {point.value!r} does not load: {e}") from None
  except KeyboardInterrupt:
    raise
  except BaseException as e:  # Its module's own code raised (or exited) while imported.
    raise contract.raised(name, f"importing {point.value}", e) from None
  identity: dict[str, Any] = {"name": name}
  if own:
    identity["version"] = provenance.project_version()
  else:
    identity["distribution"] = _distribution(point)
    identity["source"] = code_identity.user_sources(point.module)
  return Entry(name, factory, _no_arguments(name, factory), own, _learned(factory), identity)


def _learned(factory: Any) -> bool:
  """A built-in's declared field (`Maker.learned`); a user's function says it by the
  attribute `make.learned = True` (the contract of `interface`)."""
  if isinstance(factory, Maker):
    return factory.learned
  return getattr(factory, "learned", False) is True


def entry(name: str) -> Entry:
  """The entry `name`: a registered one, or `package.module:factory`.

  Raises:
    ValidationError: an unknown name.
    EntryError: a module that does not import (a SyntaxError names its file and line), an
      attribute that is not callable, or a factory that takes other arguments.
  """
  base, settings = split_settings(name)
  if settings:
    return _with_settings(entry(base), name, settings)
  points = _entry_points()
  if name in points:
    return _registered_entry(name, _one_point(name, points[name]))
  if ":" not in name:
    raise ValidationError(
      f"controllers must be one of {sorted(points)} or package.module:factory, got {name!r}"
    )
  module_name, _, attribute = name.partition(":")
  module = _import(name, module_name)
  factory = getattr(module, attribute, None)
  if not callable(factory):
    raise EntryError(f"{name}: {module_name} has no callable {attribute!r}")
  identity = _user_identity(name, module_name)
  return Entry(name, factory, _no_arguments(name, factory), False, _learned(factory), identity)


def _user_identity(name: str, module_name: str) -> dict[str, Any]:
  return {"name": name, "source": code_identity.user_sources(module_name)}


def _with_settings(base: Entry, name: str, settings: tuple[tuple[str, Any], ...]) -> Entry:
  """The entry `base` with settings, refused where its factory cannot take them."""
  if base.no_arguments:
    raise EntryError(f"{name}: {_short(base.name)}() takes no settings")
  if isinstance(base.factory, Maker):
    base.factory.check(dict(settings))  # Refused by the settings type, naming its keys.
    identity = {**base.identity, "name": name, "settings": dict(settings)}
    return dataclasses.replace(base, name=name, identity=identity, settings=settings)
  try:
    inspect.signature(base.factory).bind(None, None, **dict(settings))
  except TypeError as e:
    raise EntryError(f"{name}: {_short(base.name)} does not take these settings: {e}") from None
  except ValueError:
    pass  # A callable without a signature: its call says.
  identity = {**base.identity, "name": name, "settings": dict(settings)}
  return dataclasses.replace(base, name=name, identity=identity, settings=settings)


def as_entry(controller: "str | Callable[..., Any] | Entry") -> Entry:
  """An entry given by name (`entry`), or by its factory itself (a Python caller's).

  A factory's name is `module:qualified name`, and its identity its module's source, as
  for `package.module:factory` on the command line.

  Raises:
    ValidationError, EntryError: as `entry`, or a factory that is not callable.
  """
  if isinstance(controller, Entry):
    return controller
  if isinstance(controller, str):
    return entry(controller)
  if not callable(controller):
    raise ValidationError(
      f"controller must be an entry's name or its factory, got {controller!r:.60}"
    )
  module_name = getattr(controller, "__module__", None) or "__main__"
  name = f"{module_name}:{getattr(controller, '__qualname__', type(controller).__name__)}"
  identity = _user_identity(name, module_name)
  own = module_name.split(".")[0] == "fqi_mujoco"
  return Entry(
    name, controller, _no_arguments(name, controller), own, _learned(controller), identity
  )


def check_entries(
  names: "Sequence[str | Entry]", problems: Sequence[Any], options: EntryOptions = EntryOptions()
) -> None:
  """Finds each entry and makes it for each problem, so that an unknown name, a module
  that does not import, a missing extra or a factory that breaks the contract is refused
  before any work (nothing is prepared here).

  Raises:
    ValidationError, EntryError: as `entry` and `Entry.make`.
  """
  for name in names:
    found = as_entry(name)
    for problem in problems:
      with contract.in_context(found.name, problem.name):
        found.make(problem, options)
