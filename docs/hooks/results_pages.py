"""The documentation's results, rendered from committed results files, never typed.

`docs/hooks/pages.py` writes, after each marker `<!-- results:KIND:PATH -->` of a page,
the markdown rendered here from the file at PATH (under `docs/results/data/`), and the
README's headline table is the same rendering; `tests/docs/` checks that a page's numbers
are its file's.

- `benchmark`: a benchmark.json's table and its aggregate across tasks;
- `headline`: the best entry per problem of a benchmark.json, short;
- `real_time`: a real-time benchmark.json's rows, either mode, with what each records;
- `targets`: the planners' held-out targets (`targets.json`, typed by `targets.py`)
  against a benchmark.json's best planner row per problem;
- `sweep`: a planner sweep's rows (`fqi-mujoco tune mpc --out FILE.json`) and the setting
  it chose per problem;
- `leaderboard`: a leaderboard.json's table;
- `robustness`: a robustness.json's scores per problem, then their 95% intervals;
- `robustness_shared`: a coarser robustness.json (the planners' grid) beside the other
  entries of `robustness/robustness.json`, each score over the values both grids ran;
- `consistency`: the consistency study's study.json, its table of cells;
- `cluster_time`: `study cluster-time`'s projection.json, its projection and calibration;
- `reproduction`: a `reproduce` run's results.json beside the paper's claims;
- `published`: other methods' published scores on the same tasks, each with its source;
- `bench`: a `fqi-mujoco bench --json` report, as the command prints it;
- `per_seed`: a one-problem benchmark.json's returns seed by seed (or start by start),
  each entry a numbered column, with the best return any of them reached from each;
- `per_second`: a one-problem benchmark.json's first episode (the trajectory each cell
  keeps beside it for its video), each entry's rewards summed second by second.

Each kind is the same function the study writes its own `.md` with, so a page shows what
the run's folder shows. It lives beside the site, not in the package: it renders this
repository's committed files and nothing a user's run needs.
"""

import hashlib
import json
import pathlib
import re
from typing import Any

import targets

from fqi_mujoco.errors import ValidationError
from fqi_mujoco.storage import markdown, trajectory_files
from fqi_mujoco.studies import cluster_time, consistency, leaderboard
from fqi_mujoco.studies.benchmark import study as benchmark
from fqi_mujoco.studies.benchmark import tables as benchmark_tables
from fqi_mujoco.studies.robustness import intervals as robustness_intervals
from fqi_mujoco.studies.robustness.scores import FILTERED, NOMINAL, markdown_tables, scores

_DATA = pathlib.Path(__file__).resolve().parents[1] / "results" / "data"

__all__ = ["MARKER", "render"]

MARKER = re.compile(r"<!-- results:(?P<kind>\w+):(?P<path>[^ ]+) -->")


def _benchmark(payload: dict[str, Any]) -> str:
  return benchmark.markdown_report(
    payload["rows"], payload["aggregate"], payload.get("infeasible", [])
  )


def _headline(payload: dict[str, Any]) -> str:
  """The best entry per problem (by mean), with its spread and its online cost."""
  rows = [r for r in payload["rows"] if r.get("budget") is None]
  out = []
  for problem in dict.fromkeys(r["problem"] for r in rows):
    r = max((r for r in rows if r["problem"] == problem), key=lambda r: r["mean"])
    cell = benchmark_tables.success_cell(r)
    held = f" ({cell} held)" if cell else ""
    out.append(
      (problem, r["controller"], f"{r['mean']:.1f}{held}", f"{r['min']:.1f}",
       f"{r['iqm']:.1f} [{r['ci95'][0]:.1f}, {r['ci95'][1]:.1f}]",
       f"{r['online_ms_median']:.1f}")
    )  # fmt: skip
  return markdown.table(
    "problem | best entry | mean | min | IQM [95% CI] | online ms (median)", out
  )


def _setting(settings: dict[str, Any]) -> str:
  """A sweep's setting as "key value, ...": a nested group (SAC's `hyperparameters`) by its
  own keys, and "defaults" for none."""
  items = [_setting(v) if isinstance(v, dict) else f"{k} {v}" for k, v in settings.items()]
  return ", ".join(i for i in items if i != "defaults") or "defaults"


def _sweep(payload: dict[str, Any]) -> str:
  entry = payload["entry"]
  rows = [
    (r["problem"], _setting(r["settings"]), f"{r['mean']:.1f}", f"{r['seconds']:.0f}")
    for r in payload["rows"]
  ]
  return f"`{entry}`, one setting at a time:\n\n" + markdown.table(
    "problem | settings | mean return (tuning seeds) | seconds", rows
  )


def _targets(payload: dict[str, Any]) -> str:
  """Each target of `targets.json` against the best planner row of its problem (or its
  named planner's best row); a problem the file has no row of is left out."""
  out = []
  for target in targets.load(_DATA / "targets.json"):
    mine = [r for r in payload["rows"] if target.judges(r)]
    if not mine:
      continue
    best = max(mine, key=target.rank)
    verdict = "met" if target.met(best) else "**missed**"
    out.append((target.problem, target.text(), best["controller"], target.measured(best), verdict))
  return markdown.table("problem | target | best planner | measured | verdict", out)


def _real_time(payload: dict[str, Any]) -> str:
  """A real-time run's rows: the score, the real-time factor and what its mode records (the
  hold mode's missed deadlines and held steps; the agent's replans, the plan's age when
  applied and the steps without a plan)."""
  rows = payload["rows"]
  if all(r["real_time"].get("mode") == "agent" for r in rows):
    cells = [
      (r["controller"], r["problem"], f"{r['mean']:.1f}", f"{r['min']:.1f}",
       f"{r['real_time']['factor']:.2f}", f"{r['real_time']['replans_per_s']:.0f}",
       f"{_ms(r['real_time']['plan_age_ms_median'])} / {_ms(r['real_time']['plan_age_ms_p99'])}",
       f"{r['real_time']['no_plan_steps']:,}")
      for r in rows
    ]  # fmt: skip
    header = (
      "controller | problem | mean | min | real-time factor | replans a second"
      " | plan age, ms (median / p99) | steps without a plan"
    )
    # A run with an LQR catch also says how many steps it held and what its check cost.
    if any("caught_steps" in r["real_time"] for r in rows):
      cells = [
        (*c, f"{r['real_time'].get('caught_steps', 0):,}",
         f"{_ms(r['real_time'].get('catch_ms_median'), 1)} / "
         f"{_ms(r['real_time'].get('catch_ms_p99'), 1)}")
        for c, r in zip(cells, rows)
      ]  # fmt: skip
      header += " | steps the catch held | catch's check, ms (median / p99)"
    return markdown.table(header, cells) + _machine(payload)
  cells = [
    (r["controller"], r["problem"], f"{r['mean']:.1f}", f"{r['min']:.1f}",
     f"{r['real_time']['factor']:.2f}", f"{r['real_time']['missed_deadlines']:,}",
     f"{r['real_time']['held_steps']:,}")
    for r in rows
  ]  # fmt: skip
  header = "controller | problem | mean | min | real-time factor | missed deadlines | held steps"
  return markdown.table(header, cells) + _machine(payload)


def _ms(value: float | None, digits: int = 0) -> str:
  """Milliseconds for a table; "-" where none was recorded (no step used a plan)."""
  return "-" if value is None else f"{value:.{digits}f}"


def _machine(payload: dict[str, Any]) -> str:
  """The line that says what measured a real-time run, from its manifest."""
  m = payload.get("machine")
  if not m:
    return ""
  return (
    f"\nMeasured on {m['cpu']}, {m['cores']} cores: Python {m['python']}, MuJoCo "
    f"{m['mujoco']}, dm_control {m['dm_control']}, numpy {m['numpy']}, fqi-mujoco "
    f"{m['fqi_mujoco']}.\n"
  )


def _value_key(value: float) -> int:
  # A value in millionths: how a run's seed names it, so that the same value of two grids
  # (0.1 of 0.0-0.2 in 3 steps and in 5) is one key, as their runs are the same runs.
  return round(value * 1_000_000)


def _robustness_shared(payload: dict[str, Any]) -> str:
  """A coarser grid's scores beside the main grid's other entries, every score over the
  values both grids ran (and the same starts and seeds, so the shared runs are the same
  runs): a 3-step grid's 0.5, 1 and 1.5 against a 5-step grid's five values would not
  compare like with like."""
  main = json.loads((_DATA / "robustness" / "robustness.json").read_text())
  criteria = payload["criteria"]
  if payload["seed"] != main["seed"] or payload["starts"] != main["starts"]:
    raise ValidationError("robustness_shared: the two grids must share their seed and starts")
  shared = {}
  for c in criteria:
    mine = {_value_key(v) for v in payload["values"][c]}
    theirs = {_value_key(v) for v in main["values"].get(c, [])}
    if not mine <= theirs:
      raise ValidationError(f"robustness_shared: {c}'s values are not all in the main grid")
    shared[c] = mine
  shared[FILTERED] = shared.get("measurement_noise", set())
  own = {r["controller"] for r in payload["runs"]}
  problems = {r["problem"] for r in payload["runs"]}

  def kept(r: dict[str, Any]) -> bool:
    if r["controller"] in own or r["problem"] not in problems:
      return False
    return r["criterion"] == NOMINAL or _value_key(r["value"]) in shared[r["criterion"]]

  rows = scores([*filter(kept, main["runs"]), *payload["runs"]], criteria)
  return markdown_tables(rows, criteria)


def _reproduction(payload: dict[str, Any]) -> str:
  """The paper's claims (Section VI) beside a `reproduce` run's results.json."""
  serial, parallel, loop = payload["serial"], payload["parallel"], payload["closed_loop"]
  sets, actions = payload["n_sets"], payload["n_actions"]
  held = (
    f"in the goal box for good from t = {loop['time_to_goal_s']:g} s"
    if loop["stays_in_goal"]
    else "never in the goal box for good"
  )
  rows = [
    ("fuzzy sets x discrete actions", "12 x 12 x 7 x 7 = 7056 x 9",
     f"{sets} x {actions} ({payload['n_transitions']:,} transitions from MuJoCo)"),
    ("serial fuzzy Q-iteration (Fig. 4)",
     "within the plotted tolerance in under 200 iterations",
     f"within {payload['tolerance']:g} of theta\\* at iteration "
     f"{serial['iterations_to_tolerance']}"),
    ("parallel fuzzy Q-iteration (Fig. 4)", "about 300 iterations",
     f"within {payload['tolerance']:g} of theta\\* at iteration "
     f"{parallel['iterations_to_tolerance']}"),
    ("cost of one iteration", "about the same for both",
     f"serial {1e3 * serial['solve_seconds'] / serial['iterations']:.2f} ms, parallel "
     f"{1e3 * parallel['solve_seconds'] / parallel['iterations']:.2f} ms (the mean sweep "
     f"of each run; the two solves run at once, one core each)"),
    ("same fixed point", "yes (Props. 1-2)",
     f"the two results {payload['max_abs_difference_parallel_serial']:.1e} apart; theta\\* "
     f"certified to a Bellman residual of {payload['theta_star_residual']:.1e}"),
    ("stabilisation from x0 = [-pi, -pi, 0, 0] (Fig. 3)",
     "both links reach the goal and stay; settles within a few seconds",
     f"{held}; discounted return {loop['discounted_return']:.2f}"),
  ]  # fmt: skip
  return markdown.table(" | paper | fqi-mujoco", rows)


def _published(payload: dict[str, Any]) -> str:
  """Published scores of other methods on the same tasks, each with its source."""
  model = {"learned": "learned (their seeds and budget)", "true": "true simulator"}
  rows = [
    (r["task"], r["method"], f"{r['score']:.1f}", model[r["model"]], r["runs"], r["budget"],
     r["source"])
    for r in payload["rows"]
  ]  # fmt: skip
  return markdown.table("task | method | score | model | runs | budget | source", rows)


def _runs_of(row: dict[str, Any]) -> list[str]:
  """How a row's runs are named: their seeds, or with fixed starts each start's state."""
  if "starts" in row:
    return ["x0 = (" + ", ".join(f"{v:g}" for v in s["x0"]) + ")" for s in row["starts"]]
  return [str(s) for s in row["seeds"]]


def _per_seed(payload: dict[str, Any]) -> str:
  """Each seed's return under each entry (numbered columns, named beneath, since entry
  names are too long for headers), the best of them per seed, and each column's mean and
  minimum. The best column bounds from below what any controller can reach from those
  starts; its mean is the best mean these entries show together. With fixed starts, a
  line per start, named by its state.

  Raises:
    ValidationError: rows of more than one problem, or entries scored on different seeds
      or starts.
  """
  rows = [r for r in payload["rows"] if r.get("budget") is None]
  if len({r["problem"] for r in rows}) != 1:
    raise ValidationError("per_seed: the file must hold the rows of exactly one problem")
  seeds = _runs_of(rows[0])
  if any(_runs_of(r) != seeds for r in rows):
    raise ValidationError("per_seed: every entry must be scored on the same seeds or starts")
  columns = [r["returns"] for r in rows]
  best = [max(values) for values in zip(*columns, strict=True)]
  columns.append(best)

  def summary(name: str, of: Any) -> tuple[str, ...]:
    return (f"**{name}**", *(f"**{of(c):.1f}**" for c in columns))

  cells = [(s, *(f"{c[i]:.1f}" for c in columns)) for i, s in enumerate(seeds)]
  cells += [summary("mean", lambda c: sum(c) / len(c)), summary("min", min)]
  run = "start" if "starts" in rows[0] else "seed"
  header = " | ".join([run, *(f"({i + 1})" for i in range(len(rows))), "best of them"])
  legend = "\n".join(f"- ({i + 1}) `{r['controller']}`" for i, r in enumerate(rows))
  return f"{markdown.table(header, cells)}\n{legend}\n"


def _per_second(payload: dict[str, Any], folder: pathlib.Path) -> str:
  """Each entry's first episode, its rewards summed over each second (numbered columns,
  named beneath), and the episode's return: where in the episode an entry earns or loses.

  The trajectories are the files the run recorded beside its benchmark.json (`files`),
  each checked against its recorded sha256.

  Raises:
    ValidationError: rows of more than one problem, first episodes of different seeds, or
      a trajectory that is missing, unrecorded or not the one the run wrote.
  """
  rows = [r for r in payload["rows"] if r.get("budget") is None]
  if len({r["problem"] for r in rows}) != 1:
    raise ValidationError("per_second: the file must hold the rows of exactly one problem")
  if len({r["seeds"][0] for r in rows}) != 1:
    raise ValidationError("per_second: every entry's first episode must have the same seed")
  recorded = payload.get("files", {})
  columns = []
  for r in rows:
    key = benchmark.cell_key(r["controller"], r["problem"], r.get("train_seed"))
    name = benchmark.trajectory_path(key)
    record = recorded.get(name.removesuffix(".npz"))
    path = folder / name
    if record is None or not path.is_file():
      raise ValidationError(f"per_second: {name} is not recorded beside {folder}")
    if hashlib.sha256(path.read_bytes()).hexdigest() != record["sha256"]:
      raise ValidationError(f"per_second: {name} is not the file the run recorded")
    trajectory = trajectory_files.load(path)
    per_second = int(round(1.0 / float(trajectory.times[1] - trajectory.times[0])))
    columns.append(trajectory.rewards.reshape(-1, per_second).sum(axis=1))
  if len({len(c) for c in columns}) != 1:
    raise ValidationError("per_second: the entries' first episodes have different lengths")
  cells = [(f"{i}-{i + 1}", *(f"{c[i]:.1f}" for c in columns)) for i in range(len(columns[0]))]
  cells.append(("**return**", *(f"**{c.sum():.1f}**" for c in columns)))
  header = " | ".join(["second", *(f"({i + 1})" for i in range(len(rows)))])
  legend = "\n".join(f"- ({i + 1}) `{r['controller']}`" for i, r in enumerate(rows))
  seed = rows[0]["seeds"][0]
  return f"Seed {seed}, each entry's first episode:\n\n{markdown.table(header, cells)}\n{legend}\n"


def _bench(payload: dict[str, Any]) -> str:
  """A `fqi-mujoco bench --json` report, as the command prints it."""
  from fqi_mujoco.studies.speed import table as speed_table  # noqa: PLC0415  # scipy: here only.

  return f"```text\n{speed_table.format_table(payload).rstrip()}\n```"


_KINDS = {
  "benchmark": _benchmark,
  "consistency": lambda payload: consistency.markdown_table(payload["cells"]),
  "cluster_time": cluster_time.markdown_table,
  "leaderboard": lambda payload: leaderboard.markdown_table(payload["rows"]),
  "robustness": lambda payload: robustness_intervals.markdown_report(
    payload["scores"], payload["intervals"], payload["criteria"]
  ),
  "robustness_shared": _robustness_shared,
  "headline": _headline,
  "sweep": _sweep,
  "targets": _targets,
  "real_time": _real_time,
  "reproduction": _reproduction,
  "published": _published,
  "bench": _bench,
  "per_seed": _per_seed,
}
# Kinds that also read the files the run wrote beside the JSON.
_FROM_FOLDER = {"per_second": _per_second}


def render(kind: str, path: pathlib.Path) -> str:
  """The markdown of a results file of `kind` (the module docstring).

  Raises:
    ValidationError: an unknown kind, or a file that is missing or not JSON.
  """
  if kind not in {**_KINDS, **_FROM_FOLDER}:
    kinds = sorted({**_KINDS, **_FROM_FOLDER})
    raise ValidationError(f"results kind must be one of {kinds}, got {kind!r}")
  try:
    payload = json.loads(path.read_text())
  except (OSError, json.JSONDecodeError) as e:
    raise ValidationError(f"results file {str(path)!r} cannot be read as JSON: {e}") from None
  if kind in _FROM_FOLDER:
    return _FROM_FOLDER[kind](payload, path.parent)
  return _KINDS[kind](payload)
