"""The benchmark's entries: built-in controllers by name, and a user's by module path.

A built-in entry is made for the problem it is scored on (fuzzy Q-iteration solves that
problem's registered partition); a user's entry is `package.module:factory`, a callable
with no arguments that returns a controller (`interface.Controller`), imported as is:
nothing in the project changes to enter one. A learned entry (`sac`) also takes the
options of its training (`EntryOptions`).
"""

from collections.abc import Callable
import dataclasses
import importlib
import pathlib
import re
from typing import Any

from fqi_mujoco.algorithm.policy import PolicyKind
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.experiments.controllers import sac
from fqi_mujoco.experiments.controllers.fqi import FuzzyQIteration
from fqi_mujoco.experiments.controllers.interface import Controller
from fqi_mujoco.experiments.controllers.lqr import LQR
from fqi_mujoco.experiments.controllers.mpc import SamplingMPC
from fqi_mujoco.experiments.controllers.sac import DEFAULT_TRAIN_STEPS, SoftActorCritic
from fqi_mujoco.experiments.problems import Problem

__all__ = [
  "BUILT_IN",
  "DEFAULTS",
  "EntryOptions",
  "entry",
  "file_name",
  "LEARNED",
  "SAC_HYPERPARAMETERS",
]


def file_name(entry: str) -> str:
  """The entry's name as a file name: runs of other than [A-Za-z0-9_.-] become one "_"
  (a user's `package.module:factory` has a colon)."""
  return re.sub(r"[^A-Za-z0-9_.-]+", "_", entry)


@dataclasses.dataclass(frozen=True)
class EntryOptions:
  """What a learned entry needs beyond the problem.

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

  def model_path(self, entry: str, problem: Problem) -> pathlib.Path | None:
    """Where `entry`'s model of `problem` is saved: MODELS/ENTRY--DOMAIN-TASK.zip."""
    if self.models is None:
      return None
    return self.models / f"{entry}--{problem.domain}-{problem.task}.zip"


# The baselines' settings, each chosen by its tuning sweep on the tuning seeds
# (`experiments/tuning.py`; the tables are in the README). LQR's gain depends only on the
# ratio of Q to R: 100 times the goal's own weights' ratio was best on the arm and as good
# as any on cartpole balance and point_mass easy. MPC: a 1 s horizon over 4 knots with
# noise 0.05 of the range was best on cartpole balance and the arm, and level on swingup.
DEFAULTS: dict[str, dict[str, Any]] = {
  "lqr": {"q_scale": 10.0, "r_scale": 0.1},
  "mpc": {"samples": 32, "horizon_s": 1.0, "noise": 0.05, "knots": 4},
}

# SAC's overrides of Stable-Baselines3's defaults, per problem: the setting of its sweep
# with the best mean return on the tuning seeds (no one setting was best everywhere). gSDE
# swung pendulum up (931.7 against the defaults' 64.3) and cartpole (835.4 against 736.3);
# 10,000 random steps before learning was the only setting that reached the arm's box
# (-26.7 against -49.1). A problem not listed keeps the library's defaults.
SAC_HYPERPARAMETERS: dict[str, dict[str, Any]] = {
  "two_link_arm/stabilize": sac.WARM_UP,
  "pendulum/swingup": sac.GSDE,
  "cartpole/swingup": sac.GSDE,
}

# name -> make(problem, options) -> controller.
BUILT_IN: dict[str, Callable[[Problem, EntryOptions], Controller]] = {
  "fqi": lambda problem, _: FuzzyQIteration(problem, PolicyKind.INTERPOLATED),
  "fqi-greedy": lambda problem, _: FuzzyQIteration(problem, PolicyKind.GREEDY),
  "lqr": lambda problem, _: LQR(**DEFAULTS["lqr"]),
  "mpc": lambda problem, _: SamplingMPC(**DEFAULTS["mpc"]),
  "sac": lambda problem, options: SoftActorCritic(
    problem,
    train_steps=options.train_steps,
    seed=options.train_seed,
    hyperparameters=dict(SAC_HYPERPARAMETERS.get(problem.name, {})),
    model_path=options.model_path("sac", problem),
    train=options.train,
    log=options.log,
    reuse_from=options.reuse,
  ),
}

# The entries that learn from environment steps: their cells depend on the training budget.
LEARNED = frozenset({"sac"})


def entry(name: str, options: EntryOptions = EntryOptions()) -> Callable[[Problem], Controller]:
  """The maker of the entry `name`: a built-in, or `package.module:factory`.

  Raises:
    ValidationError: an unknown name, a module path that does not import or does not
      name a callable, or a learned entry whose optional extra is missing.
  """
  if name in BUILT_IN:
    if name == "sac":
      sac.check_available()
    make = BUILT_IN[name]
    return lambda problem: make(problem, options)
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
