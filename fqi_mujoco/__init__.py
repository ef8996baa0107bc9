"""fqi-mujoco: fuzzy Q-iteration (Busoniu et al., FUZZ-IEEE 2007) on MuJoCo and dm_control.

The package's face is the handful of names a user needs, importable from here:

  import fqi_mujoco as fqi
  partition = fqi.partition_from_physics(env.physics, sizes=(41, 41), velocity_bounds=12.0)
  model = fqi.build_model(env, partition, fqi.bound_levels(env.action_spec()))
  result = fqi.serial_q_iteration(model, gamma=0.99)
  policy = fqi.InterpolatedPolicy(partition, result.theta, model.actions).bound_to(env)

and what a user needs to write and score a benchmark entry of their own:

  row, _ = fqi.score(make, fqi.problem("cartpole/balance"), episodes=2)
  # make() -> a fqi.Controller, whose prepare(env) returns a fqi.Preparation (or None)

Each name is imported on first use (PEP 562), so `import fqi_mujoco` stays cheap for the
command line, which needs only a few of them. Importing it changes nothing outside the
package: no environment variable (the command line chooses its OpenGL backend itself; a
program of yours on a machine without a display sets MUJOCO_GL=egl, as for dm_control),
and no import hook. Where Gymnasium is loaded already, as
`gymnasium.make("fqi_mujoco:fqi_mujoco/TwoLinkArm-v0")` loads it before it imports this
package, the tasks' Gymnasium ids are registered (`fqi_mujoco.gymnasium_envs`).
"""

import importlib
import importlib.metadata
import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # What the lazy names below are, for type checkers and editors.
  from fqi_mujoco.algorithm.actions import action_grid, bound_levels
  from fqi_mujoco.algorithm.builder import build_model
  from fqi_mujoco.algorithm.fuzzy_model import FuzzyModel
  from fqi_mujoco.algorithm.partition import ProductPartition, TriangularPartition
  from fqi_mujoco.algorithm.physics_partition import Spacing, partition_from_physics
  from fqi_mujoco.algorithm.policy import GreedyPolicy, InterpolatedPolicy
  from fqi_mujoco.algorithm.q_iteration import parallel_q_iteration, serial_q_iteration
  from fqi_mujoco.controllers.interface import (
    Controller,
    EntryOptions,
    Preparation,
  )
  from fqi_mujoco.errors import EntryError, ValidationError
  from fqi_mujoco.problems import Problem
  from fqi_mujoco.problems import named as problem
  from fqi_mujoco.problems import names as problem_names
  from fqi_mujoco.scoring.score import score
  from fqi_mujoco.storage.saved_model import load, save, save_result
  from fqi_mujoco.studies.evaluation import evaluate
  from fqi_mujoco.tasks import load as load_task

from fqi_mujoco.storage.provenance import project_version  # Light: metadata.

__version__ = project_version()  # The one home: pyproject.toml.

# name -> the module that defines it.
_FACE = {
  "load_task": "fqi_mujoco.tasks",
  "ProductPartition": "fqi_mujoco.algorithm.partition",
  "TriangularPartition": "fqi_mujoco.algorithm.partition",
  "partition_from_physics": "fqi_mujoco.algorithm.physics_partition",
  "Spacing": "fqi_mujoco.algorithm.physics_partition",
  "bound_levels": "fqi_mujoco.algorithm.actions",
  "action_grid": "fqi_mujoco.algorithm.actions",
  "build_model": "fqi_mujoco.algorithm.builder",
  "FuzzyModel": "fqi_mujoco.algorithm.fuzzy_model",
  "serial_q_iteration": "fqi_mujoco.algorithm.q_iteration",
  "parallel_q_iteration": "fqi_mujoco.algorithm.q_iteration",
  "InterpolatedPolicy": "fqi_mujoco.algorithm.policy",
  "GreedyPolicy": "fqi_mujoco.algorithm.policy",
  "save": "fqi_mujoco.storage.saved_model",
  "save_result": "fqi_mujoco.storage.saved_model",
  "load": "fqi_mujoco.storage.saved_model",
  "evaluate": "fqi_mujoco.studies.evaluation",
  "ValidationError": "fqi_mujoco.errors",
  "EntryError": "fqi_mujoco.errors",
  "Controller": "fqi_mujoco.controllers.interface",
  "Preparation": "fqi_mujoco.controllers.interface",
  "EntryOptions": "fqi_mujoco.controllers.interface",
  "score": "fqi_mujoco.scoring.score",
  "Problem": "fqi_mujoco.problems",
  "problem": "fqi_mujoco.problems",
  "problem_names": "fqi_mujoco.problems",
}
# Names the face gives another name: tasks.load, named apart from saved_model.load; a
# problem by its name.
_RENAMED = {"load_task": "load", "problem": "named", "problem_names": "names"}

__all__ = [  # The face; a test checks it is exactly _FACE.
  "Controller",
  "EntryError",
  "EntryOptions",
  "FuzzyModel",
  "GreedyPolicy",
  "InterpolatedPolicy",
  "Preparation",
  "Problem",
  "ProductPartition",
  "Spacing",
  "TriangularPartition",
  "ValidationError",
  "action_grid",
  "bound_levels",
  "build_model",
  "evaluate",
  "load",
  "load_task",
  "parallel_q_iteration",
  "partition_from_physics",
  "problem",
  "problem_names",
  "save",
  "save_result",
  "score",
  "serial_q_iteration",
]


def __getattr__(name: str) -> Any:
  if name not in _FACE:
    raise AttributeError(f"module 'fqi_mujoco' has no attribute {name!r}")
  value = getattr(importlib.import_module(_FACE[name]), _RENAMED.get(name, name))
  globals()[name] = value  # Later look-ups skip this function.
  return value


def __dir__() -> list[str]:
  return sorted([*globals(), *_FACE])


if "gymnasium" in sys.modules:  # `gymnasium.make("fqi_mujoco:ID")` imports us to register ID.
  importlib.import_module("fqi_mujoco.gymnasium_envs")
