"""The consistency study: does fuzzy Q-iteration approach the optimum as the cores get denser?

The paper leaves this open (Section VII). The protocol is fixed so that results compare:
- Levels: level 0 is the paper's partition; level L+1 puts a core midway between each
  pair of neighbouring cores in every dimension (on the circle, 130 and 180 deg included):
  7,056, 97,344 and 1,440,000 sets for levels 0-2. Ts = 0.05 s, gamma = 0.98, the 9
  actions, the arm model and the default goal faces.
- Rewards: `box`, eq. (14), the task's; `quadratic`, -(a1^2 + a2^2 + 0.05 a1'^2 +
  0.05 a2'^2) at the next state (angles wrapped). A level's transitions are built once,
  for both.
- Solver: serial, to eps = 1e-8.
- Starts: x0 = [-pi, -pi, 0, 0] and the 30 rest states a1 in {-150, -90, -30, 30, 90, 150}
  deg, a2 in {-144, -72, 0, 72, 144} deg; each run for 10 s with the interpolated policy.
- Measures: `held_at_end` (starts in the goal box at the end, and from some time on to the
  end: Real AI Gym's success), `held_from_first_entry` (starts that, once they enter the
  box, never leave it: a controller that chatters on the box's faces, in and out, before it
  settles counts for the first and not for this one), and `mean_box_return`, the mean
  over starts of sum_k gamma^k r_box(x_k+1), k = 0..199, on the 0.05 s grid, always with
  the box reward, so both rewards score on one scale.
- `refine_ts`: Ts halves with each level, gamma^(Ts / 0.05) keeps the horizon; reported as
  their own cells (`ts` "refined"), never mixed with the fixed-Ts ones.
"""

from collections.abc import Callable, Sequence
import dataclasses
import pathlib
import resource
import time
from typing import Any

import numpy as np

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm import builder, closed_loop, memory, q_iteration, relabel
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.algorithm.policy import InterpolatedPolicy
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import paper_setup
from fqi_mujoco.runner import cells
from fqi_mujoco.storage import atomic, markdown, provenance
from fqi_mujoco.storage.results_dir import ResultsDirectory
from fqi_mujoco.tasks import two_link_arm

__all__ = ["run", "REWARDS", "LEVELS"]

REWARDS = ("box", "quadratic")
LEVELS = (0, 1, 2, 3)
STUDY_JSON = "study.json"
DEFAULT_BUILD_CHUNKS = 4  # Ray tasks per model build on a cluster, when not given.
_EPS = 1e-8
_SECONDS = 10.0
_BASE_TS = two_link_arm.CONTROL_TIMESTEP  # 0.05 s.
_SCORE_STEPS = 200  # k = 0..199 on the 0.05 s grid.
_QUADRATIC_VELOCITY_WEIGHT = 0.05


def refine(cores: np.ndarray, period: float | None) -> np.ndarray:
  """Cores with the midpoint of each neighbouring pair inserted (and the wrap pair, cyclic)."""
  cores = np.asarray(cores, dtype=float)
  mids = (cores[:-1] + cores[1:]) / 2
  if period is not None:
    mids = np.append(mids, (cores[-1] + cores[0] + period) / 2)
  return np.sort(np.concatenate([cores, mids]))


def level_cores(level: int) -> tuple[np.ndarray, np.ndarray]:
  """(angle cores, velocity cores) of a level, rad and rad/s."""
  if level not in LEVELS:
    raise ValidationError(f"levels must be among {list(LEVELS)}, got {level!r}")
  angles = np.deg2rad(np.asarray(paper_setup.ANGLE_CORES_DEG, dtype=float))
  velocities = np.deg2rad(np.asarray(paper_setup.VELOCITY_CORES_DEG, dtype=float))
  for _ in range(level):
    angles, velocities = refine(angles, 2 * np.pi), refine(velocities, None)
  return angles, velocities


def partition(level: int) -> ProductPartition:
  angles, velocities = level_cores(level)
  return paper_setup.arm_partition(np.rad2deg(angles), np.rad2deg(velocities))


def starts() -> np.ndarray:
  """(31, 4) the study's start states: Fig. 3's x0, then 30 rest states (the arm's
  protocol's starts, `paper_setup.STARTS`)."""
  return np.array(paper_setup.STARTS)


def quadratic_rewards(
  states: np.ndarray, actions: np.ndarray, next_states: np.ndarray
) -> np.ndarray:
  """-(a1^2 + a2^2 + 0.05 a1'^2 + 0.05 a2'^2) at the (normalised) next states."""
  del states, actions
  a = two_link_arm.wrap_angles(next_states[:, :2])
  w = next_states[:, 2:]
  return -((a**2).sum(axis=1) + _QUADRATIC_VELOCITY_WEIGHT * (w**2).sum(axis=1))


def _environment(ts: float, seconds: float | None = None) -> Any:
  kwargs: dict[str, Any] = {"control_timestep": ts}
  if seconds is not None:
    kwargs["time_limit"] = seconds
  return tasks.load(paper_setup.DOMAIN, paper_setup.TASK, task_kwargs=kwargs)


@dataclasses.dataclass(frozen=True)
class StudyCell:
  """One level at one time step, solved for each reward and run from every start.

  Attributes:
    level: the refinement level.
    rewards: which of REWARDS.
    refined_ts: whether Ts halves with the level.
    build_chunks: with `engine="ray"`, split the model build into this many Ray tasks
      of whole chunks of cores (0: build in this cell's own task).
  """

  level: int
  rewards: tuple[str, ...]
  refined_ts: bool = False
  build_chunks: int = 0

  @property
  def ts(self) -> float:
    return _BASE_TS / 2**self.level if self.refined_ts else _BASE_TS

  @property
  def gamma(self) -> float:
    return paper_setup.GAMMA ** (self.ts / _BASE_TS)

  @property
  def key(self) -> str:
    return f"level{self.level}-{'refined' if self.refined_ts else 'fixed'}-ts"

  def settings(self) -> dict[str, Any]:
    return {
      "level": self.level,
      "rewards": list(self.rewards),
      "ts": self.ts,
      "gamma": self.gamma,
      "eps": _EPS,
      "starts": len(starts()),
      "seconds": _SECONDS,
    }

  def run(self, log: Callable[[str], object] = lambda _: None) -> dict[str, Any]:
    start = time.perf_counter()
    log(f"building {partition_sizes(self.level):,} sets x {paper_setup.N_ACTIONS} actions")
    env = _environment(self.ts)
    part = partition(self.level)
    acts = actions_lib.bound_levels(env.action_spec())
    if self.build_chunks > 0:
      from fqi_mujoco.runner import ray_engine  # noqa: PLC0415  # Only with Ray.

      model = ray_engine.build_model(
        lambda: _environment(self.ts), part, acts, chunks=self.build_chunks
      )
    else:
      model = builder.build_model(env, part, acts)
    build = time.perf_counter() - start
    out = []
    for reward in self.rewards:
      solved_model = (
        model if reward == "box" else relabel.relabel_rewards(model, env, rewards=quadratic_rewards)
      )
      log(f"solving the {reward} reward")
      result = q_iteration.serial_q_iteration(solved_model, gamma=self.gamma, eps=_EPS)
      log(f"running the {len(starts())} starts under the {reward} reward's policy")
      held, held_first, returns = _score(self.ts, part, result.theta, acts, self.gamma)
      out.append(
        {
          "level": self.level,
          "reward": reward,
          "ts": self.ts,
          "ts_mode": "refined" if self.refined_ts else "fixed",
          "gamma": self.gamma,
          "sets": model.n_sets,
          "transitions": model.n_transitions,
          "iterations": result.iterations,
          "converged": result.converged,
          "theta_min": float(result.theta.min()),
          "theta_max": float(result.theta.max()),
          "held_at_end": held,
          "held_from_first_entry": held_first,
          "starts": len(returns),
          "mean_box_return": float(np.mean(returns)),
          "box_returns": [float(r) for r in returns],
          "build_seconds": build,
          "solve_seconds": result.solve_seconds,
        }
      )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    for entry in out:
      entry["peak_mb"] = peak
    return {"cells": out}


def _score(
  ts: float, part: ProductPartition, theta: np.ndarray, acts: np.ndarray, gamma: float
) -> tuple[int, int, list[float]]:
  """(held at the end, held from first entry, box returns): every start for 10 s.

  Both counts read the whole trajectory at Ts; the returns are scored on the 0.05 s grid.
  """
  env = _environment(ts, _SECONDS)
  policy = InterpolatedPolicy(part, theta, acts)
  stride = int(round(_BASE_TS / ts))
  held, held_first, returns = 0, 0, []
  for x0 in starts():
    trajectory = closed_loop.closed_loop(env, policy, x0, seconds=_SECONDS, gamma=gamma)
    inside = two_link_arm.in_goal(trajectory.states)
    held += int(trajectory.time_to_goal_s is not None)
    held_first += int(trajectory.stays_in_goal)
    on_grid = inside[stride::stride][:_SCORE_STEPS]  # x_{k+1}, k = 0..199, every 0.05 s.
    box = np.where(on_grid, 0.0, -1.0)
    returns.append(float(np.sum(paper_setup.GAMMA ** np.arange(len(box)) * box)))
  return held, held_first, returns


_HEADER = (  # The markdown table's header row.
  "level | Ts, s | reward | sets | iterations | theta* range | held at end"
  " | held from first entry | mean box return | build s | solve s | peak MB"
)


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
  """The study's cells as a markdown table."""
  return markdown.table(
    _HEADER,
    [
      (
        r["level"],
        f"{r['ts']:g}" + (" (refined)" if r.get("ts_mode") == "refined" else ""),
        r["reward"],
        f"{r['sets']:,}",
        r["iterations"],
        f"[{r['theta_min']:.2f}, {r['theta_max']:.2f}]",
        f"{r['held_at_end']}/{r['starts']}",
        f"{r['held_from_first_entry']}/{r['starts']}",
        f"{r['mean_box_return']:.2f}",
        f"{r['build_seconds']:.1f}",
        f"{r['solve_seconds']:.1f}",
        f"{r['peak_mb']:,.0f}",
      )
      for r in rows
    ],
  )


def run(
  out: pathlib.Path,
  *,
  levels: Sequence[int] = (0, 1, 2),
  rewards: Sequence[str] = REWARDS,
  refine_ts: bool = False,
  runner: cells.Runner = cells.Runner(),
  build_chunks: int = 0,
) -> dict[str, Any]:
  """Runs the study's cells (resuming those a killed or earlier run kept) and writes its files.

  Writes into `out`, as one whole run (`storage.results_dir`, resumable): study.json (the
  manifest; `cells`: one entry per level, reward and Ts mode), consistency.png,
  consistency.md and cells/.

  Raises:
    ValidationError: unknown levels or rewards, Ray asked for without the extra, or a
      folder another run is writing into.
  """
  levels = sorted(set(int(level) for level in levels))
  for level in levels:
    level_cores(level)
  rewards = tuple(dict.fromkeys(rewards))
  bad = [r for r in rewards if r not in REWARDS]
  if bad or not rewards:
    raise ValidationError(f"rewards must be among {list(REWARDS)}, got {list(rewards)}")
  if build_chunks and runner.engine != "ray":
    raise ValidationError("build_chunks splits the build into Ray tasks: it needs engine='ray'")
  grid = [StudyCell(level, rewards, False, build_chunks) for level in levels]
  runner.check()
  if refine_ts:
    grid += [StudyCell(level, rewards, True, build_chunks) for level in levels]
  for cell in grid:
    n_sets = partition_sizes(cell.level)
    memory.check_fits(
      memory.model_bytes(n_sets, paper_setup.N_ACTIONS, 4),
      what=f"level {cell.level}'s model of {n_sets:,} sets",
      advice="run fewer levels",
    )
  with ResultsDirectory(out, manifest=STUDY_JSON, resumable=True) as results:
    root = results.root
    outcome = runner.run(grid, store=root / "cells", root=root)
    for cell in grid:
      results.add(f"cells/{cell.key}", root / "cells" / f"{cell.key}.json")
    rows = [entry for result in outcome for entry in result["cells"]]
    payload = {
      "protocol": __doc__.split("\n\n", 1)[1].strip(),
      "cells": rows,
      **provenance.record(),
    }
    from fqi_mujoco.rendering import charts  # noqa: PLC0415

    charts.consistency_figure(rows, results.path("consistency.png"))
    results.add("figure", results.path("consistency.png"))
    atomic.write_text(results.path("consistency.md"), markdown_table(rows))
    results.add("table", results.path("consistency.md"))
    results.commit(payload)
  return {**payload, "files": results.files}


def partition_sizes(level: int) -> int:
  """The number of sets at a level."""
  angles, velocities = level_cores(level)
  return len(angles) ** 2 * len(velocities) ** 2
