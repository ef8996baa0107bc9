"""The baselines' tuning sweeps: small grids of settings, scored on tuning seeds only.

The benchmark scores on seeds 100 onwards (the arm: x0 and the study's 30 rest starts);
the sweeps here use seeds 0..2 (the arm: 5 rest starts off the study's grid,
`ARM_TUNING_STARTS`), so no default is chosen on the seeds or starts it is scored on.
Each sweep prints one markdown row per (setting, problem) with the mean return; the README
shows the tables and the defaults they chose (`controllers.DEFAULTS`).

  python -m fqi_mujoco.experiments.tuning lqr
  python -m fqi_mujoco.experiments.tuning mpc
  python -m fqi_mujoco.experiments.tuning sac --models DIR [--problems P,...] [--settings I,...]

SAC trains one model per (setting, problem), with the benchmark's training seed and
budget, and saves it in DIR as `sac-SETTING--DOMAIN-TASK.zip`, so the sweep resumes where
it stopped and the chosen setting's models are the ones the benchmark then loads (its
held-out part is the episodes it is scored on). `--problems` and `--settings` split the
sweep across processes.
"""

import argparse
from collections.abc import Callable, Sequence
import functools
import itertools
import pathlib
import tempfile
import time
from typing import Any

import numpy as np

from fqi_mujoco.errors import ValidationError
from fqi_mujoco.experiments import paper_setup, problems, scoring
from fqi_mujoco.experiments.controllers import EntryOptions, file_name, sac
from fqi_mujoco.experiments.controllers.interface import Controller
from fqi_mujoco.experiments.controllers.lqr import LQR
from fqi_mujoco.experiments.controllers.mpc import SamplingMPC
from fqi_mujoco.experiments.controllers.sac import DEFAULT_TRAIN_STEPS, SoftActorCritic
from fqi_mujoco.experiments.problems import Problem
from fqi_mujoco.storage import markdown

__all__ = ["ARM_TUNING_STARTS", "GRIDS", "label", "sweep"]

TUNING_SEEDS = (0, 1, 2)
# The arm's tuning starts, at rest: (q1, q2) in degrees halfway between the study's grid
# of scored rest starts (q1 in -150..150 by 60, q2 in -144..144 by 72), so none is scored.
_ARM_TUNING_DEGREES = [(-120, -108), (-60, 36), (0, 180), (60, -36), (120, 108)]
ARM_TUNING_STARTS = np.array(
  [[np.deg2rad(q1), np.deg2rad(q2), 0.0, 0.0] for q1, q2 in _ARM_TUNING_DEGREES]
)

# SAC's settings: the library's defaults, gSDE and a random warm-up (`sac.GSDE`,
# `sac.WARM_UP`: exploration for sparse rewards).
_SAC_SETTINGS: list[dict[str, Any]] = [{}, sac.GSDE, sac.WARM_UP]

# entry -> (maker, grid of settings, problems it is tuned on). The maker takes the
# problem, the setting and a learned entry's options (its budget, models folder, log).
Maker = Callable[[Problem, dict[str, Any], EntryOptions], Controller]
GRIDS: dict[str, tuple[Maker, dict[str, list[Any]], list[str]]] = {
  "lqr": (
    lambda _, settings, __: LQR(**settings),
    {"q_scale": [0.1, 1.0, 10.0], "r_scale": [0.1, 1.0, 10.0]},
    ["two_link_arm/stabilize", "cartpole/balance", "point_mass/easy"],
  ),
  "mpc": (
    lambda _, settings, __: SamplingMPC(**settings),
    {"noise": [0.05, 0.1, 0.2], "horizon_s": [0.5, 1.0], "samples": [32], "knots": [4]},
    ["two_link_arm/stabilize", "cartpole/balance", "cartpole/swingup"],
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
  make: Maker, settings: dict[str, Any], options: EntryOptions, problem: Problem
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
  train_steps: int = DEFAULT_TRAIN_STEPS,
  log: Callable[[str], object] = print,
) -> str:
  """Scores the entry's grid (or the settings at `setting_indices`) on its tuning problems
  (or `problem_names`); a markdown table. `models` keeps a learned entry's models (a
  temporary folder if None); `train_steps` is its budget.

  Raises:
    ValidationError: an unknown entry, problem or setting index.
  """
  if name not in GRIDS:
    raise ValidationError(f"entry must be one of {sorted(GRIDS)}, got {name!r}")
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
    rows = []
    for i in indices:
      settings = all_settings[i]
      for problem_name in problem_names or names:
        problem = problems.get(*problem_name.split("/"))
        arm = problem.domain == paper_setup.DOMAIN
        start = time.perf_counter()
        returns = []
        entry = functools.partial(_make, make, settings, options)
        for seed in [0] if arm else TUNING_SEEDS:
          row, _ = scoring.score(
            entry, problem, episodes=1, seed=seed, start_states=ARM_TUNING_STARTS
          )
          returns += row["returns"]
        seconds = time.perf_counter() - start
        rows.append((label(settings), problem_name, f"{np.mean(returns):.1f}", f"{seconds:.0f}"))
        log(f"{rows[-1]}")
  return markdown.table("settings | problem | mean return (tuning seeds) | seconds", rows)


def _indices(text: str) -> list[int]:
  try:
    return [int(t) for t in text.split(",")]
  except ValueError:
    raise argparse.ArgumentTypeError(f"must be comma-separated indices, got {text!r}") from None


def main(argv: Sequence[str] | None = None) -> None:
  parser = argparse.ArgumentParser(prog="python -m fqi_mujoco.experiments.tuning")
  parser.add_argument("entry", choices=sorted(GRIDS))
  parser.add_argument("--problems", type=lambda t: t.split(","), default=None)
  parser.add_argument("--settings", type=_indices, default=None)
  parser.add_argument("--models", type=pathlib.Path, default=None)
  parser.add_argument("--train-steps", type=int, default=DEFAULT_TRAIN_STEPS)
  args = parser.parse_args(argv)
  try:
    table = sweep(
      args.entry,
      problem_names=args.problems,
      setting_indices=args.settings,
      models=args.models,
      train_steps=args.train_steps,
    )
  except ValidationError as e:
    parser.error(str(e))  # One line naming what was wrong, not a traceback.
  print(table)


if __name__ == "__main__":
  main()
