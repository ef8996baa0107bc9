"""Draws the site's result figures again from the committed results files, with the
package's own chart functions (`fqi_mujoco.rendering.charts`), so that a change to how a
chart is drawn reaches the pages without rerunning the hours of runs behind it.

    python docs/hooks/figures.py   # with MUJOCO_GL=egl (or osmesa) for the gallery's videos

Each figure is the one its study writes into its run's folder (the same function on the
same rows): `assets/benchmark/` from `results/data/benchmark/benchmark.json`,
`assets/planners/` from `results/data/planners/benchmark.json` (its `budgets.png` from
`planner-budgets/` with the terminal value's lines of `planner-budgets-terminal-*/`),
`assets/robustness/`
from `results/data/robustness/robustness.json` (and `assets/robustness-planners*/` from
the planners' grids beside it, each a folder of the same name);
`assets/gallery/` filmed from the
trajectories the gallery's benchmark runs kept (`results/data/gallery/*/trajectories/`).
"""

import json
import pathlib

from fqi_mujoco import problems
from fqi_mujoco.rendering import budget_chart, charts
from fqi_mujoco.storage import trajectory_files
from fqi_mujoco.studies.benchmark import study as benchmark

_DOCS = pathlib.Path(__file__).resolve().parents[1]
_DATA = _DOCS / "results" / "data"
_ASSETS = _DOCS / "assets"
# The sampler and the cross-entropy planner with fuzzy Q-iteration's terminal value at the
# same budgets and seeds, one run a planner and problem (each with its own tuned settings):
# lines beside the planners' own.
_TERMINAL_BUDGET_RUNS = (
  "planner-budgets-terminal-pendulum",
  "planner-budgets-terminal-cartpole",
  "planner-budgets-terminal-cem-pendulum",
  "planner-budgets-terminal-cem-cartpole",
)


def draw() -> list[pathlib.Path]:
  """Every redrawn figure's path."""
  out = []
  for run in ("benchmark", "planners"):
    rows = json.loads((_DATA / run / "benchmark.json").read_text())["rows"]
    out.append(charts.benchmark_returns_figure(rows, _ASSETS / run / "returns.png"))
    out.append(charts.compute_figure(rows, _ASSETS / run / "compute.png"))
  budget_runs = ["planner-budgets", *_TERMINAL_BUDGET_RUNS]
  rows = [
    r
    for run in budget_runs
    for r in json.loads((_DATA / run / "benchmark.json").read_text())["rows"]
  ]
  out.append(budget_chart.budget_figure(rows, _ASSETS / "planners" / "budgets.png"))
  robustness_runs = (
    "robustness",
    "robustness-planners",
    "robustness-planners-cartpole",
    "robustness-planners-cem-ilqg",
    "robustness-planners-mpc",
    "robustness-planners-mpc-budget",
    "robustness-planners-mpc-arm",
    "robustness-planners-cem-5",
    "robustness-planners-cem-cartpole",
    "robustness-planners-ilqg-5",
    "robustness-planners-ilqg-cartpole",
    "robustness-planners-ilqg-arm-horizon",
  )
  for run in robustness_runs:
    payload = json.loads((_DATA / run / "robustness.json").read_text())
    for problem in dict.fromkeys(r["problem"] for r in payload["runs"]):
      mine = [r for r in payload["runs"] if r["problem"] == problem]
      path = _ASSETS / run / f"{problem.replace('/', '-')}.png"
      out.append(charts.robustness_figure(mine, payload["criteria"], path, title=problem))
  return out


def film() -> list[pathlib.Path]:
  """The gallery's videos, as WebM (which every browser plays, Debian's chromium too):
  each committed trajectory of `results/data/gallery/` filmed with the benchmark's own
  video settings by the project's renderer."""
  from fqi_mujoco.rendering import video  # noqa: PLC0415  # Loads GL: only when filming.

  out = []
  for path in sorted((_DATA / "gallery").glob("*/trajectories/*.npz")):
    controller, name = path.stem.split("--")
    domain, task = name.split("-", 1)
    env = problems.get(domain, task).environment()
    target = _ASSETS / "gallery" / f"{path.stem}.webm"
    trajectory = trajectory_files.load(path)
    out.append(video.render_trajectory(env, trajectory, target, benchmark.video_settings(env)))
  return out


if __name__ == "__main__":
  for path in [*draw(), *film()]:
    print(f"drew {path.relative_to(_DOCS)}")
