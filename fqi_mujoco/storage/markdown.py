"""Markdown tables, for the tables a run writes beside its JSON."""

from collections.abc import Sequence

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


def table(header: str, rows: Sequence[Sequence[object]]) -> str:
  """A markdown table of already formatted cells, one line per row, ending in a newline.

  Args:
    header: the header row's cells separated by " | ", e.g. "level | sets".
    rows: one sequence of cells per row.
  """
  headers = header.split(" | ")
  lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
  lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
  return "\n".join(lines) + "\n"
