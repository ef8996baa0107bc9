"""The leaderboard: every registered problem solved with its defaults and evaluated.

Problems that share the physics, the partition and the action repeat (cartpole balance
and swingup) form one cell, which builds the transitions once and recomputes only the
rewards for the others. Each cell saves its solutions (`models/DOMAIN_TASK.npz`) and scores
them by the evaluation protocol; the runner (`cells.run_cells`) keeps each result as it
finishes. Then the table, the bar chart and one short video per problem are written.
"""

from collections.abc import Callable, Sequence
import dataclasses
import enum
import pathlib
import time
from typing import Any

import numpy as np

from fqi_mujoco.algorithm import closed_loop
from fqi_mujoco.algorithm.policy import PolicyKind
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.experiments import cells, environments, evaluation, problems
from fqi_mujoco.experiments.problems import Problem
from fqi_mujoco.storage import json_file, markdown, provenance, saved_model

__all__ = ["ProblemCell", "run", "markdown_table", "quick_problem", "LEADERBOARD_JSON"]

LEADERBOARD_JSON = "leaderboard.json"
_QUICK_SIZE = 5  # Cores per dimension in --quick (a smoke run of the whole pipeline).
_VIDEO_SECONDS = 8.0
_VIDEO_FPS = 25.0  # Divides every registered model's physics rate (50 and 100 Hz).


def _jsonable(value: Any) -> Any:
  if isinstance(value, enum.Enum):
    return value.value
  if isinstance(value, (tuple, list)):
    return [_jsonable(v) for v in value]
  if isinstance(value, float) and not np.isfinite(value):
    return str(value)
  return value


def _settings_of(problem: Problem) -> dict[str, Any]:
  return {f.name: _jsonable(getattr(problem, f.name)) for f in dataclasses.fields(problem)}


def _share_key(problem: Problem) -> tuple[Any, ...]:
  """Problems with equal keys share every transition (not the rewards)."""
  return (
    problem.domain,
    problem.sizes,
    problem.velocity_bounds,
    problem.spacing,
    problem.position_bounds,
    problem.cores,
    problem.action_levels,
    problem.action_repeat,
    problem.task_kwargs,
  )


def quick_problem(problem: Problem) -> Problem:
  """A seconds-long version of a problem: 5 cores a dimension, the same everything else."""
  return problem.with_overrides(sizes=[_QUICK_SIZE] * len(problem.sizes), max_iterations=300)


@dataclasses.dataclass(frozen=True)
class ProblemCell:
  """One or more problems that share a model, solved and scored.

  Attributes:
    problems: sharing physics, partition and action repeat (the first builds the model).
    episodes, seed: the evaluation protocol.
    models_dir: where the solutions are saved (shared storage on a multi-machine cluster).
  """

  problems: tuple[Problem, ...]
  episodes: int
  seed: int
  models_dir: str

  @property
  def key(self) -> str:
    first = self.problems[0]
    return f"{first.domain}-" + "+".join(p.task for p in self.problems)

  def settings(self) -> dict[str, Any]:
    return {
      "problems": [_settings_of(p) for p in self.problems],
      "episodes": self.episodes,
      "seed": self.seed,
    }

  def run(self, log: Callable[[str], object] = lambda _: None) -> dict[str, Any]:
    rows, model = [], None
    for problem in self.problems:
      log(f"solving {problem.name}")
      start = time.perf_counter()
      solved = problems.solve(problem, model=model)
      reused = model is not None
      model = solved.model
      path = pathlib.Path(self.models_dir) / f"{problem.domain}_{problem.task}.npz"
      solved.save(path)
      log(f"evaluating {problem.name}: {self.episodes} episodes")
      scored = evaluation.evaluate(saved_model.load(path), episodes=self.episodes, seed=self.seed)
      rows.append(
        {
          "problem": problem.name,
          "domain": problem.domain,
          "task": problem.task,
          "sets": solved.model.n_sets,
          "actions": solved.model.n_actions,
          "action_repeat": problem.action_repeat,
          "gamma": problem.gamma,
          "model_reused": reused,
          "build_seconds": solved.build_seconds,
          "solve_seconds": solved.solve_seconds,
          "seconds": time.perf_counter() - start,
          "iterations": solved.result.iterations,
          "converged": solved.result.converged,
          "clipped": dict(
            zip(
              [d.name for d in solved.model.partition.dimensions],
              [float(c) for c in solved.model.clipped],
              strict=True,
            )
          )
          if solved.model.clipped is not None
          else {},
          "target": problem.target,
          "model_file": f"models/{path.name}",
          **scored.as_dict(),
        }
      )
    return {"rows": rows}


def _cells(
  chosen: Sequence[Problem], episodes: int, seed: int, models_dir: pathlib.Path
) -> list[ProblemCell]:
  groups: dict[tuple[Any, ...], list[Problem]] = {}
  for problem in chosen:
    groups.setdefault(_share_key(problem), []).append(problem)
  return [ProblemCell(tuple(group), episodes, seed, str(models_dir)) for group in groups.values()]


_HEADER = (  # The markdown table's header row.
  "problem | sets | actions | build s | solve s | iterations"
  " | interpolated mean / min | greedy mean / min | target"
)


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
  """The leaderboard as a markdown table."""
  cells = []
  for r in rows:
    p = r["policies"]
    cells.append(
      (
        r["problem"],
        f"{r['sets']:,}",
        r["actions"],
        f"{r['build_seconds']:.1f}" + (" (model reused)" if r["model_reused"] else ""),
        f"{r['solve_seconds']:.1f}",
        r["iterations"],
        f"{p['interpolated']['mean']:.1f} / {p['interpolated']['min']:.1f}",
        f"{p['greedy']['mean']:.1f} / {p['greedy']['min']:.1f}",
        "paper's setup" if r["target"] is None else f">= {r['target']:g}",
      )
    )
  return markdown.table(_HEADER, cells)


def _video(row: dict[str, Any], out: pathlib.Path, seed: int) -> pathlib.Path:
  """One episode of the interpolated policy, its first seconds, from the task's own start."""
  from fqi_mujoco.rendering import video  # noqa: PLC0415  # Loads GL: only when filming.

  saved = saved_model.load(out / row["model_file"])
  env = environments.load(
    saved.domain, saved.task, task_kwargs={**saved.task_kwargs, "random": seed}
  )
  trajectory = closed_loop.episode(env, saved.policy(PolicyKind.INTERPOLATED).bound_to(env))
  trajectory = trajectory.head(_VIDEO_SECONDS)
  settings = video.VideoSettings(width=320, height=240, fps=_VIDEO_FPS)
  path = out / "videos" / f"{saved.domain}_{saved.task}.mp4"
  return video.render_trajectory(env, trajectory, path, settings)


def run(
  out: pathlib.Path,
  *,
  chosen: Sequence[Problem] | None = None,
  episodes: int = 10,
  seed: int = 0,
  videos: bool = True,
  engine: str = "local",
  ray_address: str | None = None,
  log: Callable[[str], object] = lambda _: None,
) -> dict[str, Any]:
  """Solves and scores each problem (default: all registered) and writes the leaderboard.

  Writes into `out`: leaderboard.json, leaderboard.md, returns.png, models/*.npz,
  videos/*.mp4 (unless videos is False) and cells/ (each cell's kept result).

  Raises:
    ValidationError: bad arguments, or a problem too large for this machine.
  """
  chosen = list(problems.PROBLEMS.values()) if chosen is None else list(chosen)
  if not chosen:
    raise ValidationError("there must be at least one problem")
  models_dir = out / "models"
  models_dir.mkdir(parents=True, exist_ok=True)
  results = cells.run_cells(
    _cells(chosen, episodes, seed, models_dir),
    store=out / "cells",
    engine=engine,
    ray_address=ray_address,
    log=log,
  )
  by_name = {row["problem"]: row for result in results for row in result["rows"]}
  rows = [by_name[p.name] for p in chosen]
  payload = {
    "episodes": episodes,
    "seeds": list(range(seed, seed + episodes)),
    "rows": rows,
    "versions": provenance.versions(),
  }
  json_file.write_json(out / LEADERBOARD_JSON, payload)
  table = markdown_table(rows)
  json_file.write_text(out / "leaderboard.md", table)
  from fqi_mujoco.rendering import figures  # noqa: PLC0415

  figures.returns_figure(rows, out / "returns.png", episodes=episodes)
  if videos:
    for row in rows:
      log(f"video: {row['problem']}")
      _video(row, out, seed)
  return payload
