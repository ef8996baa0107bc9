"""The baselines' tuning sweeps: small grids of settings, scored on tuning seeds only.

The benchmark scores on seeds 100 onwards (the arm: its 31 starts); the sweeps here use
seeds 0..2 (the arm: x0 and the first 4 rest starts), so no default is chosen on the
seeds it is scored on. Each sweep prints one markdown row per (setting, problem) with the
mean return; the README shows the tables and the defaults they chose
(`controllers.DEFAULTS`).

  python -m fqi_mujoco.experiments.tuning lqr
  python -m fqi_mujoco.experiments.tuning mpc
"""

from collections.abc import Callable
import itertools
import sys
import time
from typing import Any

import numpy as np

from fqi_mujoco.experiments import problems, scoring
from fqi_mujoco.experiments.controllers.interface import Controller
from fqi_mujoco.experiments.controllers.lqr import LQR
from fqi_mujoco.experiments.controllers.mpc import SamplingMPC
from fqi_mujoco.storage import markdown

__all__ = ["GRIDS", "sweep"]

TUNING_SEEDS = (0, 1, 2)
_ARM_TUNING_STARTS = 5

# entry -> (maker, grid of settings, problems it is tuned on).
GRIDS: dict[str, tuple[Callable[..., Controller], dict[str, list[Any]], list[str]]] = {
  "lqr": (
    LQR,
    {"q_scale": [0.1, 1.0, 10.0], "r_scale": [0.1, 1.0, 10.0]},
    ["two_link_arm/stabilize", "cartpole/balance", "point_mass/easy"],
  ),
  "mpc": (
    SamplingMPC,
    {"noise": [0.05, 0.1, 0.2], "horizon_s": [0.5, 1.0], "samples": [32], "knots": [4]},
    ["two_link_arm/stabilize", "cartpole/balance", "cartpole/swingup"],
  ),
}


def _maker(
  make: Callable[..., Controller], settings: dict[str, Any]
) -> Callable[[Any], Controller]:
  return lambda _: make(**settings)


def sweep(name: str, log: Callable[[str], object] = print) -> str:
  """Scores every setting of the entry's grid on its tuning problems; a markdown table."""
  make, grid, names = GRIDS[name]
  keys = sorted(grid)
  rows = []
  for values in itertools.product(*(grid[k] for k in keys)):
    settings = dict(zip(keys, values))
    for problem_name in names:
      problem = problems.get(*problem_name.split("/"))
      arm = problem.domain == "two_link_arm"
      start = time.perf_counter()
      returns = []
      entry = _maker(make, settings)
      for seed in [0] if arm else TUNING_SEEDS:
        episodes = _ARM_TUNING_STARTS if arm else 1
        row, _ = scoring.score(entry, problem, episodes=episodes, seed=seed)
        returns += row["returns"]
      seconds = time.perf_counter() - start
      rows.append((", ".join(f"{k} {v:g}" for k, v in settings.items()), problem_name,
                   f"{np.mean(returns):.1f}", f"{seconds:.0f}"))  # fmt: skip
      log(f"{rows[-1]}")
  return markdown.table("settings | problem | mean return (tuning seeds) | seconds", rows)


if __name__ == "__main__":
  print(sweep(sys.argv[1]))
