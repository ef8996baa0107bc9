"""The planners at equal compute: each problem's return against the physics steps a
planner may simulate per control step (`benchmark --budgets`)."""

from collections.abc import Mapping, Sequence
import os
import pathlib
from typing import Any

from matplotlib.figure import Figure
import numpy as np

from fqi_mujoco.rendering.charts import save

__all__ = ["budget_figure"]

_MARKERS = ("o", "s", "^", "D", "v")
_STYLES = ("-", "-.", ":")  # "--" is the fixed entries'.


def _label(planner: str, points: Sequence[Mapping[str, Any]]) -> str:
  """A legend's name: the planner's own; one that plans with fuzzy Q-iteration's value at
  the horizon's end as "mpc + fqi V", its other settings left to the table (they would
  not fit a panel's legend)."""
  terminal = points[0].get("settings", {}).get("terminal", "none")
  if terminal in (None, "none"):
    return planner
  return f"{planner.partition('[')[0]} + {terminal} V"


def budget_figure(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> pathlib.Path:
  """A panel per problem: one line per planner (the entry a budgeted row was made from,
  `row["planner"]`), its IQM with the 95% interval at each budget (log x), marked and
  styled apart; a planner with fuzzy Q-iteration's terminal value is named so. The
  entries with no online simulation (fuzzy Q-iteration's policy, LQR's gain: a constant
  online cost) are dashed horizontal lines at their IQM."""
  budgeted = [r for r in rows if r.get("budget") is not None]
  problems = list(dict.fromkeys(r["problem"] for r in budgeted))
  columns = min(3, max(1, len(problems)))
  lines = max(1, -(-len(problems) // columns))
  figure = Figure(figsize=(4.0 * columns, 3.2 * lines + 0.6))
  figure.subplots_adjust(left=0.09, right=0.98, top=0.88, bottom=0.14, hspace=0.6, wspace=0.3)
  axes = np.atleast_1d(figure.subplots(lines, columns, squeeze=False)).ravel()
  for ax, problem in zip(axes, problems):
    planners: dict[str, list[Mapping[str, Any]]] = {}
    for r in budgeted:
      if r["problem"] == problem:
        planners.setdefault(r["planner"], []).append(r)
    for i, (name, points) in enumerate(planners.items()):
      points = sorted(points, key=lambda r: r["budget"])
      x = [r["budget"] for r in points]
      iqm = np.array([r["iqm"] for r in points])
      low = [r["ci95"][0] for r in points]
      high = [r["ci95"][1] for r in points]
      marker, style = _MARKERS[i % len(_MARKERS)], _STYLES[i % len(_STYLES)]
      ax.semilogx(x, iqm, marker=marker, ls=style, color=f"C{i}", label=_label(name, points))
      ax.fill_between(x, low, high, color=f"C{i}", alpha=0.2)
    fixed = [
      r for r in rows
      if r["problem"] == problem and r.get("budget") is None
      and r["online_steps_per_control_step"] == 0
    ]  # fmt: skip
    for j, r in enumerate(fixed):
      ax.axhline(r["iqm"], ls="--", color=f"C{len(planners) + j}", label=f"{r['controller']} (0)")
    ax.set_title(problem, fontsize=9)
    ax.set_xlabel("physics steps per control step", fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
  for ax in axes[len(problems) :]:
    ax.set_visible(False)
  axes[0].set_ylabel("IQM return, 95% interval", fontsize=8)
  figure.suptitle("The planners at equal compute (dashed: no online simulation)")
  return save(figure, path)
