"""Progress and notes on stderr for the command line; silent with --quiet (warnings excepted)."""

import math
import sys
import time

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


class Reporter:
  """Progress on stderr for anything slow, notes and warnings.

  On a terminal one line is redrawn in place; in a log, a line every few seconds.
  """

  def __init__(self, quiet: bool):
    self.quiet = quiet
    self._tty = sys.stderr.isatty()
    self._interval = 0.2 if self._tty else 5.0
    self._last = -math.inf
    self._open = False

  def log(self, message: str) -> None:
    """A note; not shown with --quiet."""
    if not self.quiet:
      self.end_line()
      print(message, file=sys.stderr, flush=True)

  def warn(self, message: str) -> None:
    """A warning: always shown, even with --quiet."""
    self.end_line()
    print(message, file=sys.stderr, flush=True)

  def progress(self, stage: str, done: int, total: int | None) -> None:
    """Stage progress, rate-limited; total None for an open-ended count (iterations)."""
    now = time.monotonic()
    if self.quiet or now - self._last < self._interval:
      return
    self._last = now
    text = f"{stage}: {done}/{total}" if total else f"{stage}: iteration {done}"
    if self._tty:
      print(f"\r{text:<60}", end="", file=sys.stderr, flush=True)
      self._open = True
    else:
      print(text, file=sys.stderr, flush=True)

  def end_line(self) -> None:
    """Ends a progress line redrawn in place, so the next output starts on its own line."""
    if self._open:
      print(file=sys.stderr, flush=True)
      self._open = False
