"""The best planner rows' mean over the four reference tasks: which rows it takes, its
bootstrap interval, and the published mean it is set beside."""

import json
import re

import best_rows
import numpy as np
import pytest

TASKS = best_rows.FOUR_TASKS


def _runs(tmp_path, monkeypatch, rows_by_run):
  for run, rows in rows_by_run.items():
    (tmp_path / run).mkdir()
    (tmp_path / run / "benchmark.json").write_text(json.dumps({"rows": rows}))
  (tmp_path / "published").mkdir()
  reference = {"task": "mean over the four", "method": "TD-MPC2", "score": 844.1}
  (tmp_path / "published" / "references.json").write_text(
    json.dumps(
      {"rows": [{"task": "acrobot/swingup", "score": 1.0}, {**reference, "model": "learned"}]}
    )
  )
  monkeypatch.setattr(best_rows, "_DATA", tmp_path)
  monkeypatch.setattr(best_rows, "RUNS", tuple(rows_by_run))


def _row(controller, problem, returns):
  return {
    "controller": controller,
    "problem": problem,
    "returns": returns,
    "mean": float(np.mean(returns)),
    "min": float(np.min(returns)),
  }


def test_it_takes_each_tasks_best_planner_row_of_20_episodes(tmp_path, monkeypatch):
  twenty = {
    task: [100.0 * (i + 1)] * 10 + [100.0 * (i + 1) + 10] * 10 for i, task in enumerate(TASKS)
  }
  _runs(
    tmp_path,
    monkeypatch,
    {
      "a": [_row("mpc", task, returns) for task, returns in twenty.items()],
      # Better means, but not a planner's (fqi), or on 5 episodes only: left out.
      "b": [_row("fqi", task, [1000.0] * 20) for task in TASKS]
      + [_row("ilqg", task, [1000.0] * 5) for task in TASKS],
    },
  )
  text = best_rows.four_task_mean(lambda run: f"{run}.md")
  assert "| acrobot/swingup | `mpc` | 105.0 | 100.0 | 20 | [a](a.md) |" in text
  assert "| cartpole/swingup | `mpc` | 405.0 | 400.0 | 20 | [a](a.md) |" in text
  (total,) = [line for line in text.splitlines() if "mean of the four" in line]
  mean, low, high = (
    float(v)
    for v in total.replace("*", "")
    .replace("[", "")
    .replace("]", "")
    .replace(",", "")
    .split("|")[3]
    .split()
  )
  assert mean == pytest.approx(255.0)
  # Each task's returns are 5 either side of its mean, so the mean of four can move at
  # most 5; the bootstrap's interval holds the mean and stays within that.
  assert 250.0 <= low < mean < high <= 260.0
  assert "TD-MPC2's published mean over the same four tasks is 844.1 (learned model" in text


def test_a_task_without_a_planner_row_of_20_episodes_is_refused(tmp_path, monkeypatch):
  rows = [_row("mpc", task, [1.0] * 20) for task in TASKS[:3]]
  _runs(tmp_path, monkeypatch, {"a": [*rows, _row("mpc", TASKS[3], [1.0] * 19)]})
  with pytest.raises(ValueError, match="no planner row of cartpole/swingup has 20 episodes"):
    best_rows.four_task_mean(lambda run: f"{run}.md")


def test_the_committed_runs_mean_is_the_one_the_benchmark_page_states():
  # The page's prose names the mean and says the target (880, the interval's lower end
  # above 844.1) is missed: both must follow the committed rows.
  text = best_rows.four_task_mean(lambda run: f"{run}.md")
  (total,) = [line for line in text.splitlines() if "mean of the four" in line]
  mean, low, _ = (float(v) for v in re.findall(r"\d+\.\d", total))
  page = (best_rows._DATA.parents[1] / "results" / "benchmark.md").read_text()
  assert f"The mean is {mean:.1f}, " in page
  assert mean < 880.0 and low <= best_rows._reference()["score"]  # 880: the target.
  assert "target for this mean is missed" in page


def test_each_tasks_best_row_is_the_best_on_its_most_episodes(tmp_path, monkeypatch):
  # A 5-episode row's mean (its seeds the 20-episode rows' first five) does not outrank
  # the 20-episode rows; fqi counts here, since this table is not the planners'.
  rows = [_row("mpc", task, [500.0] * 20) for task in TASKS]
  _runs(
    tmp_path,
    monkeypatch,
    {
      "a": rows,
      "b": [_row("fqi", "acrobot/swingup", [600.0] * 20), _row("ilqg", TASKS[1], [999.0] * 5)],
    },
  )
  text = best_rows.best_of_each(list(TASKS), lambda run: f"{run}.md")
  assert "| acrobot/swingup | `fqi` | 600.0 | 600.0 | 20 | [b](b.md) |" in text
  assert "| pendulum/swingup | `mpc` | 500.0 | 500.0 | 20 | [a](a.md) |" in text
  assert "against TD-MPC2's published 844.1 (learned model" in text
  with pytest.raises(ValueError, match="no committed run has a row of point_mass/easy"):
    best_rows.best_of_each(["point_mass/easy"], lambda run: f"{run}.md")


def test_committed_rows_on_as_many_episodes_are_on_the_same_seeds():
  # What lets the task pages and the README set such rows side by side.
  for name in {row["problem"] for run in best_rows.RUNS for row in _rows_of(run)}:
    seeds_by_count = {}
    for row, run in best_rows.best_rows(name):
      seeds = tuple(row.get("seeds") or ())
      assert seeds_by_count.setdefault(len(row["returns"]), seeds) == seeds, (name, run)


def test_the_most_episodes_come_first_each_count_by_its_mean():
  rows = [(_row("a", "p", [3.0] * 5), "r"), (_row("b", "p", [2.0] * 20), "r")]
  rows.append((_row("c", "p", [1.0] * 20), "r"))
  assert [row["controller"] for row, _ in best_rows.most_episodes_first(rows)] == ["b", "c", "a"]


def _rows_of(run):
  return json.loads((best_rows._DATA / run / "benchmark.json").read_text())["rows"]
