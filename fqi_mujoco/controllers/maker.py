"""A built-in entry's maker, with what it declares: its settings type and its capabilities.

A user's entry is any `make(problem, options)` (`interface.Factory`). A built-in one is a
`Maker`: the same call, plus the facts the studies read as fields, not as function
attributes or error text:
- `settings`: a frozen dataclass of everything the entry can be told. Its defaults are the
  entry's; a problem's preset for the entry and the `[key=value]` settings given
  override them, in that order, by `dataclasses.replace`; an unknown key is refused by
  the type, naming the settings it has; the report is `dataclasses.asdict`;
- `learned`: its results depend on the training options (a budget, a seed);
- `planner`: it takes a `budget` setting, physics steps per control step (`benchmark
  --budgets` scores it at each).
"""

from collections.abc import Callable
import dataclasses
from typing import TYPE_CHECKING, Any

from fqi_mujoco.controllers.interface import Controller, EntryOptions
from fqi_mujoco.errors import ValidationError

if TYPE_CHECKING:  # Only for the annotation: problems import nothing from here.
  from fqi_mujoco.problems import Problem

__all__ = ["Maker", "settings_of"]


def settings_of(cls: type, defaults: Any, name: str, *layers: dict[str, Any]) -> Any:
  """`defaults` with each layer's keys replaced in turn (a preset, then the given ones).

  Raises:
    ValidationError: a key the settings type does not have, naming those it has; or a
      value its own checks refuse.
  """
  known = [f.name for f in dataclasses.fields(cls)]
  settings = defaults
  for layer in layers:
    unknown = sorted(set(layer) - set(known))
    if unknown:
      raise ValidationError(f"{name} takes no setting {unknown[0]!r}; its settings: {known}")
    settings = dataclasses.replace(settings, **layer)
  return settings


@dataclasses.dataclass(frozen=True)
class Maker:
  """A built-in entry's maker: `maker(problem, options, **given)` -> a controller.

  Attributes:
    name: the entry's registered name, whose preset a problem gives (`Problem.preset`).
    build: build(problem, options, settings) -> the controller, settings an instance of
      `settings` with the preset and the given keys applied.
    settings: the frozen dataclass of its settings (one with no fields for an entry with
      none).
    learned: its results depend on the training options.
    planner: it takes a `budget` setting (physics steps per control step).
  """

  name: str
  build: Callable[["Problem", EntryOptions, Any], Controller]
  settings: type
  learned: bool = False
  planner: bool = False

  def __post_init__(self) -> None:
    if not dataclasses.is_dataclass(self.settings):
      raise ValidationError(f"{self.name}: settings must be a dataclass, got {self.settings!r}")
    if self.planner and "budget" not in self.keys():
      raise ValidationError(f"{self.name}: a planner's settings must have a budget")

  def keys(self) -> list[str]:
    """The names of its settings, in their declared order."""
    return [f.name for f in dataclasses.fields(self.settings)]

  def check(self, given: dict[str, Any]) -> None:
    """Refuses a setting the entry does not have (before any problem is known).

    Raises:
      ValidationError: an unknown key, naming the settings it has.
    """
    settings_of(self.settings, self.settings(), self.name, given)

  def resolve(self, problem: "Problem", given: dict[str, Any]) -> Any:
    """Its settings on `problem`: the defaults, the problem's preset, then `given`."""
    return settings_of(self.settings, self.settings(), self.name, problem.preset(self.name), given)

  def __call__(self, problem: "Problem", options: EntryOptions, **given: Any) -> Controller:
    return self.build(problem, options, self.resolve(problem, given))
