"""The benchmark's table: one row per (entry, problem), the same cells in benchmark.md and
on its offline page, and the report that adds the aggregate and the budgets not run."""

from collections.abc import Sequence
from typing import Any

from fqi_mujoco.rendering.labels import row_label
from fqi_mujoco.storage import markdown
from fqi_mujoco.studies.benchmark import aggregate

__all__ = ["HEADER", "markdown_report", "markdown_table", "success_cell", "table_cells"]

HEADER = (
  "controller | problem | mean | min | IQM [95% CI] | success | offline s | offline transitions"
  " | online ms (median / p99) | physics steps per control step | clipped steps"
  " | real-time factor (missed deadlines)"
)


def success_cell(row: dict[str, Any]) -> str:
  """The row's success cell: held/starts for fixed starts judged by a success rule; else
  empty (a suite task's episodes, or starts on a problem without a rule, whose verdicts
  are None: a file written before `successes` was None there says 0 for them)."""
  if "starts" not in row or all(s.get("success") is None for s in row["starts"]):
    return ""
  return f"{row['successes']}/{len(row['starts'])}"


def table_cells(rows: Sequence[dict[str, Any]]) -> list[tuple[str, ...]]:
  """Each row's formatted cells, under HEADER: the markdown table's and the page's."""
  return [
    (
      row_label(r),
      r["problem"],
      f"{r['mean']:.1f}",
      f"{r['min']:.1f}",
      f"{r['iqm']:.1f} [{r['ci95'][0]:.1f}, {r['ci95'][1]:.1f}]",
      success_cell(r),
      f"{r['offline_s']:.1f}",
      f"{r['offline_transitions']:,}",
      f"{r['online_ms_median']:.2f} / {r['online_ms_p99']:.2f}",
      f"{r['online_steps_per_control_step']:,}",
      f"{r.get('clipped_steps', 0):,} / {r['control_steps']:,}",
      _real_time_cell(r),
    )
    for r in rows
  ]


def _real_time_cell(row: dict[str, Any]) -> str:
  """The real-time column: the factor with the missed deadlines, or the agent's factor with
  the plan's age when applied (median / p99)."""
  if "real_time" not in row:
    return ""
  rt = row["real_time"]
  if rt.get("mode") == "agent":
    if rt["plan_age_ms_median"] is None:
      return f"{rt['factor']:.2f} (agent; no step applied a plan)"
    return (
      f"{rt['factor']:.2f} (agent; plan age {rt['plan_age_ms_median']:.0f} / "
      f"{rt['plan_age_ms_p99']:.0f} ms)"
    )
  return f"{rt['factor']:.2f} ({rt['missed_deadlines']:,})"


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
  """The benchmark as a markdown table, one row per (entry, problem)."""
  return markdown.table(HEADER, table_cells(rows))


def markdown_report(
  rows: Sequence[dict[str, Any]], section: dict[str, Any], infeasible: Sequence[dict[str, str]]
) -> str:
  """benchmark.md, and its page: the table, the aggregate across tasks, the budgets not run."""
  text = markdown_table(rows) + "\n".join(aggregate.markdown_lines(section)) + "\n"
  if infeasible:
    text += "\nNot run, their budget holds no plan:\n\n" + "".join(
      f"- {x['controller']} on {x['problem']}: {x['why']}\n" for x in infeasible
    )
  return text
