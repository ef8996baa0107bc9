"""The bench's one clock: the median wall time of a call over repeats."""

from collections.abc import Callable
import time

import numpy as np

__all__ = ["median_seconds"]


def median_seconds(fn: Callable[[], object], repeats: int, *, warm: bool = False) -> float:
  """The median of `repeats` timed calls of fn, s; with `warm`, one untimed call first (a
  thread pool's first call builds its work)."""
  if warm:
    fn()
  times = []
  for _ in range(repeats):
    start = time.perf_counter()
    fn()
    times.append(time.perf_counter() - start)
  return float(np.median(times))
