"""The controllers benchmark: every entry scored on every problem by one protocol.

A grid of cells, one per (entry, problem), run by the shared cell runner (`cells`), locally
or on Ray, resumable: each cell prepares a fresh controller on the problem's nominal
environment, scores it (`scoring`) and keeps its first episode's trajectory for the video.
Then the table, two plots (each entry's interquartile mean with its interval per problem;
return against compute), one video per cell and an offline page (`index.html`) are written,
and the folder is committed whole (`storage.results_dir`: benchmark.json is the manifest).

With `budgets`, each planner entry (`mpc`, `cem`, `ilqg`: `Entry.planner`) is also scored
at each budget of physics steps per control step (`mpc[budget=4000]`), and a plot draws
return against budget. With `real_time`, the plant does not wait for the controller
(`scoring`); the rows record the real-time factor and the missed deadlines (or, for the
real-time agent, the replans a second and the plan's age), and the manifest names the
machine they were measured on.
"""

from collections.abc import Callable, Sequence
import dataclasses
import pathlib
from typing import Any

from dm_control.rl import control

from fqi_mujoco import validation
from fqi_mujoco.controllers import (
  DEFAULT_TRAIN_STEPS,
  Entry,
  EntryOptions,
  as_entry,
  check_entries,
  file_name,
  watchdog,
)
from fqi_mujoco.controllers.contract import in_context
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem
from fqi_mujoco.rendering.video_settings import VideoSettings
from fqi_mujoco.runner import cells
from fqi_mujoco.scoring import score as scoring
from fqi_mujoco.storage import atomic, provenance, trajectory_files
from fqi_mujoco.storage.results_dir import ResultsDirectory
from fqi_mujoco.studies import evaluation
from fqi_mujoco.studies.benchmark import aggregate, tables
from fqi_mujoco.studies.benchmark import budgets as budgets_lib
from fqi_mujoco.studies.benchmark.tables import markdown_report, markdown_table

__all__ = [
  "run",
  "markdown_report",
  "markdown_table",
  "BENCHMARK_JSON",
  "cell_key",
  "trajectory_path",
]

BENCHMARK_JSON = "benchmark.json"
# The entries run when none are named: every built-in that needs no optional extra.
DEFAULT_CONTROLLERS = ("fqi", "fqi-greedy", "lqr", "mpc")
# Each cell's first episode is kept and filmed up to here: the arm's whole 10 s episode,
# its final second (the success window) included.
_VIDEO_SECONDS = 10.0


def cell_key(controller: str, problem_name: str, train_seed: int | None = None) -> str:
  """The file-name-safe key of an entry's cell on a problem ("domain/task"), with its
  training seed for a learned entry (which has a cell per seed), None for the others."""
  seed = "" if train_seed is None else f"-seed{train_seed}"
  return f"{file_name(controller)}{seed}--{problem_name.replace('/', '-')}"


def trajectory_path(key: str) -> str:
  """Where, in a results folder, a cell keeps its first episode's trajectory (10 s of it)."""
  return f"trajectories/{key}.npz"


# A cell's real-time setting: the hold mode's as it was before the agent (its cells kept).
_REAL_TIME_KEYS: dict[str, dict[str, Any]] = {
  "off": {},
  "hold": {"real_time": True},
  "agent": {"real_time": "agent"},
}


@dataclasses.dataclass(frozen=True)
class EntryCell:
  """One entry on one problem. The entry travels resolved (it pickles for Ray: its factory
  by reference), so no cell finds it again by name."""

  entry: Entry
  problem: Problem
  episodes: int
  seed: int
  starts: int | None
  root: str
  train_steps: int = DEFAULT_TRAIN_STEPS
  train_seed: int = 0
  # Where trained models may be reused from: not a setting, since a reused model was
  # trained with the same settings (its record is checked) and training is seeded.
  reuse: str | None = None
  real_time: bool | str = False  # `scoring.real_time_mode`'s values.
  # A control step's call running longer is ended as the entry's error: not a setting,
  # since it decides no result (a cell that times out keeps none).
  call_timeout_s: float | None = None

  @property
  def controller(self) -> str:
    """The entry's name, as the rows and tables write it."""
    return self.entry.name

  @property
  def key(self) -> str:
    # A learned entry has a cell per training seed; the others, whose results no seed
    # decides, one.
    return cell_key(
      self.controller, self.problem.name, self.train_seed if self.entry.learned else None
    )

  def settings(self) -> dict[str, Any]:
    entry = self.entry
    return {
      "controller": self.controller,
      # What decides the entry's results: its code's version or source (`entries`).
      "entry": entry.identity,
      "problem": self.problem.settings(),
      "episodes": self.episodes,
      "seed": self.seed,
      "starts": self.starts,
      # Only a learned entry's result depends on the budget; the others' cells are kept.
      **({"train_steps": self.train_steps, "train_seed": self.train_seed} if entry.learned else {}),
      **_REAL_TIME_KEYS[scoring.real_time_mode(self.real_time)],
    }

  def run(self, log: Callable[[str], object] = lambda _: None) -> dict[str, Any]:
    log(f"preparing {self.controller} on {self.problem.name}")
    root = pathlib.Path(self.root)
    options = EntryOptions(
      self.train_steps,
      models=root / "models",
      train_seed=self.train_seed,
      log=log,
      reuse=None if self.reuse is None else pathlib.Path(self.reuse),
    )
    entry = self.entry
    with in_context(entry.name, self.problem.name):
      made = entry.make(self.problem, options, call_timeout_s=self.call_timeout_s)
    row, first = scoring.score_controller(
      made,
      self.problem,
      episodes=self.episodes,
      seed=self.seed,
      starts=self.starts,
      real_time=self.real_time,
    )
    if "budget" in entry.given:
      # The line is the entry it was made from, settings and all: "mpc" and "mpc[noise=0.1]"
      # at the same budgets are two planners.
      row["planner"], row["budget"] = entry.unbudgeted_name, entry.given["budget"]
    trajectory_file = trajectory_path(self.key)
    path = root / trajectory_file
    path.parent.mkdir(parents=True, exist_ok=True)
    trajectory_files.save(path, first.head(_VIDEO_SECONDS))
    # A learned entry's saved model and its record, and its learning curve for the plot.
    prepared = made.preparation
    assert prepared is not None  # score_controller prepared it.
    files = [str(pathlib.Path(f).relative_to(root)) for f in prepared.files]
    if prepared.curve is not None:
      row["learning_curve"] = dataclasses.asdict(prepared.curve.thinned())
    if entry.learned:
      row["train_seed"] = self.train_seed
    return {
      "row": {"controller": self.controller, **row},
      cells.OUTPUTS: [trajectory_file, *files],
    }


def _video(cell: EntryCell, results: ResultsDirectory) -> pathlib.Path:
  from fqi_mujoco.rendering import video  # noqa: PLC0415  # Loads GL: only when filming.

  trajectory = trajectory_files.load(results.root / trajectory_path(cell.key))
  env = cell.problem.environment()
  path = results.path(f"videos/{cell.key}.mp4")
  return video.render_trajectory(env, trajectory, path, video_settings(env))


def video_settings(env: control.Environment) -> VideoSettings:
  """A cell's video: 320 x 240, a frame every control step or every few (at most 30 fps),
  so that a frame falls on a whole number of physics steps."""
  fps = 1.0 / env.control_timestep()
  while fps > 30:
    fps /= 2
  return VideoSettings(width=320, height=240, fps=fps)


def _check(
  controllers: Sequence[Entry],
  problems: Sequence[Problem],
  episodes: int,
  seed: int,
  starts: int | None,
  train_steps: int,
  train_seeds: Sequence[int],
  models: pathlib.Path | None,
) -> None:
  """`run`'s refusals, before any work."""
  names_of = {"controllers": [e.name for e in controllers], "problems": [p.name for p in problems]}
  for what, names in names_of.items():
    if not names:
      raise ValidationError(f"there must be at least one of the {what}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
      raise ValidationError(f"{what} must be listed once each, got {', '.join(twice)} twice")
  check_entries(controllers, problems)
  validation.integer("train_steps", train_steps, low=1)
  seeds = list(train_seeds) if isinstance(train_seeds, (list, tuple)) else None
  if not seeds:
    raise ValidationError(f"train_seeds must be a non-empty list of integers, got {train_seeds!r}")
  for seed in seeds:
    validation.integer("train_seeds", seed, low=0, note="each seed")
  if len(set(seeds)) < len(seeds):
    raise ValidationError(f"train_seeds must be listed once each, got {seeds}")
  evaluation.check_protocol(episodes=episodes, seed=seed)
  fixed = [len(p.protocol.starts) for p in problems if p.protocol.fixed]
  n_starts = min(fixed) if fixed else None
  if starts is not None and n_starts is not None:
    validation.integer("starts", starts, low=1, high=n_starts)
  if models is not None and not models.is_dir():
    raise ValidationError(f"models must be a folder of trained models, got {str(models)!r}")


def _write_figures_and_page(
  results: ResultsDirectory,
  grid: Sequence[EntryCell],
  rows: list[dict[str, Any]],
  section: dict[str, Any],
  infeasible: list[dict[str, str]],
  episodes: int,
  seed: int,
  videos: bool,
  log: Callable[[str], object],
) -> None:
  """The plots, the table, the videos and the page, added to the run's folder."""
  from fqi_mujoco.rendering import benchmark_page as page  # noqa: PLC0415
  from fqi_mujoco.rendering import charts  # noqa: PLC0415

  results.add("returns", charts.benchmark_returns_figure(rows, results.path("returns.png")))
  results.add("compute", charts.compute_figure(rows, results.path("compute.png")))
  if any(r.get("budget") is not None for r in rows):
    from fqi_mujoco.rendering import budget_chart  # noqa: PLC0415

    results.add("budgets", budget_chart.budget_figure(rows, results.path("budgets.png")))
  learned = [r for r in rows if "learning_curve" in r]
  if learned:
    results.add(
      "learning_curves", charts.learning_curves_figure(learned, results.path("learning.png"))
    )
  if section.get("entries"):
    from fqi_mujoco.rendering import aggregate_chart  # noqa: PLC0415

    results.add(
      "aggregate", aggregate_chart.aggregate_figure(section, results.path("aggregate.png"))
    )
  atomic.write_text(results.path("benchmark.md"), tables.markdown_report(rows, section, infeasible))
  results.add("table", results.path("benchmark.md"))
  clips: dict[str, str] = {}
  if videos:
    for cell in grid:
      log(f"video: {cell.key}")
      results.add(f"videos/{cell.key}", _video(cell, results))
      clips[f"{cell.controller} on {cell.problem.name}"] = f"videos/{cell.key}.mp4"
  protocol = page.protocol_line(episodes=episodes, seed=seed, rows=rows)
  text = page.page(
    tables.HEADER.split(" | "), tables.table_cells(rows), clips, bool(learned), protocol,
    aggregate.markdown_lines(section) if section.get("entries") else [],
  )  # fmt: skip
  atomic.write_text(results.path("index.html"), text)
  results.add("page", results.path("index.html"))


def run(
  out: pathlib.Path,
  *,
  controllers: "Sequence[str | Entry]" = DEFAULT_CONTROLLERS,
  problems: Sequence[Problem],
  episodes: int = 10,
  seed: int = 100,
  starts: int | None = None,
  videos: bool = True,
  train_steps: int = DEFAULT_TRAIN_STEPS,
  train_seeds: Sequence[int] = (0,),
  models: pathlib.Path | None = None,
  budgets: Sequence[int] = (),
  real_time: bool | str = False,
  call_timeout_s: float | None = None,
  runner: cells.Runner = cells.Runner(),
) -> dict[str, Any]:
  """Scores every entry on every problem and writes the benchmark's folder.

  `starts` is how many of a fixed-start problem's starts are run (None: all of them).
  A learned entry is trained once per seed of `train_seeds`, a row each (`train_seed`),
  and the aggregate takes its runs from every seed (`aggregate`).
  `models` is a folder of trained models to reuse (a tuning sweep's, another benchmark's
  models/): a learned entry with a model there trained with its settings copies it into
  OUT/models and loads it instead of training. `budgets` adds each planner entry at each
  budget of physics steps per control step; `real_time` runs the plant without waiting
  for the controller (the module docstring), True holding the previous action over an
  overrun, "agent" running each planner entry as the real-time agent. A control step's
  call still running after `call_timeout_s` is ended as the entry's error
  (`controllers.watchdog`); the cells finished before it are kept.

  Raises:
    ValidationError: an unknown entry, a problem or entry listed twice, bad counts, an
      engine that cannot run, or a folder another run is writing into.
  """
  entries = [as_entry(c) for c in controllers]  # Resolved once: objects travel from here.
  _check(entries, problems, episodes, seed, starts, train_steps, train_seeds, models)
  if scoring.real_time_mode(real_time) == "agent":
    others = [e.name for e in entries if not e.planner]
    if others:
      raise ValidationError(
        f"real_time 'agent' runs planner entries only (mpc, cem, ilqg); not {others}"
      )
  entries = budgets_lib.with_budgets(entries, budgets)
  if budgets:
    check_entries(entries, problems)
  infeasible = budgets_lib.infeasible_budgets(entries, problems)
  skip = {(x["controller"], x["problem"]) for x in infeasible}
  runner.check()
  with ResultsDirectory(out, manifest=BENCHMARK_JSON, resumable=True) as results:
    root = results.root
    grid = [
      EntryCell(
        e,
        p,
        episodes,
        seed,
        starts,
        str(root),
        train_steps,
        train_seed,
        None if models is None else str(models.resolve()),
        real_time,
        watchdog.check_timeout(call_timeout_s),
      )
      for p in problems
      for e in entries
      if (e.name, p.name) not in skip
      for train_seed in (train_seeds if e.learned else (0,))
    ]
    outcome = runner.run(grid, store=root / "cells", root=root)
    rows = [result["row"] for result in outcome]
    by_name = {p.name: p for p in problems}
    for row in rows:  # Normalised to [0, 1] for the aggregate (`aggregate.normalised`).
      row["normalised"] = aggregate.normalised(row, by_name[row["problem"]])
    section = aggregate.aggregate(rows, by_name)
    for cell, result in zip(grid, outcome):
      results.add(f"cells/{cell.key}", root / "cells" / f"{cell.key}.json")
      for name in result[cells.OUTPUTS]:
        results.add(name.removesuffix(".npz"), root / name)
    _write_figures_and_page(
      results, grid, rows, section, infeasible, episodes, seed, videos, runner.log
    )
    payload = {
      "protocol": scoring.__doc__,
      "episodes": episodes,
      "seed": seed,
      "starts": starts,
      "budgets": list(budgets),
      "train_seeds": list(train_seeds),
      "infeasible": infeasible,
      "real_time": real_time,
      "rows": rows,
      "aggregate": section,
      **provenance.record(),
      **({"machine": provenance.machine()} if real_time else {}),
    }
    results.commit(payload)
  return {**payload, "files": results.files}
