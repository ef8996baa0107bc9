"""Robustness's scores with their intervals: each criterion's success and the overall
score, with 95% stratified-bootstrap intervals over the starts (rliable).

A criterion's runs form a (starts x perturbations) array of successes, a perturbation
being one (value, parameter) of its grid; rliable's `get_interval_estimates` resamples the
starts within each perturbation (its stratified bootstrap) and gives the success
percentage's interval. The overall score is the mean of the criteria's percentages (0.2
each of the five), computed on one resample of all of them, so its interval is the
overall's, not a combination of the criteria's.
"""

from collections.abc import Sequence
from typing import Any

import numpy as np

from fqi_mujoco.storage import markdown
from fqi_mujoco.studies.benchmark.aggregate import REPS, seeded_bootstrap
from fqi_mujoco.studies.robustness import scores as robustness_scores

__all__ = ["intervals", "markdown_report", "markdown_tables"]


def _matrix(runs: Sequence[dict[str, Any]]) -> np.ndarray:
  """(starts, perturbations) successes, 0 or 1."""
  starts = sorted({r["start"] for r in runs})
  columns = sorted({(r["value"], str(r.get("parameter"))) for r in runs})
  out = np.full((len(starts), len(columns)), np.nan)
  for r in runs:
    out[starts.index(r["start"]), columns.index((r["value"], str(r.get("parameter"))))] = float(
      bool(r["success"])
    )
  return out


def _per_criterion(edges: np.ndarray) -> Any:
  """The statistic: each criterion's success % (its columns edges[k]:edges[k + 1]), then
  their mean, the overall score."""

  def statistic(x: np.ndarray) -> np.ndarray:
    means = [100 * x[:, edges[k] : edges[k + 1]].mean() for k in range(len(edges) - 1)]
    return np.array([*means, np.mean(means)])

  return statistic


def intervals(runs: Sequence[dict[str, Any]], criteria: Sequence[str]) -> list[dict[str, Any]]:
  """Per (controller, problem): each criterion's and the overall success percentage as
  [point, low, high]."""
  from rliable import library as rly  # noqa: PLC0415  # pandas and arch: only here.

  out = []
  pairs = list(dict.fromkeys((r["controller"], r["problem"]) for r in runs))
  for controller, problem in pairs:
    mine = [r for r in runs if r["controller"] == controller and r["problem"] == problem]
    blocks = {c: _matrix([r for r in mine if r["criterion"] == c]) for c in criteria}
    blocks = {c: m for c, m in blocks.items() if m.size and not np.isnan(m).any()}
    row: dict[str, Any] = {"controller": controller, "problem": problem}
    if not blocks:
      out.append(row)
      continue
    edges = np.cumsum([0, *(m.shape[1] for m in blocks.values())])
    joined = np.concatenate(list(blocks.values()), axis=1)
    names = list(blocks)
    with seeded_bootstrap():
      points, cis = rly.get_interval_estimates(
        {"all": joined}, _per_criterion(edges), reps=REPS, random_state=np.random.RandomState(0)
      )
    for k, name in enumerate([*names, "overall"]):
      row[name] = [float(points["all"][k]), float(cis["all"][0, k]), float(cis["all"][1, k])]
    out.append(row)
  return out


def markdown_tables(rows: Sequence[dict[str, Any]], criteria: Sequence[str]) -> str:
  """Per problem, a controller x criterion table of success % with its 95% interval."""
  header = " | ".join(["controller", *criteria, "overall"])
  parts = []
  for problem in dict.fromkeys(r["problem"] for r in rows):
    cells = [
      (r["controller"], *(
        "" if c not in r else "{:.1f} [{:.1f}, {:.1f}]".format(*r[c])
        for c in (*criteria, "overall")))
      for r in rows
      if r["problem"] == problem
    ]  # fmt: skip
    parts.append(f"{problem}, 95% intervals over the starts\n\n{markdown.table(header, cells)}")
  return "\n".join(parts)


def markdown_report(
  scores: Sequence[dict[str, Any]], rows: Sequence[dict[str, Any]], criteria: Sequence[str]
) -> str:
  """robustness.md, and its page: the scores per problem, then their intervals."""
  return (
    robustness_scores.markdown_tables(scores, criteria)
    + "\n\n"
    + markdown_tables(rows, criteria)
    + "\n"
  )
