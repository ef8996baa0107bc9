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
what decides its results besides the problem and the protocol: for this project's own
entries the project's version; for any other, the SHA-256 of its module's source file, and
of every .py file of its top-level package when it lives in one (its helpers are usually
there; a helper in a separate top-level module is not seen, so keep an entry's code in one
module or one package), and the installed distribution's version for a registered one. A
benchmark cell whose entry's identity changed is computed again.
"""

import ast
from collections.abc import Callable, Sequence
import dataclasses
import hashlib
import importlib
import importlib.metadata
import inspect
import pathlib
import re
import sys
from typing import Any

from fqi_mujoco.controllers import contract
from fqi_mujoco.controllers.interface import EntryOptions
from fqi_mujoco.errors import EntryError, ValidationError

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
_OWN_DISTRIBUTION = "fqi-mujoco"


def file_name(name: str) -> str:
  """The entry's name as a file name: runs of other than [A-Za-z0-9_.-] become one "_"
  (a user's `package.module:factory` has a colon)."""
  return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


@dataclasses.dataclass(frozen=True)
class Entry:
  """An entry of the benchmark, found by name.

  Attributes:
    name: as given ("lqr", "myctl:make").
    factory: its maker.
    no_arguments: whether the factory is called with no arguments.
    own: whether it is this project's (its exceptions are our bugs, kept whole).
    learned: whether its results depend on the training options (`make.learned`).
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
    """Whether it takes a `budget` setting (`make.planner`): scored at each budget by
    `benchmark --budgets`."""
    return getattr(self.factory, "planner", False) is True

  def make(self, problem: Any, options: EntryOptions = EntryOptions()) -> contract.Checked:
    """A fresh controller for `problem`, behind the contract's checks.

    Raises:
      EntryError: the factory raised, or returned no controller.
    """
    made_by = f"{_short(self.name)}()" if self.no_arguments else f"{_short(self.name)}(...)"
    try:
      if self.no_arguments:
        made = self.factory()
      else:
        made = self.factory(problem, options, **dict(self.settings))
    except EntryError:
      raise
    except Exception as e:
      if self.own:
        raise  # Our own refusals (a missing extra) and bugs, unchanged.
      raise contract.raised(self.name, made_by, e) from None
    controller = contract.checked_controller(self.name, made, made_by)
    return contract.Checked(controller, self.name, own=self.own)


def _short(name: str) -> str:
  return name.rpartition(":")[2] or name


def _source_hashes(module_name: str) -> dict[str, str]:
  """file -> SHA-256 of the module's source, or of its top-level package's .py files."""
  top = sys.modules.get(module_name.split(".")[0])
  paths = getattr(top, "__path__", None)
  if paths:  # A package: every .py file under it, relative to the folder holding it.
    root = pathlib.Path(list(paths)[0])
    files = sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)
    base = root.parent
  else:
    module_file = getattr(sys.modules.get(module_name), "__file__", None)
    if module_file is None:
      return {}
    files, base = [pathlib.Path(module_file)], pathlib.Path(module_file).parent
  return {p.relative_to(base).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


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


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
  return {ep.name: ep for ep in importlib.metadata.entry_points(group=GROUP)}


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
    raise EntryError(f"{name}: cannot import {module_name!r}: {e}") from None
  except Exception as e:  # The module's own code raised while it was imported.
    raise contract.raised(name, f"importing {module_name}", e) from None


def _registered_entry(name: str, point: importlib.metadata.EntryPoint) -> Entry:
  distribution = point.dist
  own = distribution is not None and distribution.name == _OWN_DISTRIBUTION
  try:
    factory = point.load()
  except (ImportError, AttributeError) as e:
    raise EntryError(f"{name}: its entry point {point.value!r} does not load: {e}") from None
  identity: dict[str, Any] = {"name": name}
  if own:
    from fqi_mujoco import __version__  # noqa: PLC0415  # The package's face: lazy.

    identity["version"] = __version__
  else:
    identity["distribution"] = (
      None if distribution is None else f"{distribution.name} {distribution.version}"
    )
    identity["source"] = _source_hashes(point.module)
  return Entry(name, factory, _no_arguments(name, factory), own, _learned(factory), identity)


def _learned(factory: Any) -> bool:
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
    return _registered_entry(name, points[name])
  if ":" not in name:
    raise ValidationError(
      f"controllers must be one of {sorted(points)} or package.module:factory, got {name!r}"
    )
  module_name, _, attribute = name.partition(":")
  module = _import(name, module_name)
  factory = getattr(module, attribute, None)
  if not callable(factory):
    raise EntryError(f"{name}: {module_name} has no callable {attribute!r}")
  identity = {"name": name, "source": _source_hashes(module_name)}
  return Entry(name, factory, _no_arguments(name, factory), False, _learned(factory), identity)


_SETTINGS = re.compile(r"^(?P<base>[^\[\]]+)\[(?P<settings>[^\[\]]*)\]$")


def split_settings(name: str) -> tuple[str, tuple[tuple[str, Any], ...]]:
  """("mpc", (("horizon_s", 2), ("noise", 0.25))) of "mpc[horizon_s=2,noise=0.25]"; a
  name without brackets has no settings.

  Raises:
    ValidationError: brackets that are not one trailing [key=value,...], a key that is
      not a Python name, or a key given twice.
  """
  if "[" not in name and "]" not in name:
    return name, ()
  found = _SETTINGS.match(name)
  if found is None:
    raise ValidationError(
      f"controllers: {name!r} is not NAME[key=value,...] (one pair of brackets, at the end)"
    )
  pairs: dict[str, Any] = {}
  for item in found["settings"].split(","):
    key, equals, text = (part.strip() for part in item.partition("="))
    if not equals or not key.isidentifier():
      raise ValidationError(f"controllers: {name!r} has {item!r}, which is not key=value")
    if key in pairs:
      raise ValidationError(f"controllers: {name!r} gives {key!r} twice")
    try:
      pairs[key] = ast.literal_eval(text)
    except (ValueError, SyntaxError):
      pairs[key] = text  # A bare word: a string (cost=reward).
  return found["base"], tuple(pairs.items())


def split_names(text: str) -> list[str]:
  """The entries of a comma-separated list whose settings hold commas of their own:
  "lqr,mpc[horizon_s=2,noise=0.25]" -> ["lqr", "mpc[horizon_s=2,noise=0.25]"]."""
  names, depth, current = [], 0, ""
  for char in text:
    depth += {"[": 1, "]": -1}.get(char, 0)
    if char == "," and depth == 0:
      names.append(current)
      current = ""
    else:
      current += char
  names.append(current)
  return [name for name in names if name]


def _with_settings(base: Entry, name: str, settings: tuple[tuple[str, Any], ...]) -> Entry:
  """The entry `base` with settings, refused where its factory cannot take them."""
  if base.no_arguments:
    raise EntryError(f"{name}: {_short(base.name)}() takes no settings")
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
  identity = {"name": name, "source": _source_hashes(module_name)}
  own = module_name.split(".")[0] == "fqi_mujoco"
  return Entry(
    name, controller, _no_arguments(name, controller), own, _learned(controller), identity
  )


def check_entries(
  names: Sequence[str], problems: Sequence[Any], options: EntryOptions = EntryOptions()
) -> None:
  """Finds each entry and makes it for each problem, so that an unknown name, a module
  that does not import, a missing extra or a factory that breaks the contract is refused
  before any work (nothing is prepared here).

  Raises:
    ValidationError, EntryError: as `entry` and `Entry.make`.
  """
  for name in names:
    found = entry(name)
    for problem in problems:
      with contract.in_context(found.name, problem.name):
        found.make(problem, options)
