"""What a benchmark row is called in a table, a legend or a tick label.

A row is one entry on one problem; a learned entry trained from several seeds has a row
per training seed (its `train_seed`), each named with its seed so that none hides another.
"""

from collections.abc import Mapping
from typing import Any

__all__ = ["row_label"]


def row_label(row: Mapping[str, Any]) -> str:
  """The row's entry, with its training seed where it has one: "sac (seed 1)"."""
  if row.get("train_seed") is None:
    return str(row["controller"])
  return f"{row['controller']} (seed {row['train_seed']})"
