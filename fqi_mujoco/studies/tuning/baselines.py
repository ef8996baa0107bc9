"""The baselines' tuning sweeps: small grids of settings, scored on tuning seeds only.

The benchmark scores on seeds 100 onwards (the arm: x0 and the study's 30 rest starts);
the sweeps here use seeds 0..2 (the arm: 5 rest starts off the study's grid, its
protocol's `tuning_starts`), so no default is chosen on the seeds or starts it is scored
on.
Each sweep prints one markdown row per (setting, problem) with the mean return (and keeps
them with `--out FILE.json`, which the site's tuning page, docs/results/tuning.md, renders);
what they chose is each entry's class defaults and, per problem, the presets of its
registration (`problems/registry.py`, with `problems/presets.py`'s SAC settings).

  fqi-mujoco tune lqr
  fqi-mujoco tune mpc   (and cem, ilqg: `planner_tuning`, one setting at a time)
  fqi-mujoco tune sac --models DIR [--problems P,...] [--settings I,...]

SAC trains one model per (setting, problem), with the benchmark's training seed and
budget, and saves it in DIR as `sac-SETTING--DOMAIN-TASK.zip`, so the sweep resumes where
it stopped and the chosen setting's models are the ones the benchmark then loads (its
held-out part is the episodes it is scored on). `--problems` and `--settings` split the
sweep across processes.
"""

from collections.abc import Callable, Sequence
import functools
import itertools
import pathlib
import tempfile
import time
from typing import Any

import numpy as np

from fqi_mujoco import problems, validation
from fqi_mujoco.controllers import Entry, EntryOptions, file_name
from fqi_mujoco.controllers.interface import DEFAULT_TRAIN_STEPS, Controller
from fqi_mujoco.controllers.lqr import LQR
from fqi_mujoco.controllers.sac import SoftActorCritic
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem, presets
from fqi_mujoco.scoring import score as scoring
from fqi_mujoco.storage import json_file, markdown, provenance

__all__ = ["GRIDS", "label", "sweep"]

TUNING_SEEDS = (0, 1, 2)
# SAC's settings: the library's defaults, gSDE and a random warm-up (`problems.presets`:
# exploration for sparse rewards).
_SAC_SETTINGS: list[dict[str, Any]] = [
  {},
  presets.SAC_GSDE["hyperparameters"],
  presets.SAC_WARM_UP["hyperparameters"],
]

# entry -> (maker, grid of settings, problems it is tuned on). The maker takes the
# problem, the setting and a learned entry's options (its budget, models folder, log).
Maker = Callable[[Problem, dict[str, Any], EntryOptions], Controller]
GRIDS: dict[str, tuple[Maker, dict[str, list[Any]], list[str]]] = {
  "lqr": (
    lambda problem, settings, __: LQR(**settings, goal=problem.goal),
    {"q_scale": [0.1, 1.0, 10.0], "r_scale": [0.1, 1.0, 10.0]},
    ["two_link_arm/stabilize", "cartpole/balance", "point_mass/easy"],
  ),
  "sac": (
    lambda problem, settings, options: SoftActorCritic(
      problem,
      train_steps=options.train_steps,
      hyperparameters=settings["hyperparameters"],
      model_path=options.model_path(f"sac-{file_name(label(settings))}", problem),
      log=options.log,
    ),
    {"hyperparameters": _SAC_SETTINGS},
    ["two_link_arm/stabilize", "pendulum/swingup", "cartpole/swingup"],
  ),
}


LEARNED = ("sac",)  # The entries whose sweeps train, and so take a budget and a folder.


def _check_writable_folder(folder: pathlib.Path) -> None:
  """Refuses, before any training, a models folder that cannot hold the trained models."""
  if folder.exists() and not folder.is_dir():
    raise ValidationError(f"models {str(folder)!r} exists and is not a folder")
  try:
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=folder):
      pass
  except OSError as e:
    raise ValidationError(f"models {str(folder)!r} cannot be written: {e.strerror or e}") from None


def label(settings: dict[str, Any]) -> str:
  """A setting as the tables write it: "q_scale 10, r_scale 0.1"; SAC's overrides
  likewise, and "defaults" for none."""

  def items(mapping: dict[str, Any]) -> list[str]:
    out = []
    for k, v in mapping.items():
      if isinstance(v, dict):
        out += items(v)
      else:
        out.append(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}")
    return out

  return ", ".join(items(settings)) or "defaults"


def _make(
  make: Maker, settings: dict[str, Any], problem: Problem, options: EntryOptions
) -> Controller:
  return make(problem, settings, options)


def _settings_of(grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
  keys = sorted(grid)
  return [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]


def sweep(
  name: str,
  *,
  problem_names: Sequence[str] | None = None,
  setting_indices: Sequence[int] | None = None,
  models: pathlib.Path | None = None,
  train_steps: int | None = None,
  out: pathlib.Path | None = None,
  log: Callable[[str], object] = print,
) -> str:
  """Scores the entry's grid (or the settings at `setting_indices`) on its tuning problems
  (or `problem_names`); a markdown table. `models` keeps a learned entry's models (a
  temporary folder if None); `train_steps` is its budget (None: the benchmark's). `out`
  keeps the rows as JSON as they come, as the planners' sweeps do
  ({"entry", "rows": [{"problem", "settings", "mean", "seconds"}]}).

  Raises:
    ValidationError: an unknown entry, problem or setting index, a budget or models folder
      given to an entry that does not train, a bad budget, or a models folder that cannot
      be written (checked before any training).
  """
  if name not in GRIDS:
    raise ValidationError(f"entry must be one of {sorted(GRIDS)}, got {name!r}")
  if name not in LEARNED and (models is not None or train_steps is not None):
    given = "models" if models is not None else "train_steps"
    raise ValidationError(f"{given} applies only to the entries that train ({', '.join(LEARNED)})")
  train_steps = DEFAULT_TRAIN_STEPS if train_steps is None else train_steps
  train_steps = validation.integer("train_steps", train_steps, low=1)
  if models is not None:
    _check_writable_folder(models)
  make, grid, names = GRIDS[name]
  all_settings = _settings_of(grid)
  indices = range(len(all_settings)) if setting_indices is None else setting_indices
  for i in indices:
    if not 0 <= i < len(all_settings):
      raise ValidationError(f"settings: index {i} is not in 0..{len(all_settings) - 1}")
  for problem_name in problem_names or []:
    if problem_name not in names:
      raise ValidationError(f"problems: {problem_name!r} is not one of {names} for {name}")
  with tempfile.TemporaryDirectory() as scratch:
    folder = pathlib.Path(scratch) if models is None else models
    options = EntryOptions(train_steps=train_steps, models=folder, log=log)
    rows, records = [], []
    for i in indices:
      settings = all_settings[i]
      for problem_name in problem_names or names:
        problem = problems.get(*problem_name.split("/"))
        start = time.perf_counter()
        returns = []
        factory = functools.partial(_make, make, settings)
        entry = Entry(f"{name} {label(settings)}", factory, False, True, name == "sac", {})
        # Fixed starts: all the tuning starts, once; else one episode of each tuning seed.
        for seed in [0] if problem.protocol.fixed else TUNING_SEEDS:
          row, _ = scoring.score(
            entry, problem, episodes=1, seed=seed, tuning=True, options=options
          )
          returns += row["returns"]
        seconds = time.perf_counter() - start
        rows.append((label(settings), problem_name, f"{np.mean(returns):.1f}", f"{seconds:.0f}"))
        log(f"{rows[-1]}")
        records.append(
          {"problem": problem_name, "settings": settings, "mean": float(np.mean(returns)),
           "seconds": seconds}
        )  # fmt: skip
        if out is not None:
          json_file.write_json(out, {"entry": name, "rows": records, **provenance.record()})
  return markdown.table("settings | problem | mean return (tuning seeds) | seconds", rows)
