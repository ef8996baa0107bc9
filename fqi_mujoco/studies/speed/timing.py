"""The bench's one clock: the median wall time of a call over repeats, or of two alternately,
a child process's wall time, peak memory and CPU time, and the memory's copy bandwidth."""

from collections.abc import Callable
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

__all__ = ["alternate_medians", "child_run", "copy_bandwidth", "median_seconds"]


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


def child_run(args: list[str]) -> tuple[float, float, float, str]:
  """Runs a Python child to completion: (wall seconds, peak RSS MiB, CPU seconds, stdout),
  its CPU time the user and system time of all its threads."""
  start = time.perf_counter()
  with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
    process = subprocess.Popen([sys.executable, *args], stdout=out, stderr=err)
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    out.seek(0)
    err.seek(0)
    if process.returncode != 0:
      raise RuntimeError(f"{args} failed ({process.returncode}): {err.read()[-2000:]}")
    return wall, usage.ru_maxrss / 1024.0, usage.ru_utime + usage.ru_stime, out.read()


def copy_bandwidth() -> float:
  """This machine's memory bandwidth, bytes a second: a 256 MiB copy (read and write),
  median of 3, measured in the calling process (a growth point's, beside its sweeps)."""
  source = np.ones(1 << 25)
  target = np.empty_like(source)
  seconds = median_seconds(lambda: np.copyto(target, source), 3)
  return 2 * source.nbytes / seconds
