"""The planners' held-out targets, as typed data: `docs/results/data/targets.json`, read
once and checked against the problem registry, so that a target's text, its check and the
number it shows are written once (its bounds) and cannot disagree.

A target names its problem, optionally one planner (else it judges the best planner row of
that problem), and its bounds: a mean and a minimum episode (`mean_at_least`,
`min_at_least`, `min_above`), starts held in the goal (`held_at_least`, the arm), or the
first start in the goal for good by a time (`in_goal_by_s`). A planner's row counts with
its settings in brackets too (`ilqg[horizon_s=0.3]`, a sweep's choice beside the preset):
the target judges the planner, whatever settings its row names.
"""

import dataclasses
import json
import pathlib
from typing import Any

from fqi_mujoco import problem_names
from fqi_mujoco.controllers import entry_text
from fqi_mujoco.errors import ValidationError

__all__ = ["Target", "load", "PLANNERS"]

PLANNERS = ("mpc", "cem", "ilqg")
_MEAN_BOUNDS = ("mean_at_least", "min_at_least", "min_above")


@dataclasses.dataclass(frozen=True)
class Target:
  """One held-out target; its bounds are None where it states none."""

  problem: str
  entry: str | None = None
  mean_at_least: float | None = None
  min_at_least: float | None = None
  min_above: float | None = None
  held_at_least: int | None = None
  in_goal_by_s: float | None = None

  @property
  def kind(self) -> str:
    """What it bounds: "mean" (a mean and its worst episode), "held" or "time"."""
    if self.held_at_least is not None:
      return "held"
    return "time" if self.in_goal_by_s is not None else "mean"

  def text(self) -> str:
    """The target as the page states it, from its bounds."""
    if self.kind == "held":
      return f">= {self.held_at_least} starts held"
    if self.kind == "time":
      who = self.entry or "the best planner"
      return f"{who} from x0 in the goal for good by {self.in_goal_by_s:.1f} s"
    parts = [f">= {self.mean_at_least:g}"]
    if self.min_at_least is not None:
      parts.append(f"no episode below {self.min_at_least:g}")
    if self.min_above is not None:
      parts.append(f"every episode above {self.min_above:g}")
    return ", ".join(parts)

  def judges(self, row: dict[str, Any]) -> bool:
    """Whether the row is one this target judges: its problem's, a planner's (with or
    without settings), and the named planner's where the target names one."""
    planner, _ = entry_text.split_settings(row["controller"])
    return row["problem"] == self.problem and planner in PLANNERS and self.entry in (None, planner)

  def rank(self, row: dict[str, Any]) -> float:
    """What picks the best of a problem's planner rows for this target."""
    return row["successes"] if self.kind == "held" else row["mean"]

  def measured(self, row: dict[str, Any]) -> str:
    """What the row shows against this target."""
    if self.kind == "held":
      return f"{row['successes']}/{len(row['starts'])}"
    if self.kind == "time":
      held = row["starts"][0]["time_to_goal_s"]
      return "never" if held is None else f"at {held:.2f} s"
    return f"{row['mean']:.1f} (min {row['min']:.1f})"

  def met(self, row: dict[str, Any]) -> bool:
    """Whether every bound the target states holds on the row."""
    if self.kind == "held":
      return row["successes"] >= self.held_at_least
    if self.kind == "time":
      held = row["starts"][0]["time_to_goal_s"]
      return held is not None and held <= self.in_goal_by_s
    return (
      row["mean"] >= self.mean_at_least
      and (self.min_at_least is None or row["min"] >= self.min_at_least)
      and (self.min_above is None or row["min"] > self.min_above)
    )


def _target(raw: Any, where: str) -> Target:
  if not isinstance(raw, dict):
    raise ValidationError(f"{where}: a target must be an object, got {raw!r}")
  known = {f.name for f in dataclasses.fields(Target)}
  unknown = sorted(set(raw) - known)
  if unknown:
    raise ValidationError(f"{where}: unknown key(s) {unknown}; a target takes {sorted(known)}")
  if raw.get("problem") not in problem_names():
    raise ValidationError(
      f"{where}: problem must be a registered problem {sorted(problem_names())}, "
      f"got {raw.get('problem')!r}"
    )
  if raw.get("entry") is not None and raw["entry"] not in PLANNERS:
    raise ValidationError(f"{where}: entry must be one of {PLANNERS}, got {raw['entry']!r}")
  kinds = [k for k in ("held_at_least", "in_goal_by_s") if k in raw]
  mean = [k for k in _MEAN_BOUNDS if k in raw]
  if len(kinds) + bool(mean) != 1 or (mean and "mean_at_least" not in raw):
    raise ValidationError(
      f"{where}: a target states mean_at_least (with min_at_least or min_above), or "
      f"held_at_least, or in_goal_by_s; got {sorted(set(raw) - {'problem', 'entry'})}"
    )
  if "in_goal_by_s" in raw and raw.get("entry") is None:
    raise ValidationError(f"{where}: in_goal_by_s judges one entry's first start: name entry")
  for key in set(raw) - {"problem", "entry"}:
    if isinstance(raw[key], bool) or not isinstance(raw[key], int | float):
      raise ValidationError(f"{where}: {key} must be a number, got {raw[key]!r}")
  return Target(**raw)


def load(path: pathlib.Path) -> tuple[Target, ...]:
  """The targets of a targets file, in its order.

  Raises:
    ValidationError: a file that cannot be read as JSON, or a target with an unknown key,
      an unregistered problem, an entry that is not a planner, or bounds that do not make
      one of the three kinds; the message names the target.
  """
  try:
    payload = json.loads(path.read_text())
  except (OSError, json.JSONDecodeError) as e:
    raise ValidationError(f"targets file {str(path)!r} cannot be read as JSON: {e}") from None
  rows = payload.get("targets") if isinstance(payload, dict) else None
  if not isinstance(rows, list):
    raise ValidationError(f"targets file {str(path)!r} must hold a list under 'targets'")
  return tuple(_target(raw, f"{path.name} target {i}") for i, raw in enumerate(rows))
