"""The benchmark's entries: built-in controllers by name, and a user's by module path.

A built-in entry is made for the problem it is scored on (fuzzy Q-iteration solves that
problem's registered partition); a user's entry is `package.module:factory`, a callable
with no arguments that returns a controller (`interface.Controller`), imported as is:
nothing in the project changes to enter one.
"""

from collections.abc import Callable
import importlib

from fqi_mujoco.algorithm.policy import PolicyKind
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.experiments.controllers.fqi import FuzzyQIteration
from fqi_mujoco.experiments.controllers.interface import Controller
from fqi_mujoco.experiments.controllers.lqr import LQR
from fqi_mujoco.experiments.controllers.mpc import SamplingMPC
from fqi_mujoco.experiments.problems import Problem

__all__ = ["BUILT_IN", "entry"]

# name -> make(problem) -> controller.
BUILT_IN: dict[str, Callable[[Problem], Controller]] = {
  "fqi": lambda problem: FuzzyQIteration(problem, PolicyKind.INTERPOLATED),
  "fqi-greedy": lambda problem: FuzzyQIteration(problem, PolicyKind.GREEDY),
  "lqr": lambda problem: LQR(),
  "mpc": lambda problem: SamplingMPC(),
}


def entry(name: str) -> Callable[[Problem], Controller]:
  """The maker of the entry `name`: a built-in, or `package.module:factory`.

  Raises:
    ValidationError: an unknown name, or a module path that does not import or does not
      name a callable.
  """
  if name in BUILT_IN:
    return BUILT_IN[name]
  if ":" not in name:
    raise ValidationError(
      f"--controllers entries must be one of {sorted(BUILT_IN)} or package.module:factory, "
      f"got {name!r}"
    )
  module_name, _, attribute = name.partition(":")
  try:
    module = importlib.import_module(module_name)
  except ImportError as e:
    raise ValidationError(f"--controllers {name}: cannot import {module_name!r}: {e}") from None
  factory = getattr(module, attribute, None)
  if not callable(factory):
    raise ValidationError(f"--controllers {name}: {module_name} has no callable {attribute!r}")
  return lambda problem: factory()
