"""The benchmark's entries: built-in controllers by name, and a user's by module path.

A built-in entry is made for the problem it is scored on (fuzzy Q-iteration solves that
problem's registered partition); a user's entry is `package.module:factory`, a callable
with no arguments that returns a controller (`interface.Controller`), imported as is:
nothing in the project changes to enter one.
"""

from collections.abc import Callable
import importlib
from typing import Any

from fqi_mujoco.algorithm.policy import PolicyKind
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.experiments.controllers.fqi import FuzzyQIteration
from fqi_mujoco.experiments.controllers.interface import Controller
from fqi_mujoco.experiments.controllers.lqr import LQR
from fqi_mujoco.experiments.controllers.mpc import SamplingMPC
from fqi_mujoco.experiments.problems import Problem

__all__ = ["BUILT_IN", "DEFAULTS", "entry"]

# The baselines' settings, each chosen by its tuning sweep on the tuning seeds
# (`experiments/tuning.py`; the tables are in the README). LQR's gain depends only on the
# ratio of Q to R: 100 times the goal's own weights' ratio was best on the arm and as good
# as any on cartpole balance and point_mass easy. MPC: a 1 s horizon over 4 knots with
# noise 0.05 of the range was best on cartpole balance and the arm, and level on swingup.
DEFAULTS: dict[str, dict[str, Any]] = {
  "lqr": {"q_scale": 10.0, "r_scale": 0.1},
  "mpc": {"samples": 32, "horizon_s": 1.0, "noise": 0.05, "knots": 4},
}

# name -> make(problem) -> controller.
BUILT_IN: dict[str, Callable[[Problem], Controller]] = {
  "fqi": lambda problem: FuzzyQIteration(problem, PolicyKind.INTERPOLATED),
  "fqi-greedy": lambda problem: FuzzyQIteration(problem, PolicyKind.GREEDY),
  "lqr": lambda problem: LQR(**DEFAULTS["lqr"]),
  "mpc": lambda problem: SamplingMPC(**DEFAULTS["mpc"]),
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
