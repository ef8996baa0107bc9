"""The leaderboard: every registered problem solved with its defaults and evaluated.

Problems that share the physics, the partition and the action repeat (cartpole balance
and swingup) form one cell, which builds the transitions once and recomputes only the
rewards for the others. Each cell saves its solutions (`models/DOMAIN_TASK.npz`) and scores
them by the evaluation protocol; the runner (`cells.run_cells`) keeps each result as it
finishes, with the SHA-256 of its models. Then the table, the bar chart and one short video
per problem are written, and the folder is committed whole (`storage.results_dir`, resumable:
a killed run resumes from its finished cells; leaderboard.json lists every file).
"""

from collections.abc import Callable, Sequence
import dataclasses
import pathlib
import time
from typing import Any

from fqi_mujoco.algorithm import closed_loop
from fqi_mujoco.algorithm.policy import PolicyKind
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem, environments, registered, solving
from fqi_mujoco.runner import cells
from fqi_mujoco.storage import atomic, markdown, provenance, saved_model
from fqi_mujoco.storage.results_dir import ResultsDirectory
from fqi_mujoco.studies import evaluation

__all__ = ["run"]

LEADERBOARD_JSON = "leaderboard.json"
_QUICK_SIZE = 5  # Cores per dimension in --quick (a smoke run of the whole pipeline).
_VIDEO_SECONDS = 8.0
_VIDEO_FPS = 25.0  # Divides every registered model's physics rate (50 and 100 Hz).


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
    root: the run's folder; solutions are saved in root/models (shared storage on a
      multi-machine cluster).
  """

  problems: tuple[Problem, ...]
  episodes: int
  seed: int
  root: str

  @property
  def key(self) -> str:
    first = self.problems[0]
    return f"{first.domain}-" + "+".join(p.task for p in self.problems)

  def settings(self) -> dict[str, Any]:
    return {
      "problems": [p.settings() for p in self.problems],
      "episodes": self.episodes,
      "seed": self.seed,
    }

  def run(self, log: Callable[[str], object] = lambda _: None) -> dict[str, Any]:
    rows, model = [], None
    for problem in self.problems:
      log(f"solving {problem.name}")
      start = time.perf_counter()
      solved = solving.solve(problem, model=model)
      reused = model is not None
      model = solved.model
      model_file = f"models/{problem.domain}_{problem.task}.npz"
      path = pathlib.Path(self.root) / model_file
      path.parent.mkdir(parents=True, exist_ok=True)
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
          "model_file": model_file,
          **scored.as_dict(),
        }
      )
    return {"rows": rows, cells.OUTPUTS: [row["model_file"] for row in rows]}


def _cells(
  problems: Sequence[Problem], episodes: int, seed: int, root: pathlib.Path
) -> list[ProblemCell]:
  groups: dict[tuple[Any, ...], list[Problem]] = {}
  for problem in problems:
    groups.setdefault(_share_key(problem), []).append(problem)
  return [ProblemCell(tuple(group), episodes, seed, str(root)) for group in groups.values()]


_HEADER = (  # The markdown table's header row.
  "problem | sets | actions | build s | solve s | iterations"
  " | interpolated mean / min | greedy mean / min | target"
)


def _verdict(target: float | None, mean: float) -> str:
  """The target and whether the interpolated policy's mean meets it."""
  if target is None:
    return "paper's setup"
  return f">= {target:g} ({'met' if mean >= target else '**missed**'})"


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
        _verdict(r["target"], p["interpolated"]["mean"]),
      )
    )
  return markdown.table(_HEADER, cells)


def _video(row: dict[str, Any], results: ResultsDirectory, seed: int) -> pathlib.Path:
  """One episode of the interpolated policy, its first seconds, from the task's own start."""
  from fqi_mujoco.rendering import video  # noqa: PLC0415  # Loads GL: only when filming.

  saved = saved_model.load(results.root / row["model_file"])
  env = environments.load(
    saved.domain, saved.task, task_kwargs={**saved.task_kwargs, "random": seed}
  )
  trajectory = closed_loop.episode(env, saved.policy(PolicyKind.INTERPOLATED).bound_to(env))
  trajectory = trajectory.head(_VIDEO_SECONDS)
  settings = video.VideoSettings(width=320, height=240, fps=_VIDEO_FPS)
  path = results.path(f"videos/{saved.domain}_{saved.task}.mp4")
  return video.render_trajectory(env, trajectory, path, settings)


def run(
  out: pathlib.Path,
  *,
  problems: Sequence[Problem] | None = None,
  episodes: int = 10,
  seed: int = 0,
  videos: bool = True,
  runner: cells.Runner = cells.Runner(),
) -> dict[str, Any]:
  """Solves and scores each problem (default: all registered) and writes the leaderboard.

  Writes into `out`, as one whole run: leaderboard.json (the manifest), leaderboard.md,
  returns.png, models/*.npz, videos/*.mp4 (unless videos is False) and cells/ (each
  cell's kept result).

  Raises:
    ValidationError: bad arguments, a problem listed twice,
      a problem too large for this machine, or a folder another run is writing into.
  """
  problems = registered() if problems is None else list(problems)
  if not problems:
    raise ValidationError("there must be at least one problem")
  names = [p.name for p in problems]
  twice = sorted({n for n in names if names.count(n) > 1})
  if twice:
    raise ValidationError(f"problems must be listed once each, got {', '.join(twice)} twice")
  evaluation.check_protocol(episodes=episodes, seed=seed)
  runner.check()
  with ResultsDirectory(out, manifest=LEADERBOARD_JSON, resumable=True) as results:
    root = results.root
    grid = _cells(problems, episodes, seed, root)
    outcome = runner.run(grid, store=root / "cells", root=root)
    for result, cell in zip(outcome, grid, strict=True):
      results.add(f"cells/{cell.key}", root / "cells" / f"{cell.key}.json")
      for name in result[cells.OUTPUTS]:
        results.add(name, root / name)
    by_name = {row["problem"]: row for result in outcome for row in result["rows"]}
    rows = [by_name[name] for name in names]
    payload = {
      "episodes": episodes,
      "seeds": list(range(seed, seed + episodes)),
      "rows": rows,
      **provenance.record(),
    }
    atomic.write_text(results.path("leaderboard.md"), markdown_table(rows))
    results.add("table", results.path("leaderboard.md"))
    from fqi_mujoco.rendering import charts  # noqa: PLC0415

    charts.returns_figure(rows, results.path("returns.png"), episodes=episodes)
    results.add("returns_figure", results.path("returns.png"))
    if videos:
      for row in rows:
        runner.log(f"video: {row['problem']}")
        results.add(f"videos/{row['problem']}", _video(row, results, seed))
    results.commit(payload)
  return {**payload, "files": results.files}
