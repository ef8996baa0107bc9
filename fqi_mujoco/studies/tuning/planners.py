"""The planners' tuning sweeps: one setting at a time, on the tuning seeds and starts only.

A full grid over a planner's settings (4 horizons x 4 noises x 3 knot counts x 3 sample
counts = 144 settings a problem) does not fit a laptop at an episode of up to a minute. So
each sweep is a coordinate search: from a base setting, it tries every value of the first
setting, keeps the best, then every value of the next with that one fixed, and so on, over
grids meant to hold each problem's best inside them (horizons 0.5 to 3 s, iLQG's from
0.2 s, noise down to 0.01, knots up to 10, samples 16 to 128). Scored like `tuning.sweep`:
one episode of each tuning seed 0..2 on a suite task, the arm's 5 tuning starts, so
nothing is tuned on a seed or start the benchmark scores. Each row is logged as it is
measured, and the best setting per problem is the preset its registration is given
(`problems.presets` names the registrations that keep an older sweep's choice). "Best" is
the highest mean, except on the last coordinate, the sample count (iLQG's: its
iterations), which multiplies the compute: there the smallest value within 2% of the best
mean's magnitude is taken, so a planner is not made four times slower for a gain inside
the seeds' noise (acrobot: 128 samples scored 662.9, 32 samples 652.0).

  fqi-mujoco tune mpc [--problems acrobot/swingup,...] [--out rows.json]
  fqi-mujoco tune fqi-scale [--out rows.json]   (fuzzy Q-iteration at a stated grid)
"""

from collections.abc import Callable, Sequence
import pathlib
import time
from typing import Any

import numpy as np

from fqi_mujoco import problems
from fqi_mujoco.controllers import entries, entry_text
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.scoring import score as scoring
from fqi_mujoco.storage import json_file, markdown, provenance

__all__ = ["SWEEPS", "coordinate_sweep"]

TUNING_SEEDS = (0, 1, 2)
_PROBLEMS = [
  "two_link_arm/stabilize",
  "pendulum/swingup",
  "cartpole/balance",
  "cartpole/swingup",
  "point_mass/easy",
  "acrobot/swingup",
]
_HORIZONS = [0.5, 1.0, 2.0, 3.0]
# iLQG's horizons reach below the samplers' 0.5 s: on a first grid of 0.5, 1 and 2 s its
# best sat on an edge on three of the six problems (the arm and point mass at 0.5 s,
# acrobot at 2 s). Its compute grows with the horizon: an iteration simulates 2 (D + nu)
# physics steps a control step for its differences, plus one roll-out per line-search step.
_ILQG_HORIZONS = [0.2, 0.3, 0.4, 0.5, 1.0, 2.0, 3.0]
# entry -> (the base setting, the coordinates in the order they are searched, problems).
Values = list[Any] | dict[str, list[Any]]
SWEEPS: dict[str, tuple[dict[str, Any], list[tuple[str, Values]], list[str]]] = {
  "mpc": (
    {"horizon_s": 1.0, "noise": 0.05, "knots": 4, "samples": 32},
    [
      ("horizon_s", _HORIZONS),
      ("noise", [0.01, 0.05, 0.1, 0.25]),
      ("knots", [4, 6, 10]),
      ("samples", [16, 32, 128]),
    ],
    _PROBLEMS,
  ),
  "cem": (
    {"horizon_s": 1.0, "noise": 0.1, "elite_fraction": 0.1, "samples": 32},
    [
      ("horizon_s", _HORIZONS),
      ("noise", [0.05, 0.1, 0.25]),
      ("elite_fraction", [0.05, 0.1, 0.25]),
    ],
    _PROBLEMS,
  ),
  "ilqg": (
    {"cost": "goal", "horizon_s": 1.0, "iterations": 1},
    [("cost", ["goal", "lqr"]), ("horizon_s", _ILQG_HORIZONS), ("iterations", [1, 2])],
    _PROBLEMS,
  ),
}


# Fuzzy Q-iteration's partition and model, on acrobot (its weakest task): spacing and actions
# first, then the discount and the velocity bounds (the registered ones clip 14-16% of the
# next velocities), the period, and last the grid, which multiplies the compute.
_CARTPOLE_GRIDS = [(11, 31, 11, 21), (15, 41, 15, 27), (21, 51, 21, 33)]
SWEEPS["fqi"] = (
  {},
  [
    ("spacing", ["even", "packed"]),
    ("action_levels", [3, 5]),
    ("gamma", [0.98, 0.99]),
    (
      "velocity_bounds",
      {
        "acrobot/swingup": [(12.0, 24.0), (16.0, 32.0), (20.0, 40.0)],
        "cartpole/swingup": [(5.0, 15.0), (7.0, 20.0), (10.0, 25.0)],
      },
    ),
    ("action_repeat", [3, 5, 10]),
    (
      "sizes",
      {
        "acrobot/swingup": [(31, 31, 21, 21), (41, 41, 27, 27), (51, 51, 33, 33)],
        "cartpole/swingup": _CARTPOLE_GRIDS,
      },
    ),
  ],
  ["acrobot/swingup", "cartpole/swingup"],
)
# Fuzzy Q-iteration at the largest grid of cartpole's `fqi` sweep (742,203 cores): what
# the paper's method reaches there, the grid and so most of the compute fixed. From that
# sweep's setting at the grid, the force levels, then gamma, each at its best mean (no
# tie rule: the sweep asks for the score at a stated grid). Cartpole only: acrobot's `fqi`
# sweep already chose its largest grid, where a row takes about 13 minutes here.
SWEEPS["fqi-scale"] = (
  {
    "spacing": "packed",
    "action_levels": 5,
    "gamma": 0.99,
    "velocity_bounds": (5.0, 15.0),
    "action_repeat": 5,
    "sizes": _CARTPOLE_GRIDS[-1],
  },
  [("action_levels", [5, 7, 9]), ("gamma", [0.99, 0.995])],
  ["cartpole/swingup"],
)
# The sampling planners with fuzzy Q-iteration's value at the horizon's end
# (`planner_entry.PlanSettings.terminal`): its weight first, then how short the horizon
# can be with it, the noise and the samples. Swept as the entries `mpc` and `cem`.
_TERMINAL_PROBLEMS = ["acrobot/swingup", "pendulum/swingup", "cartpole/swingup"]
# Horizons a whole number of each problem's control steps (pendulum's Ts is 0.02 s).
# Acrobot's ranges reach further: its bests sat at the first ranges' ends (weight 10,
# horizon 1 s, noise 0.25), so each is extended past them.
_TERMINAL_HORIZONS = {
  "acrobot/swingup": [0.25, 0.5, 1.0, 1.5, 2.0],
  "pendulum/swingup": [0.2, 0.5, 1.0],
  "cartpole/swingup": [0.25, 0.5, 1.0],
}
_TERMINAL_WEIGHTS = [0.01, 0.1, 1.0, 10.0]


def _per_problem(values: list[Any], acrobot: list[Any]) -> dict[str, list[Any]]:
  """`values` for every terminal problem, and acrobot's wider range."""
  return {name: acrobot if name == "acrobot/swingup" else values for name in _TERMINAL_PROBLEMS}


# The sampler's cartpole swingup reaches further too: its first sweep's bests sat at the
# ends of its horizons and samples (1 s, 64 samples: 873.9).
SWEEPS["mpc-terminal"] = (
  {"terminal": "fqi", "horizon_s": 0.5, "noise": 0.1, "knots": 4, "samples": 32},
  [
    ("terminal_weight", _per_problem(_TERMINAL_WEIGHTS, [*_TERMINAL_WEIGHTS, 100.0])),
    ("horizon_s", {**_TERMINAL_HORIZONS, "cartpole/swingup": [0.25, 0.5, 1.0, 1.5, 2.0]}),
    ("noise", _per_problem([0.05, 0.1, 0.25], [0.05, 0.1, 0.25, 0.5])),
    (
      "samples",
      {**_per_problem([16, 32, 64], [16, 32, 64, 128]), "cartpole/swingup": [16, 32, 64, 128]},
    ),
  ],
  _TERMINAL_PROBLEMS,
)
SWEEPS["cem-terminal"] = (
  {"terminal": "fqi", "horizon_s": 0.5, "noise": 0.1, "elite_fraction": 0.1, "samples": 32},
  [
    ("terminal_weight", _TERMINAL_WEIGHTS),
    ("horizon_s", _TERMINAL_HORIZONS),
    ("elite_fraction", [0.05, 0.1, 0.25]),
  ],
  _TERMINAL_PROBLEMS,
)
# A sweep's key is its entry's name, except these, which sweep an entry under another key.
_ENTRY_OF = {"mpc-terminal": "mpc", "cem-terminal": "cem", "fqi-scale": "fqi"}
# The sweeps whose last coordinate also takes the best mean (see `_chosen`).
_BEST_MEAN_ONLY = {"fqi-scale"}
# fqi solves offline in prepare: one controller, prepared once, is scored on this many
# seeds from 0 in one call (a planner, which prepares nothing, is made afresh per seed).
_ONE_PREPARATION = {"fqi": 10}


def _name(entry: str, settings: dict[str, Any]) -> str:
  """The entry's name with the settings, as the command line writes it (the sweep's key
  mapped to its entry: "mpc-terminal" sweeps "mpc")."""
  return entry_text.join_settings(_ENTRY_OF.get(entry, entry), tuple(settings.items()))


def _tuning_return(name: str, problem: problems.Problem) -> tuple[float, dict[str, Any]]:
  """The mean return of one episode of each tuning seed, or of the tuning starts; and,
  for an entry prepared once, its minimum, offline seconds and settings' report."""
  found = entries.entry(name)
  base = found.base_name
  if base in _ONE_PREPARATION and not problem.protocol.fixed:
    row, _ = scoring.score(found, problem, episodes=_ONE_PREPARATION[base], seed=0, tuning=True)
    more = {k: row[k] for k in ("min", "offline_s", "offline_transitions", "settings")}
    return float(np.mean(row["returns"])), more
  returns: list[float] = []
  for seed in [0] if problem.protocol.fixed else TUNING_SEEDS:
    row, _ = scoring.score(found, problem, episodes=1, seed=seed, tuning=True)
    returns += row["returns"]
  return float(np.mean(returns)), {}


TIE = 0.02  # On the last coordinate, the smallest value within 2% of the best mean.


def _chosen(
  entry: str, best: dict[str, Any], key: str, values: list[Any], tried: dict[str, float], last: bool
) -> Any:
  """The value of `key` kept: the best mean; on the last coordinate, the smallest value
  within TIE of it (in a sweep of `_BEST_MEAN_ONLY`, the best mean there too)."""
  means = {v: tried[_name(entry, {**best, key: v})] for v in values}
  top = max(means.values())
  if not last or entry in _BEST_MEAN_ONLY:
    return max(values, key=lambda v: means[v])
  return min(v for v in values if means[v] >= top - TIE * abs(top))


def coordinate_sweep(
  entry: str,
  *,
  problem_names: Sequence[str] | None = None,
  out: pathlib.Path | None = None,
  log: Callable[[str], object] = print,
) -> str:
  """Searches the entry's settings one at a time on each problem; a markdown table of every
  setting tried, and the best per problem. `out` keeps the rows as JSON as they come.

  Raises:
    ValidationError: an unknown entry or problem.
  """
  if entry not in SWEEPS:
    raise ValidationError(f"entry must be one of {sorted(SWEEPS)}, got {entry!r}")
  base, coordinates, names = SWEEPS[entry]
  for problem_name in problem_names or []:
    if problem_name not in names:
      raise ValidationError(f"problems: {problem_name!r} is not one of {names} for {entry}")
  rows: list[dict[str, Any]] = []
  best_rows = []
  for problem_name in problem_names or names:
    problem = problems.named(problem_name)
    best, tried = dict(base), {}
    for key, given in coordinates:
      # A coordinate's values are one list for every problem, or a list per problem.
      values = given[problem_name] if isinstance(given, dict) else given
      for value in values:
        settings = {**best, key: value}
        name = _name(entry, settings)
        if name not in tried:
          start = time.perf_counter()
          tried[name], more = _tuning_return(name, problem)
          rows.append(
            {
              "problem": problem_name,
              "settings": settings,
              "mean": tried[name],
              "seconds": time.perf_counter() - start,
              **({"more": more} if more else {}),
            }
          )
          log(f"{problem_name} {name}: {tried[name]:.1f} ({rows[-1]['seconds']:.0f} s)")
          if out is not None:
            json_file.write_json(out, {"entry": entry, "rows": rows, **provenance.record()})
      last = key == coordinates[-1][0]
      best[key] = _chosen(entry, best, key, values, tried, last)
    best_rows.append((problem_name, _name(entry, best), f"{tried[_name(entry, best)]:.1f}"))
  table = markdown.table(
    "problem | settings | mean return (tuning seeds) | seconds",
    [
      (r["problem"], _name(entry, r["settings"]), f"{r['mean']:.1f}", f"{r['seconds']:.0f}")
      for r in rows
    ],
  )
  chosen = markdown.table("problem | chosen | mean return (tuning seeds)", best_rows)
  return f"{table}\n{chosen}"
