"""Solving a problem: its environment, the model built from it, and the problem's solver.

The registry of problems (`problems`) says what to solve; this is the one pipeline that
solves it, for the command line's `solve`, the leaderboard's cells and the benchmark's
fuzzy Q-iteration entries.
"""

from collections.abc import Callable
import dataclasses
import json
import os
import pathlib
import time

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm import builder, fuzzy_model, q_iteration, relabel
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.problems import Problem
from fqi_mujoco.storage import saved_model

__all__ = ["Solved", "fixed_point", "solve"]


@dataclasses.dataclass(frozen=True, eq=False)
class Solved:
  """A problem solved: its environment, partition, model and solver result, with timings."""

  problem: Problem
  env: control.Environment
  model: fuzzy_model.FuzzyModel
  result: q_iteration.QIterationResult
  build_seconds: float
  solve_seconds: float

  def save(self, path: str | os.PathLike[str]) -> pathlib.Path:
    """Writes the solution as a saved model (`storage.saved_model`) for its own task."""
    return saved_model.save_result(
      path,
      self.result,
      self.model,
      domain=self.problem.domain,
      task=self.problem.task,
      task_kwargs=dict(self.problem.task_kwargs),
      env=self.env,
    )


def solve(
  problem: Problem,
  *,
  progress: Callable[[str, int, int | None], object] = lambda *_: None,
  model: fuzzy_model.FuzzyModel | None = None,
  env: control.Environment | None = None,
) -> Solved:
  """Builds the problem's model (unless given one) and solves it with its solver.

  Args:
    problem: what to solve.
    progress: called as progress(stage, done, total or None).
    model: a model built for the same physics, partition and action repeat (another task
      of the same domain): its transitions are kept and only its rewards recomputed (a
      factored one, which keeps no next states, is built again instead).
    env: the problem's environment to build on (default a fresh `problem.environment()`),
      e.g. the nominal environment a benchmark entry is prepared on.
  """
  env = problem.environment() if env is None else env
  start = time.perf_counter()
  rewards = problem.batch_rewards(env)
  if model is not None and model.next_states is None:
    model = None  # A factored model keeps no next states to relabel: this one is built.
  if model is None:
    partition, actions = problem.partition(env), problem.actions(env)
    model = builder.build_model(
      env,
      partition,
      actions,
      action_repeat=problem.action_repeat,
      rewards=rewards,
      # The factored layout where the CSR model would crowd this machine's memory.
      layout=builder.choose_layout(partition.n_sets, len(actions), partition.ndim),
      progress=lambda d, n: progress("model", d, n),
    )
  else:
    model = relabel.relabel_rewards(model, env, rewards=rewards)
  build = time.perf_counter() - start
  result = q_iteration.q_iteration(
    model,
    algorithm=problem.algorithm,
    gamma=problem.gamma,
    eps=problem.eps,
    max_iterations=problem.max_iterations,
    callback=lambda l, _: progress(problem.algorithm.value, l, None),
  )
  return Solved(problem, env, model, result, build, result.solve_seconds)


@dataclasses.dataclass(frozen=True, eq=False)
class FixedPoint:
  """A problem's theta* on its partition, and what solving it took.

  Attributes:
    partition, theta, actions: the solution (`Solved.model`'s, `Solved.result.theta`).
    offline_s: its build and solve, wall seconds.
    offline_transitions: simulator transitions (control periods) its model simulated.
  """

  partition: ProductPartition
  theta: np.ndarray
  actions: np.ndarray
  offline_s: float
  offline_transitions: int


_FIXED_POINTS: dict[str, FixedPoint] = {}


def fixed_point(problem: Problem) -> tuple[FixedPoint, bool]:
  """(the problem's theta*, whether it was solved by this call): solved once per process.

  Keyed on every field of the problem (`Problem.settings`); within one process the code
  and the libraries are fixed, so that is everything that decides it. Only the solution
  is kept (theta, not the model's transitions).
  """
  key = json.dumps(problem.settings(), sort_keys=True, default=str)
  found = _FIXED_POINTS.get(key)
  if found is not None:
    return found, False
  solved = solve(problem)
  _FIXED_POINTS[key] = FixedPoint(
    partition=solved.model.partition,
    theta=solved.result.theta,
    actions=solved.model.actions,
    offline_s=solved.build_seconds + solved.solve_seconds,
    offline_transitions=solved.model.n_transitions * problem.action_repeat,
  )
  return _FIXED_POINTS[key], True
