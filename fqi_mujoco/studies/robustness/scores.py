"""Robustness's scores: each criterion's percentage of successful runs, per controller and
problem, the overall score and the tables.

`measurement_noise` is also run behind the low-pass filter, reported as
`measurement_noise_filtered` beside the five; the overall score is the mean of the five
with weight 0.2 each. `nominal_success` is the same percentage unperturbed, so that a
controller that fails unperturbed is not mistaken for a fragile one. `clipped_steps` and
`control_steps` count, per criterion (and nominal, and overall: every run of the row), the
control steps whose action left the actuators' range and was clipped, and all of them, so
that an entry leaning on the actuators' clipping is seen here as in the benchmark.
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
    if all("clipped_steps" in r for r in mine):  # Runs recorded before 0.7 have no count.
      for key in ("clipped_steps", "control_steps"):
        row[key] = _counts(mine, key)
    out.append(row)
  return out


def _counts(runs: Sequence[dict[str, Any]], key: str) -> dict[str, int]:
  """{criterion: the runs' total of `key`} for each criterion run, and "overall": all runs."""
  out: dict[str, int] = {}
  for r in runs:
    out[r["criterion"]] = out.get(r["criterion"], 0) + int(r[key])
  out["overall"] = sum(int(r[key]) for r in runs)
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
    clipped = _clipped_table(rows, problem, columns)
    if clipped:
      parts.append(clipped)
  return "\n".join(parts)


def _clipped_table(rows: Sequence[dict[str, Any]], problem: str, columns: list[str]) -> str:
  """Per controller, each criterion's clipped control steps, and overall of how many ("" for
  runs recorded without the count)."""
  mine = [r for r in rows if r["problem"] == problem and "clipped_steps" in r]
  if not mine:
    return ""
  names = [c.removesuffix("_success") for c in columns]  # nominal_success's runs: nominal.
  header = " | ".join(["controller", *names, "overall"])
  lines = [
    (
      r["controller"],
      *(f"{r['clipped_steps'].get(c, 0):,}" for c in names),
      f"{r['clipped_steps']['overall']:,} of {r['control_steps']['overall']:,}",
    )
    for r in mine
  ]
  return f"{problem}, clipped control steps\n\n{markdown.table(header, lines)}"
