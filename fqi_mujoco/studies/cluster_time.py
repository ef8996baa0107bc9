"""The time a cluster would need for a level of the consistency study, from per-block rates
measured on a local Ray cluster of this machine's cores.

Level 3 (22,127,616 sets, 199 M transitions a Ts mode) is a day or more of one machine's
work (the projection's own row for this machine says how much). The solve a cluster runs
is Algorithm 1 on Ray (`runner.ray_solve`): every worker builds and keeps one block of
whole rows and sweeps it from theta, put once an iteration in the object store. This study
measures what that costs per transition here, then scales it:

- Measured: `sample` of the level's `blocks` blocks (`ray_solve.sample_blocks`), built and
  swept at once, one Ray actor a core, each against a full-size theta; and, on lower
  levels (`calibrate`), the iterations Algorithm 1 takes to eps = 1e-8 with the box reward,
  beside the bound below.
- Iterations: delta_1 = max |r| (theta_0 = 0, so theta_1 = r) and each sweep contracts by
  gamma in the sup norm (Prop. 1; the projection is non-expansive), so
  delta_l <= gamma^(l-1) max |r| and the solve stops by L = 1 + ceil(ln(eps / max |r|) /
  ln gamma). The box reward has max |r| = 1: L = 913 at gamma = 0.98, 7,296 at refined Ts
  (gamma = 0.98^(1/8)). It is an upper bound; the calibration levels show how near.
- A cluster of W workers (one core each): build_s = T b / W; an iteration's compute
  T s / W, and its exchange of (W + 1) N M 8 bytes (theta put once and read by every
  worker, the rows returned, as `RaySolve.bytes_per_iteration`) over links of `bandwidth`
  bytes a second. At worst all of it crosses the driver's link; at best (Ray fetches an
  object from any node that already holds a copy) each worker's link carries one theta in
  and the driver's one theta of rows back: 2 N M 8 bytes a link. b and s are the measured
  seconds a transition of a build and of a sweep; T = N M. A worker holds T/W transitions'
  bytes and a copy of theta (the backup's max over actions sits outside the sum over a next
  state's sets, so a worker needs every action's entry of every set its transitions reach).
- This machine (W = its cores) exchanges through shared memory: its iteration is the
  measured round (every sampled block's sweep and its rows' return) scaled to T / W.

The quadratic reward's cells reuse the fixed- or refined-Ts build; their solves' bound
needs max |r| over next states the build has not made, so they are not projected.
"""

from collections.abc import Callable, Sequence
import functools
import math
import os
import pathlib
from typing import Any

import numpy as np

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions as actions_lib
from fqi_mujoco.algorithm import builder, q_iteration
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import paper_setup
from fqi_mujoco.storage import atomic, markdown, provenance
from fqi_mujoco.storage.results_dir import ResultsDirectory
from fqi_mujoco.studies import consistency

__all__ = ["iteration_bound", "project", "run", "markdown_table"]

MANIFEST = "projection.json"
DEFAULT_BANDWIDTH = 1.25e9  # Bytes a second: one 10 Gb/s link.
DEFAULT_WORKERS = (8, 32, 128, 512)
_EPS = 1e-8


def iteration_bound(gamma: float, max_reward: float, eps: float = _EPS) -> int:
  """The sweeps Algorithm 1 needs at most from theta_0 = 0: 1 + ceil(ln(eps / max|r|) /
  ln gamma) (delta_l <= gamma^(l-1) max|r|); 1 where max|r| <= eps already."""
  if not 0 < gamma < 1:
    raise ValidationError(f"gamma must satisfy 0 < gamma < 1, got {gamma}")
  if max_reward <= eps:
    return 1
  return 1 + math.ceil(math.log(eps / max_reward) / math.log(gamma))


def _rates(samples: Sequence[dict[str, Any]]) -> dict[str, float]:
  """Seconds a transition (one core) of the build and of a sweep, and bytes a transition,
  over the sampled blocks (all of one size). A sweep is its round's slowest block, a round
  the driver's: both their medians over the rounds, so the first rounds' page faults on
  the new theta count no more than the rest."""
  transitions = samples[0]["transitions"]
  slowest = np.max([s["sweep_s"] for s in samples], axis=0)
  return {
    "build_s_per_transition": sum(s["build_s"] for s in samples) / (len(samples) * transitions),
    "sweep_s_per_transition": float(np.median(slowest)) / transitions,
    "round_s_per_transition": float(np.median(samples[0]["round_s"])) / transitions,
    "bytes_per_transition": sum(s["bytes"] for s in samples) / (len(samples) * transitions),
  }


def project(
  rates: dict[str, float],
  *,
  n_sets: int,
  n_actions: int,
  iterations: int,
  workers: Sequence[int],
  bandwidth: float,
  local_cores: int,
) -> list[dict[str, Any]]:
  """One row per cluster size, and one for this machine's cores (see the module's text)."""
  total = n_sets * n_actions
  theta_bytes = total * 8
  rows: list[dict[str, Any]] = []
  for w in [local_cores, *workers]:
    local = not rows  # The first row: this machine's cores.
    build = total * rates["build_s_per_transition"] / w
    compute = total * rates["sweep_s_per_transition"] / w
    moved = (w + 1) * theta_bytes
    if local:  # Shared memory: the measured round, every sampled block at once.
      exchange = best = total * rates["round_s_per_transition"] / w - compute
    else:
      exchange, best = moved / bandwidth, 2 * theta_bytes / bandwidth
    rows.append(
      {
        "workers": w,
        "where": "this machine" if local else "cluster",
        "build_s": build,
        "compute_s": compute,
        "exchange_s": exchange,
        "exchange_best_s": best,
        "bytes_per_iteration": moved,
        "worker_gb": (total / w * rates["bytes_per_transition"] + theta_bytes) / 1e9,
        "iterations": iterations,
        "wall_s": build + iterations * (compute + exchange),
        "wall_best_s": build + iterations * (compute + best),
      }
    )
  return rows


def _calibrate(levels: Sequence[int], log: Callable[[str], object]) -> list[dict[str, Any]]:
  """Algorithm 1's iterations to eps at lower levels (box reward, fixed Ts), with the bound."""
  out = []
  for level in levels:
    env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK)
    part = consistency.partition(level)
    model = builder.build_model(env, part, actions_lib.bound_levels(env.action_spec()))
    result = q_iteration.parallel_q_iteration(model, gamma=paper_setup.GAMMA, eps=_EPS)
    bound = iteration_bound(paper_setup.GAMMA, float(np.abs(model.rewards).max()))
    log(f"level {level}: {result.iterations} iterations, the bound {bound}")
    out.append(
      {"level": level, "sets": part.n_sets, "iterations": result.iterations, "bound": bound}
    )
  return out


def run(
  out: pathlib.Path,
  *,
  level: int = 3,
  blocks: int = 64,
  sample: int = 2,
  sweeps: int = 7,
  workers: Sequence[int] = DEFAULT_WORKERS,
  bandwidth: float = DEFAULT_BANDWIDTH,
  calibrate: Sequence[int] = (0, 1),
  chunk_size: int = builder.DEFAULT_CHUNK,
  log: Callable[[str], object] = lambda _: None,
) -> dict[str, Any]:
  """Measures a level's per-block rates on a local Ray cluster and projects its solve.

  Starts (and shuts down) a local Ray cluster of `sample` CPUs. Writes `out`/projection.json
  (samples, rates, calibration, rows and the run's record) and projection.md. The blocks
  start on multiples of `chunk_size` transitions, as a solve's (`ray_solve.block_rows`).

  Raises:
    ValidationError: a bad argument, naming it; Ray not installed.
  """
  from fqi_mujoco.runner import cells  # noqa: PLC0415

  consistency.level_cores(level)
  cores = os.cpu_count() or 1
  if not 1 <= sample <= cores:
    raise ValidationError(
      f"sample must be 1 to this machine's {cores} cores (one block a core), got {sample}"
    )
  if not cells.ray_available():
    raise ValidationError("the projection runs its blocks on Ray: pip install 'fqi-mujoco[ray]'")
  if not (math.isfinite(bandwidth) and bandwidth > 0):
    raise ValidationError(f"bandwidth must be a positive number of bytes a second, got {bandwidth}")
  bad = [w for w in workers if int(w) != w or w < 1]
  if bad or not workers:
    raise ValidationError(f"workers must be positive integers, got {list(workers)}")
  bad = [c for c in calibrate if c not in consistency.LEVELS or c >= level]
  if bad:
    raise ValidationError(f"calibrate must be levels below {level}, got {list(calibrate)}")
  import ray  # noqa: PLC0415  # The optional extra.

  from fqi_mujoco.runner import ray_solve  # noqa: PLC0415  # Imports Ray's engine.

  part = consistency.partition(level)
  make = functools.partial(tasks.load, paper_setup.DOMAIN, paper_setup.TASK)
  acts = actions_lib.bound_levels(make().action_spec())
  log(f"level {level}: {part.n_sets:,} sets; building {sample} of {blocks} blocks on Ray")
  ray.init(num_cpus=sample, include_dashboard=False, log_to_driver=False)
  try:
    samples = ray_solve.sample_blocks(
      make,
      part,
      acts,
      blocks=blocks,
      sample=sample,
      gamma=paper_setup.GAMMA,
      sweeps=sweeps,
      chunk_size=chunk_size,
    )
  finally:
    ray.shutdown()
  rates = _rates(samples)
  calibration = _calibrate(sorted(set(calibrate)), log)
  cells_out = []
  # Refined Ts is 0.05 s / 2^level, gamma^(Ts / 0.05); its build steps the same 5 RK4
  # substeps a period (`two_link_arm.load`), so a transition costs what the sample's does.
  for ts_mode, steps in (("fixed", 1), ("refined", 2**level)):
    gamma = paper_setup.GAMMA ** (1 / steps)
    bound = iteration_bound(gamma, 1.0)
    rows = project(
      rates,
      n_sets=part.n_sets,
      n_actions=len(acts),
      iterations=bound,
      workers=workers,
      bandwidth=bandwidth,
      local_cores=sample,
    )
    ts = consistency.StudyCell(level, ("box",), ts_mode == "refined").ts
    cells_out.append({"reward": "box", "ts_mode": ts_mode, "ts": ts, "gamma": gamma, "rows": rows})
  payload = {
    "protocol": __doc__.split("\n\n", 1)[1].strip(),
    "level": level,
    "sets": part.n_sets,
    "actions": len(acts),
    "blocks": blocks,
    "chunk_size": chunk_size,
    "bandwidth": bandwidth,
    "samples": samples,
    "rates": rates,
    "calibration": calibration,
    "cells": cells_out,
    **provenance.record(),
  }
  with ResultsDirectory(out, manifest=MANIFEST) as results:
    atomic.write_text(results.path("projection.md"), markdown_table(payload))
    results.add("table", results.path("projection.md"))
    results.commit(payload)
  return {**payload, "files": results.files}


def _duration(seconds: float) -> str:
  if seconds >= 86400:
    return f"{seconds / 86400:.1f} d"
  return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.1f} min"


def _span(best: float, worst: float, shown: Callable[[float], str]) -> str:
  """One figure where the bounds agree (this machine's measured rows), else best-worst."""
  return shown(worst) if best == worst else f"{shown(best)}-{shown(worst)}"


def _seconds(seconds: float) -> str:
  return f"{seconds:.2f}"


def markdown_table(payload: dict[str, Any]) -> str:
  """The projection's rows, one table, and the calibration's iterations against the bound."""
  rows = [
    (
      f"{cell['ts']:g}" + (" (refined)" if cell["ts_mode"] == "refined" else ""),
      f"{r['workers']:,} ({r['where']})",
      _duration(r["build_s"]),
      f"{r['compute_s']:.2f}",
      _span(r["exchange_best_s"], r["exchange_s"], _seconds),
      f"{r['iterations']:,}",
      _span(r["wall_best_s"], r["wall_s"], _duration),
      f"{r['worker_gb']:.1f}",
    )
    for cell in payload["cells"]
    for r in cell["rows"]
  ]
  header = (
    "Ts, s | workers | build | sweep s an iteration | exchange s an iteration (best-worst)"
    " | iterations (bound) | wall (best-worst) | GB a worker"
  )
  calibration = markdown.table(
    "level | sets | Algorithm 1's iterations to 1e-8 | bound",
    [(c["level"], f"{c['sets']:,}", c["iterations"], c["bound"]) for c in payload["calibration"]],
  )
  return markdown.table(header, rows) + "\n" + calibration
