"""Robustness: every controller on a plant that is not its model, as Real AI Gym scores it.

Each controller is prepared once on the problem's nominal environment and keeps that
model; only the plant is perturbed. The five criteria, their values and one perturbed run
are `robustness_criteria`; this is the grid: cells of (controller, problem, criterion),
each run over `steps` values (21 by default) from `starts` starts, and the folder; their
scores are `robustness_scores`. A criterion's score is the percentage of successful runs
(the problem's registered `success` rule) over its values, parameters and starts.

Starts: the problem's protocol's runs (`problems.protocol`): on the arm, the paper's x0 and
then the study's rest states (10 s runs); on a suite task, the task's own start drawn with
`random = seed + start` (its whole episode). Run
seeds: a run's noise is drawn from its own generator, seeded by (seed + start, criterion,
the value in millionths), so one seed gives the same runs, a value's runs are the same in
a grid of any `steps`, and the filtered and unfiltered runs of a value see the same noise.

A fuzzy Q-iteration entry acts on the perturbed plant with the model it solved on the
nominal one: on purpose, and recorded (`controller_model: "nominal"`); no saved model's
fingerprint check is involved because no saved model is loaded.
"""

from collections.abc import Callable, Sequence
import dataclasses
import pathlib
from typing import Any

from fqi_mujoco import problems as problem_registry
from fqi_mujoco import validation
from fqi_mujoco.algorithm import closed_loop
from fqi_mujoco.controllers import Entry, EntryOptions, as_entry, check_entries, file_name, watchdog
from fqi_mujoco.controllers.contract import in_context
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem, model_parameters
from fqi_mujoco.problems.protocol import Run
from fqi_mujoco.runner import cells
from fqi_mujoco.storage import atomic, provenance, trajectory_files
from fqi_mujoco.storage.results_dir import ResultsDirectory
from fqi_mujoco.studies import evaluation
from fqi_mujoco.studies.robustness.criteria import CRITERIA, Perturbation, run_one, values
from fqi_mujoco.studies.robustness.intervals import intervals, markdown_report
from fqi_mujoco.studies.robustness.scores import FILTERED, NOMINAL, markdown_tables, scores

__all__ = ["run", "markdown_tables", "scores", "RobustnessCell", "ROBUSTNESS_JSON"]

ROBUSTNESS_JSON = "robustness.json"
MIN_STARTS = 5
DEFAULT_STEPS = 21
# The entries run when none are named: those that finish the default grid (21 steps, 5
# starts, three problems) in minutes. mpc replans at every step and takes hours there
# (4.7 h measured on 0.4.1), so it is run when named, on a coarser grid.
DEFAULT_CONTROLLERS = ("fqi", "fqi-greedy", "lqr")


@dataclasses.dataclass(frozen=True)
class RobustnessCell:
  """One controller on one problem under one criterion (or unperturbed: "nominal"); the
  entry travels resolved, as the benchmark's cells carry it."""

  entry: Entry
  problem: Problem
  criterion: str
  steps: int
  starts: int
  seed: int
  root: str
  models: str | None = None  # A learned entry's trained models (none is trained here).
  call_timeout_s: float | None = None  # Not a setting: it decides no result.

  @property
  def controller(self) -> str:
    """The entry's name, as the rows and tables write it."""
    return self.entry.name

  @property
  def key(self) -> str:
    name = file_name(self.controller)
    return f"{name}--{self.problem.domain}-{self.problem.task}--{self.criterion}"

  def settings(self) -> dict[str, Any]:
    return {
      "controller": self.controller,
      # What decides the entry's results: its code's version or source (`entries`).
      "entry": self.entry.identity,
      "problem": self.problem.settings(),
      "criterion": self.criterion,
      "steps": self.steps,
      "values": [] if self.criterion == NOMINAL else values(self.criterion, self.steps),
      "starts": self.starts,
      "seed": self.seed,
    }

  def perturbations(self, env: Any) -> list[Perturbation]:
    """The cell's perturbations: its criterion's values (per parameter, for `model`)."""
    if self.criterion == NOMINAL:
      return [Perturbation(NOMINAL, 1.0)]
    steps = values(self.criterion, self.steps)
    if self.criterion == "model":
      names = [p.name for p in model_parameters.parameters_of(env.physics.model)]
      return [Perturbation("model", v, name) for name in names for v in steps]
    out = [Perturbation(self.criterion, v) for v in steps]
    if self.criterion == "measurement_noise":
      out += [dataclasses.replace(p, filtered=True) for p in out]
    return out

  def _prepared(self, log: Callable[[str], object]) -> tuple[Any, Any]:
    """(the entry's controller prepared on the nominal environment, that environment)."""
    options = EntryOptions(
      models=None if self.models is None else pathlib.Path(self.models), train=False, log=log
    )
    entry = self.entry
    nominal = self.problem.environment()
    log(f"preparing {self.controller} on {self.problem.name}")
    with in_context(entry.name, self.problem.name):
      controller = entry.make(self.problem, options, call_timeout_s=self.call_timeout_s)
      controller.prepare(nominal)
    return controller, nominal

  def run(self, log: Callable[[str], object] = lambda _: None) -> dict[str, Any]:
    controller, nominal = self._prepared(log)
    grid = self.perturbations(nominal)
    runs: list[dict[str, Any]] = []
    extremes: dict[str, tuple[float, dict[str, Any], closed_loop.Trajectory]] = {}
    for number, p in enumerate(grid):
      for run in self.problem.protocol.runs(count=self.starts, seed=self.seed):
        record, trajectory = self._one(controller, p, run)
        runs.append(record)
        # The best and worst perturbed runs from fixed starts (the arm's), for videos.
        if run.start is not None and p.criterion != NOMINAL:
          for which, sign in (("best", 1.0), ("worst", -1.0)):
            if which not in extremes or sign * record["return"] > sign * extremes[which][0]:
              extremes[which] = (record["return"], record, trajectory)
      if (number + 1) % max(1, len(grid) // 5) == 0:
        log(f"{number + 1}/{len(grid)} perturbations run")
    outputs = []
    problems = {}
    for which, (_, record, trajectory) in extremes.items():
      name = f"trajectories/{self.key}--{which}.npz"
      trajectory_files.save(pathlib.Path(self.root) / name, trajectory)
      outputs.append(name)
      problems[which] = {**record, "trajectory": name}
    return {"runs": runs, "extremes": problems, cells.OUTPUTS: outputs}

  def _one(
    self, controller: Any, p: Perturbation, run: Run
  ) -> tuple[dict[str, Any], closed_loop.Trajectory]:
    """One perturbed run and its record."""
    # Seeded by the value, not its place in the grid: a run is the same in any grid.
    criterion_index = ((NOMINAL, *CRITERIA)).index(self.criterion)
    noise_seed = (run.random, criterion_index, int(round(p.value * 1e6)))
    with in_context(controller.name, f"{self.problem.name}, {p.label()}, {run.label()}"):
      trajectory, plant = run_one(controller, self.problem, p, run, noise_seed=noise_seed)
    success = self.problem.success
    assert success is not None
    record: dict[str, Any] = {
      "controller": self.controller,
      "problem": self.problem.name,
      "criterion": FILTERED if p.filtered else p.criterion,
      "parameter": p.parameter,
      "value": p.value,
      "start": run.index,
      "seed": run.random,
      "success": success.holds(trajectory.states, plant, rewards=trajectory.rewards),
      "return": self.problem.protocol.score(trajectory),
      # Actions that left the actuators' range, clipped as the plant's actuators clip them.
      "clipped_steps": trajectory.clipped_steps,
      "control_steps": len(trajectory.actions),
    }
    return record, trajectory


def _check(
  controllers: Sequence[Entry],
  problems: Sequence[Problem],
  criteria: Sequence[str],
  steps: int,
  starts: int,
) -> None:
  for what, names in (
    ("controllers", [e.name for e in controllers]),
    ("problems", [p.name for p in problems]),
    ("criteria", list(criteria)),
  ):
    if not names:
      raise ValidationError(f"there must be at least one of the {what}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
      raise ValidationError(f"{what} must be listed once each, got {', '.join(twice)} twice")
  for criterion in criteria:
    values(criterion, 3)  # Refuses an unknown one.
  check_entries(controllers, problems, EntryOptions(train=False))
  for problem in problems:
    if problem.success is None:
      raise ValidationError(
        f"problems: {problem.name} has no success rule in its registry entry, so it has no "
        f"robustness score"
      )
  validation.integer("steps", steps, low=3, odd=True, note="the nominal value among them")
  fixed = [len(p.protocol.starts) for p in problems if p.protocol.fixed]
  limit = min(fixed) if fixed else 10**6
  validation.integer("starts", starts, low=MIN_STARTS, high=limit)


def _trained(entry: Entry, problem: Problem, models: pathlib.Path | None) -> bool:
  if not entry.learned:
    return True
  options = EntryOptions(models=models, train=False)
  made = entry.make(problem, options).controller
  return bool(getattr(made, "has_saved_model", lambda: True)())


def run(
  out: pathlib.Path,
  *,
  controllers: "Sequence[str | Entry]" = DEFAULT_CONTROLLERS,
  problems: Sequence[Problem],
  criteria: Sequence[str] = CRITERIA,
  steps: int = DEFAULT_STEPS,
  starts: int = MIN_STARTS,
  seed: int = 100,
  videos: bool = True,
  models: pathlib.Path | None = None,
  call_timeout_s: float | None = None,
  runner: cells.Runner = cells.Runner(),
) -> dict[str, Any]:
  """Runs every controller on every problem under every criterion; writes the folder.

  Args:
    models: a folder of trained models of the learned controllers (a benchmark's `models/`);
      a learned entry is scored on the problems it has a trained model of, and only there.
    call_timeout_s: a control step's call still running after this many seconds is ended
      as the entry's error (`controllers.watchdog`); the cells finished before are kept.

  Raises:
    ValidationError: an unknown entry, criterion or problem, one listed twice, bad counts,
      an engine that cannot run, or a folder another run is writing into.
  """
  entries = [as_entry(c) for c in controllers]  # Resolved once: objects travel from here.
  _check(entries, problems, criteria, steps, starts)
  call_timeout_s = watchdog.check_timeout(call_timeout_s)
  learned = sorted(e.name for e in entries if e.learned)
  if learned and models is None:
    raise ValidationError(
      f"models must name a benchmark's models/ folder: {', '.join(learned)} is scored only "
      f"with a trained model, and none is trained here"
    )
  evaluation.check_protocol(episodes=starts, seed=seed)
  runner.check()
  scored, skipped = _scored(entries, problems, models, runner.log)
  with ResultsDirectory(out, manifest=ROBUSTNESS_JSON, resumable=True) as results:
    root = results.root
    grid = [
      RobustnessCell(
        e,
        p,
        c,
        steps,
        starts,
        seed,
        str(root),
        None if models is None else str(models),
        call_timeout_s,
      )
      for p in problems
      for e in entries
      if scored[(e.name, p.name)]
      for c in (NOMINAL, *criteria)
    ]
    runner.log(_estimate(grid))
    outcome = runner.run(grid, store=root / "cells", root=root)
    all_runs = [r for result in outcome for r in result["runs"]]
    for cell, result in zip(grid, outcome):
      results.add(f"cells/{cell.key}", root / "cells" / f"{cell.key}.json")
      for name in result[cells.OUTPUTS]:
        results.add(name.removesuffix(".npz"), root / name)
    rows = scores(all_runs, criteria)
    # Each criterion's and the overall success with 95% intervals over the starts.
    with_intervals = intervals(all_runs, criteria)
    table = markdown_report(rows, with_intervals, criteria)
    atomic.write_text(results.path("robustness.md"), table)
    results.add("table", results.path("robustness.md"))
    extremes = _extremes(grid, outcome)
    _write_plots_and_videos(results, problems, criteria, all_runs, extremes, videos, runner.log)
    payload = {
      "protocol": __doc__,
      "criteria": list(criteria),
      "steps": steps,
      "starts": starts,
      "seed": seed,
      "values": {c: values(c, steps) for c in criteria},
      "controller_model": "nominal",
      "skipped": skipped,
      "runs": all_runs,
      "scores": rows,
      "intervals": with_intervals,
      "extremes": extremes,
      **provenance.record(),
    }
    results.commit(payload)
  return {**payload, "files": results.files}


def _scored(
  controllers: Sequence[Entry],
  problems: Sequence[Problem],
  models: pathlib.Path | None,
  log: Callable[[str], object],
) -> tuple[dict[tuple[str, str], bool], list[str]]:
  """Which (entry, problem) pairs can be scored (a learned entry only where a trained model
  is), and the skipped ones in words.

  Raises:
    ValidationError: none of them can be.
  """
  # Which (entry, problem) pairs can be scored: asked once, since it reads the model records.
  scored = {(e.name, p.name): _trained(e, p, models) for p in problems for e in controllers}
  skipped = [
    f"{e.name} on {p.name}" for p in problems for e in controllers if not scored[(e.name, p.name)]
  ]
  for what in skipped:
    log(f"skipped (no trained model in --models): {what}")
  if len(skipped) == len(controllers) * len(problems):
    raise ValidationError(f"models: no trained model there for any of {', '.join(skipped)}")
  return scored, skipped


def _write_plots_and_videos(
  results: ResultsDirectory,
  problems: Sequence[Problem],
  criteria: Sequence[str],
  all_runs: list[dict[str, Any]],
  extremes: dict[str, dict[str, dict[str, Any]]],
  videos: bool,
  log: Callable[[str], object],
) -> None:
  """One plot per problem, and the best and worst perturbed runs' videos."""
  from fqi_mujoco.rendering import charts  # noqa: PLC0415

  for problem in problems:
    mine = [r for r in all_runs if r["problem"] == problem.name]
    if mine:
      name = f"robustness-{problem.domain}-{problem.task}.png"
      results.add(
        f"plot/{problem.name}",
        charts.robustness_figure(mine, criteria, results.path(name), title=problem.name),
      )
  if videos:
    for controller, chosen_runs in extremes.items():
      for which, record in chosen_runs.items():
        log(f"video: {controller}, {which} perturbed run on the arm")
        name = f"videos/{file_name(controller)}--{which}.mp4"
        results.add(name.removesuffix(".mp4"), _video(record, results, name))


def _estimate(grid: Sequence[RobustnessCell]) -> str:
  """What the grid will run, said before it starts: its cells, runs and control steps."""
  runs = steps = 0
  lengths: dict[str, tuple[int, Any]] = {}
  for cell in grid:
    if cell.problem.name not in lengths:
      env = cell.problem.environment()
      n = cell.problem.steps_per_run(env)
      lengths[cell.problem.name] = (n, env)
    n, env = lengths[cell.problem.name]
    count = len(cell.perturbations(env)) * cell.starts
    runs, steps = runs + count, steps + count * n
  return (
    f"robustness: {len(grid)} cells, {runs:,} runs, {steps:,} control steps in all (each "
    f"cell's time so far is logged as it finishes)"
  )


def _extremes(
  grid: Sequence[RobustnessCell], outcome: Sequence[dict[str, Any]]
) -> dict[str, dict[str, dict[str, Any]]]:
  """Per controller, its best and worst perturbed runs on the arm (by return)."""
  out: dict[str, dict[str, dict[str, Any]]] = {}
  for cell, result in zip(grid, outcome):
    for which, record in result.get("extremes", {}).items():
      mine = out.setdefault(cell.controller, {})
      sign = 1.0 if which == "best" else -1.0
      if which not in mine or sign * record["return"] > sign * mine[which]["return"]:
        mine[which] = record
  return out


def _video(record: dict[str, Any], results: ResultsDirectory, name: str) -> pathlib.Path:
  from fqi_mujoco.rendering import video  # noqa: PLC0415  # Loads GL: only when filming.

  trajectory = trajectory_files.load(results.root / record["trajectory"])
  criterion = record["criterion"].removesuffix("_filtered")
  perturbation = Perturbation(criterion, record["value"], record["parameter"])
  problem = problem_registry.named(record["problem"])
  run = problem.protocol.runs(count=record["start"] + 1, seed=record["seed"] - record["start"])
  plant = perturbation.plant(problem, run[-1])  # The perturbed plant, as it was run.
  settings = video.VideoSettings(width=320, height=240, fps=20.0)
  return video.render_trajectory(plant, trajectory, results.path(name), settings)
