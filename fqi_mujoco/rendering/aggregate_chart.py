"""The benchmark's aggregate across tasks (`studies.aggregate`): performance profiles with
their bands, and the probability of improvement of each entry over each other.

Drawn on a matplotlib Figure like every plot here: rliable's own plot helpers draw through
pyplot and seaborn's styles, which a headless run that writes files needs neither of.
"""

from collections.abc import Mapping
import os
import pathlib
from typing import Any

from matplotlib.figure import Figure
import numpy as np

from fqi_mujoco.rendering.charts import save

__all__ = ["aggregate_figure"]


def aggregate_figure(section: Mapping[str, Any], path: str | os.PathLike[str]) -> pathlib.Path:
  """Left: each entry's performance profile (the fraction of runs whose normalised score
  exceeds tau) with its 95% band; right: P(row entry improves on column entry)."""
  names = list(section["entries"])
  profile = section["performance_profile"]
  figure = Figure(figsize=(10.0, 4.2))
  figure.subplots_adjust(left=0.07, right=0.97, top=0.86, bottom=0.2, wspace=0.45)
  left, right = figure.subplots(1, 2)
  taus = np.asarray(profile["thresholds"])
  for i, name in enumerate(names):
    p = profile[name]
    left.plot(taus, p["fraction"], color=f"C{i}", label=name)
    left.fill_between(taus, p["low"], p["high"], color=f"C{i}", alpha=0.2)
  left.set_xlabel("normalised score tau")
  left.set_ylabel("fraction of runs with score > tau")
  left.set_title("Performance profiles (95% bands)", fontsize=10)
  left.grid(alpha=0.3)
  left.legend(fontsize=7)
  matrix = np.full((len(names), len(names)), np.nan)
  for a, row in section["probability_of_improvement"].items():
    for b, (point, _, _) in row.items():
      matrix[names.index(a), names.index(b)] = point
  image = right.imshow(matrix, vmin=0, vmax=1, cmap="RdBu")
  for i in range(len(names)):
    for j in range(len(names)):
      if i != j:
        right.text(j, i, f"{matrix[i, j]:.2f}", ha="center", va="center", fontsize=7)
  right.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=7)
  right.set_yticks(range(len(names)), names, fontsize=7)
  right.set_title("P(row improves on column)", fontsize=10)
  figure.colorbar(image, ax=right)
  counts = sorted(set(section["runs_per_task"].values()))
  runs = str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
  figure.suptitle(f"Across {len(section['tasks'])} tasks, {runs} runs per task and entry")
  return save(figure, path)
