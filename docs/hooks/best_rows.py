"""The best held-out rows of the committed runs: per task (the task pages, the README's
second table), and the best planner rows' mean over the four tasks the learned-model
references report together (the benchmark page, the README), beside that reference.

Every number is read from the committed benchmark.json files of `RUNS` and from
`published/references.json`; nothing is typed.
"""

from collections.abc import Callable
import json
import pathlib
from typing import Any

import numpy as np
from scipy import stats

from fqi_mujoco.storage import markdown

_DATA = pathlib.Path(__file__).resolve().parents[1] / "results" / "data"

__all__ = ["RUNS", "best_of_each", "best_rows", "four_task_mean", "most_episodes_first"]

# The committed runs whose rows name each task's best entries (benchmark.json files).
RUNS = (
  "planners", "planner-terminal", "planner-terminal-wide", "planner-terminal-pendulum",
  "planner-terminal-cartpole", "planner-terminal-grid", "benchmark", "fqi-scale/acrobot",
  "fqi-scale/acrobot-4m", "fqi-scale/cartpole", "fqi-scale/cartpole-levels",
  "pendulum-per-seed", "planner-catch", "planner-catch-cartpole", "planner-balance",
  "planner-point-mass",
)  # fmt: skip

# The tasks of the learned-model references' four-task mean, and the runs a planner row
# needs to count there (the planners' held-out targets ask for at least 20 episodes).
FOUR_TASKS = ("acrobot/swingup", "pendulum/swingup", "cartpole/balance", "cartpole/swingup")
MIN_RUNS = 20


def best_rows(problem_name: str) -> list[tuple[dict[str, Any], str]]:
  """(row, run) of every unbudgeted row of `problem_name` in `RUNS`, best mean first.

  An entry run again with the same returns (a later run's side-by-side baseline) is the
  same result: listed once, from the first run that has it.
  """
  found, seen = [], set()
  for run in RUNS:
    payload = json.loads((_DATA / run / "benchmark.json").read_text())
    for row in payload["rows"]:
      key = (row["controller"], tuple(row["returns"]))
      if row["problem"] == problem_name and row.get("budget") is None and key not in seen:
        seen.add(key)
        found.append((row, run))
  return sorted(found, key=lambda found: -found[0]["mean"])


def most_episodes_first(
  rows: list[tuple[dict[str, Any], str]],
) -> list[tuple[dict[str, Any], str]]:
  """`rows` (best mean first) with the rows on the most episodes first, each count's best
  mean first: the means compare on the same seeds. A 5-episode row's seeds are the first
  five of a 20-episode row's, and can be easier than the 20 (pendulum's are).
  """
  return sorted(rows, key=lambda found: -len(found[0]["returns"]))  # Stable: keeps the means'.


def _cells(row: dict[str, Any], run: str, page_of_run: Callable[[str], str]) -> tuple[str, ...]:
  """A row's table cells: problem, entry, mean, min, episodes, and the run, linked."""
  return (
    row["problem"],
    f"`{row['controller']}`",
    f"{row['mean']:.1f}",
    f"{row['min']:.1f}",
    str(len(row["returns"])),
    f"[{run}]({page_of_run(run)})",
  )


def _reference() -> dict[str, Any]:
  """The published four-task mean (its row of `published/references.json`)."""
  rows = json.loads((_DATA / "published" / "references.json").read_text())["rows"]
  (row,) = [r for r in rows if r["task"].startswith("mean over")]
  return row


def _four_tasks() -> tuple[list[tuple[dict[str, Any], str]], float, Any]:
  """Each of FOUR_TASKS' best planner (row, run) of at least MIN_RUNS episodes, the mean of
  their means, and its 95% percentile bootstrap interval (each task's returns resampled on
  their own, `scipy.stats.bootstrap`).

  Raises:
    ValueError: a task has no such row.
  """
  from fqi_mujoco.controllers import entries  # noqa: PLC0415  # Which rows are planners'.

  chosen = []
  for task in FOUR_TASKS:
    rows = [
      (row, run)
      for row, run in best_rows(task)
      if len(row["returns"]) >= MIN_RUNS and entries.entry(row["controller"]).planner
    ]
    if not rows:
      raise ValueError(f"no planner row of {task} has {MIN_RUNS} episodes in the runs")
    chosen.append(rows[0])
  samples = [np.asarray(row["returns"], dtype=float) for row, _ in chosen]
  mean = float(np.mean([s.mean() for s in samples]))
  interval = stats.bootstrap(
    samples,
    lambda *s, axis=-1: np.mean([x.mean(axis=axis) for x in s], axis=0),
    n_resamples=2000,
    method="percentile",
    random_state=np.random.default_rng(0),
  ).confidence_interval
  return chosen, mean, interval


def four_task_mean(page_of_run: Callable[[str], str]) -> str:
  """Each of the four tasks' best planner row of at least MIN_RUNS episodes, and the mean
  of their means with a 95% percentile bootstrap interval, beside the published
  learned-model mean.

  Args:
    page_of_run: run -> the link to the results page that renders it.
  """
  chosen, mean, interval = _four_tasks()
  cells = [_cells(row, run, page_of_run) for row, run in chosen]
  reference = _reference()
  cells.append(
    ("**mean of the four**", "", f"**{mean:.1f}** [{interval.low:.1f}, {interval.high:.1f}]")
    + ("", "", "")
  )
  table = markdown.table("task | best planner row | mean | min | runs | from the run of", cells)
  return (
    f"{table}\n"
    f"The interval is a 95% percentile bootstrap (2,000 resamples, each task's returns "
    f"resampled on their own). {reference['method']}'s published mean over the same four "
    f"tasks is {reference['score']:.1f} ({reference['model']} model, their seeds and "
    f"budgets; [Published references](#published-references)); these rows plan on the true "
    f"model.\n"
  )


def best_of_each(problem_names: list[str], page_of_run: Callable[[str], str]) -> str:
  """Each problem's best row in `RUNS` (any entry, held out) among those on the most
  episodes any run has of it, and the planners' four-task mean beside the learned models'
  (the README's second table).

  Args:
    problem_names: the problems, in the table's order.
    page_of_run: run -> the link to the results page that renders it.
  """
  cells = []
  for name in problem_names:
    rows = best_rows(name)
    if not rows:
      raise ValueError(f"no committed run has a row of {name}")
    cells.append(_cells(*most_episodes_first(rows)[0], page_of_run))
  _, mean, interval = _four_tasks()
  reference = _reference()
  table = markdown.table("problem | best row | mean | min | runs | from the run of", cells)
  return (
    f"{table}\n"
    f"The best planner rows' mean over acrobot swingup, pendulum swingup and both "
    f"cartpoles, at least {MIN_RUNS} episodes each: {mean:.1f} [{interval.low:.1f}, "
    f"{interval.high:.1f}] (95% bootstrap), against {reference['method']}'s published "
    f"{reference['score']:.1f} ({reference['model']} model, their seeds and budgets).\n"
  )
