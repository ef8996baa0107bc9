"""The bench's one clock: the median wall time of a call over repeats, or of two alternately."""

from collections.abc import Callable
import time

import numpy as np

__all__ = ["alternate_medians", "median_seconds"]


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


def alternate_medians(
  first: Callable[[], object], second: Callable[[], object], repeats: int
) -> tuple[float, float]:
  """The medians of `repeats` timed calls of each, s, called alternately (first, second,
  first, ...), so that a machine that slows down or speeds up part-way weighs on both."""
  times: tuple[list[float], list[float]] = ([], [])
  for _ in range(repeats):
    for fn, record in ((first, times[0]), (second, times[1])):
      start = time.perf_counter()
      fn()
      record.append(time.perf_counter() - start)
  return float(np.median(times[0])), float(np.median(times[1]))
