"""Across tasks: rliable's aggregate statistics of the benchmark's entries.

Agarwal, Schwarzer, Castro, Courville, Bellemare, "Deep Reinforcement Learning at the Edge
of the Statistical Precipice" (NeurIPS 2021), with their `rliable` package:

- every run's score is normalised to [0, 1] (`normalised`): a suite task's return over its
  steps (the suite's rewards lie in [0, 1] a step, so 1000 steps give return / 1000), from
  its seeded starts or from fixed ones (`problems.near_goal`); the arm's discounted box
  return (eq. 14) as 1 - R / R_never, 0 for never reaching the box (R_never = -(1 -
  0.98^200) / 0.02 = -49.1) and 1 for starting in it and staying;
- for each entry, over the tasks every entry was scored on: the IQM, median, mean and
  optimality gap of the normalised scores, each with its 95% stratified-bootstrap interval
  (`rliable.library.get_interval_estimates`: runs resampled within each task); the
  performance profile, the fraction of runs above each threshold, with its band; and the
  probability that each entry improves on each other, with its interval;
- the runs of a task are its episodes or starts and, for a learned entry, those of every
  training seed it was trained from (`--train-seeds 0,1,2`: 3 x 31 runs of the arm),
  pooled, so a training that fails is in its entry's runs and its interval. rliable's
  stratified bootstrap needs an entry's tasks to have the same number of runs (entries
  may differ), so a task scored on another count than most (the arm's 31 starts beside
  10 episodes) is left out of the aggregate, and named under `left_out` with its count:
  `--episodes 31` on the suite tasks beside the arm's 31 starts scores every task on 31;
- the bootstrap resamples a learned entry's pooled runs, not its seeds and then their
  episodes, so its interval is narrower than one over trainings alone would be; each
  training seed's own IQM (`per_seed`) is given beside it, and with one training seed the
  interval is over one trained network's episodes, not over the method, as its table says.

rliable 1.2's stratified bootstrap draws its resamples from numpy's global generator
(`np.random.choice`), whatever `random_state` it is given; so each call here seeds that
generator with 0 and puts its state back after (`_seeded`), and the same rows give the
same intervals. rliable hands `random_state` to `arch` by a keyword arch 7 deprecates;
that FutureWarning is rliable's to fix and is silenced here.
"""

from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
import contextlib
from typing import Any
import warnings

import numpy as np

from fqi_mujoco.problems import Problem

__all__ = [
  "REPS", "THRESHOLDS", "aggregate", "entry_line", "markdown_lines", "normalised", "runs_line",
  "seeded_bootstrap",
]  # fmt: skip

REPS = 2000  # Bootstrap resamples (rliable's default is 50,000; 2,000 keep a rerun short).
THRESHOLDS = np.linspace(0.0, 1.0, 21)
_STATISTICS = ("iqm", "median", "mean", "optimality_gap")


def normalised(row: Mapping[str, Any], problem: Problem) -> list[float]:
  """Each run's score of a benchmark row in [0, 1] (the module docstring)."""
  returns = np.asarray(row["returns"], dtype=float)
  protocol = problem.protocol
  steps = problem.steps_per_run(problem.environment())
  if protocol.gamma < 1.0:
    never = -(1 - protocol.gamma**steps) / (1 - protocol.gamma)
    return (1.0 - returns / never).tolist()
  return (returns / steps).tolist()


@contextlib.contextmanager
def seeded_bootstrap() -> Iterator[None]:
  """rliable's bootstrap, seeded 0 through numpy's global generator, its warning silenced."""
  saved = np.random.get_state()  # noqa: NPY002  # rliable draws from the global generator.
  np.random.seed(0)  # noqa: NPY002
  try:
    with warnings.catch_warnings():
      warnings.filterwarnings(
        "ignore", message="random_state is deprecated", category=FutureWarning
      )
      yield
  finally:
    np.random.set_state(saved)  # noqa: NPY002


def _statistics(scores: np.ndarray) -> np.ndarray:
  from rliable import metrics  # noqa: PLC0415  # pandas and arch: only when aggregating.

  return np.array(
    [
      metrics.aggregate_iqm(scores),
      metrics.aggregate_median(scores),
      metrics.aggregate_mean(scores),
      metrics.aggregate_optimality_gap(scores),
    ]
  )


def _interval(point: Any, ci: np.ndarray, k: int | None = None) -> list[float]:
  if k is None:
    return [float(point), float(ci[0]), float(ci[1])]
  return [float(point[k]), float(ci[0, k]), float(ci[1, k])]


def _pooled(rows: Sequence[Mapping[str, Any]]) -> dict[tuple[str, str], list[float]]:
  """(entry, task) -> its normalised runs, every training seed's in the rows' order."""
  out: dict[tuple[str, str], list[float]] = {}
  for r in rows:
    out.setdefault((r["controller"], r["problem"]), []).extend(r["normalised"])
  return out


def _seeds(rows: Sequence[Mapping[str, Any]], entry: str) -> list[int]:
  """A learned entry's training seeds (its rows' `train_seed`), none for another."""
  return sorted({r["train_seed"] for r in rows if r["controller"] == entry and "train_seed" in r})


def aggregate(rows: Sequence[Mapping[str, Any]], problems: Mapping[str, Problem]) -> dict[str, Any]:
  """The `aggregate` section of benchmark.json from its rows (each with `normalised`).

  Returns:
    {"rule", "tasks", "left_out", "runs_per_task": {entry: runs}, "reps", "entries":
    {entry: {statistic: [point, low, high], "training_seeds"?, "per_seed"?: {seed: iqm}}},
    "performance_profile": {"thresholds", entry: {"fraction", "low", "high"}},
    "probability_of_improvement": {a: {b: [point, low, high]}}}; with no task every
    entry shares on its usual run count, only the rule, the tasks and why.
  """
  from rliable import library as rly  # noqa: PLC0415  # pandas and arch: only here.

  pooled = _pooled(rows)
  entries = list(dict.fromkeys(r["controller"] for r in rows))
  tasks = list(dict.fromkeys(r["problem"] for r in rows))
  shared = [t for t in tasks if all((e, t) in pooled for e in entries)]
  usual = {
    e: Counter(len(pooled[e, t]) for t in shared).most_common(1)[0][0] if shared else 0
    for e in entries
  }
  kept, left_out = [], []
  for t in tasks:
    odd = [e for e in entries if t in shared and len(pooled[e, t]) != usual[e]]
    if t in shared and not odd:
      kept.append(t)
    else:
      why = f"{len(pooled[odd[0], t])} runs, not {usual[odd[0]]}" if odd else (
        "not every entry ran it")  # fmt: skip
      left_out.append({"task": t, "why": why})
  out: dict[str, Any] = {"rule": __doc__, "tasks": kept, "left_out": left_out}
  if not kept:
    return out
  scores = {e: np.array([pooled[e, t] for t in kept]).T for e in entries}  # (runs, tasks)
  state = np.random.RandomState(0)
  with seeded_bootstrap():
    points, cis = rly.get_interval_estimates(scores, _statistics, reps=REPS, random_state=state)
  out.update(runs_per_task={e: usual[e] for e in entries}, reps=REPS, entries={})
  for e in entries:
    out["entries"][e] = {s: _interval(points[e], cis[e], k) for k, s in enumerate(_STATISTICS)}
    seeds = _seeds(rows, e)
    if seeds:
      out["entries"][e]["training_seeds"] = len(seeds)
      out["entries"][e]["per_seed"] = {
        str(seed): float(_statistics(np.array([
          next(r for r in rows if r["controller"] == e and r["problem"] == t
               and r["train_seed"] == seed)["normalised"] for t in kept]).T)[0])
        for seed in seeds
      }  # fmt: skip
  with seeded_bootstrap():
    fractions, bands = rly.create_performance_profile(scores, THRESHOLDS, reps=REPS)
  out["performance_profile"] = {
    "thresholds": THRESHOLDS.tolist(),
    **{
      e: {"fraction": fractions[e].tolist(), "low": bands[e][0].tolist(),
          "high": bands[e][1].tolist()}
      for e in entries
    },
  }  # fmt: skip
  from rliable import metrics  # noqa: PLC0415

  improvement: dict[str, dict[str, list[float]]] = {}
  for a in entries:
    improvement[a] = {}
    for b in entries:
      if a != b:
        pair = {f"{a},{b}": [scores[a], scores[b]]}
        with seeded_bootstrap():
          point, ci = rly.get_interval_estimates(
            pair, metrics.probability_of_improvement, reps=REPS, random_state=state
          )
        improvement[a][b] = _interval(point[f"{a},{b}"], ci[f"{a},{b}"][:, 0])
  out["probability_of_improvement"] = improvement
  return out


def runs_line(section: Mapping[str, Any]) -> str:
  """How many runs each task has: "10 runs each", or per entry where they differ."""
  counts = section["runs_per_task"]
  if len(set(counts.values())) == 1:
    return f"{next(iter(counts.values()))} runs each"
  return "runs per task: " + ", ".join(f"{e} {n}" for e, n in counts.items())


def entry_line(entry: str, statistics: Mapping[str, Any]) -> str:
  """An entry's name in the aggregate's table, with what its runs are over."""
  per_seed = statistics.get("per_seed")
  if per_seed is None:
    return entry
  if len(per_seed) == 1:
    return f"{entry} (one training seed: over its episodes only, not over the method)"
  each = ", ".join(f"{v:.3f}" for v in per_seed.values())
  return f"{entry} ({len(per_seed)} training seeds pooled; each seed's IQM: {each})"


def markdown_lines(section: Mapping[str, Any]) -> list[str]:
  """The aggregate as markdown: one table of the statistics, one of the improvements."""
  if not section.get("entries"):
    return ["", "No aggregate: no task was scored by every entry on the same number of runs."]
  lines = [
    "",
    f"Across {', '.join(section['tasks'])} ({runs_line(section)}, normalised to [0, 1]; 95% "
    f"stratified-bootstrap intervals, rliable, {section['reps']} resamples):",
    "",
    "| entry | runs per task | IQM | median | mean | optimality gap |",
    "|---|---|---|---|---|---|",
  ]
  for e, s in section["entries"].items():
    cells = [f"{s[k][0]:.3f} [{s[k][1]:.3f}, {s[k][2]:.3f}]" for k in _STATISTICS]
    lines.append(
      f"| {entry_line(e, s)} | {section['runs_per_task'][e]} | " + " | ".join(cells) + " |"
    )
  if section["left_out"]:
    lines += [
      "",
      "Left out: " + "; ".join(f"{x['task']} ({x['why']})" for x in section["left_out"]),
    ]
  names = list(section["entries"])
  # Columns by number, rows by number and name: entry names as headers (mpc[budget=4000],
  # a planner's settings) would make the table several pages wide.
  numbers = [f"({k})" for k in range(1, len(names) + 1)]
  lines += ["", "P(row improves on column):", "", "| | " + " | ".join(numbers) + " |",
            "|---" * (len(names) + 1) + "|"]  # fmt: skip
  for number, a in zip(numbers, names):
    cells = [
      ""
      if a == b
      else "{:.2f} [{:.2f}, {:.2f}]".format(*section["probability_of_improvement"][a][b])
      for b in names
    ]
    lines.append(f"| {number} {a} | " + " | ".join(cells) + " |")
  return lines
