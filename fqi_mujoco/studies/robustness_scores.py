"""Robustness's scores: each criterion's percentage of successful runs, per controller and
problem, the overall score and the tables.

`measurement_noise` is also run behind the low-pass filter, reported as
`measurement_noise_filtered` beside the five; the overall score is the mean of the five
with weight 0.2 each. `nominal_success` is the same percentage unperturbed, so that a
controller that fails unperturbed is not mistaken for a fragile one.
"""

from collections.abc import Sequence
from typing import Any

import numpy as np

from fqi_mujoco.storage import markdown

__all__ = ["FILTERED", "NOMINAL", "markdown_tables", "scores"]

NOMINAL = "nominal"
FILTERED = "measurement_noise_filtered"


def _score(runs: Sequence[dict[str, Any]], criterion: str) -> float | None:
  problems = [r["success"] for r in runs if r["criterion"] == criterion]
  return 100.0 * float(np.mean(problems)) if problems else None


def scores(runs: Sequence[dict[str, Any]], criteria: Sequence[str]) -> list[dict[str, Any]]:
  """Per (controller, problem): each criterion's score (%), overall, nominal_success."""
  out = []
  pairs = list(dict.fromkeys((r["controller"], r["problem"]) for r in runs))
  for controller, problem in pairs:
    mine = [r for r in runs if r["controller"] == controller and r["problem"] == problem]
    row: dict[str, Any] = {"controller": controller, "problem": problem}
    for criterion in criteria:
      row[criterion] = _score(mine, criterion)
    if "measurement_noise" in criteria:
      row[FILTERED] = _score(mine, FILTERED)
    row["overall"] = float(np.mean([row[c] for c in criteria]))
    row["nominal_success"] = _score(mine, NOMINAL)
    out.append(row)
  return out


def markdown_tables(rows: Sequence[dict[str, Any]], criteria: Sequence[str]) -> str:
  """Per problem, a controller x criterion table of scores (% successful runs)."""
  columns = ["nominal_success", *criteria]
  if "measurement_noise" in criteria:
    columns.insert(columns.index("measurement_noise") + 1, FILTERED)
  header = " | ".join(["controller", *columns, "overall"])
  parts = []
  for problem in dict.fromkeys(r["problem"] for r in rows):
    cells_ = [
      (r["controller"], *(f"{r[c]:.1f}" for c in columns), f"{r['overall']:.1f}")
      for r in rows
      if r["problem"] == problem
    ]
    parts.append(f"{problem}\n\n{markdown.table(header, cells_)}")
  return "\n".join(parts)
