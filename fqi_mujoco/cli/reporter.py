"""Progress and notes on stderr for the command line; silent with --quiet (warnings excepted)."""

import math
import sys
import time
from typing import Any

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


class Reporter:
  """Progress on stderr for anything slow, notes and warnings.

  On a terminal, a counted stage is a tqdm bar with its rate and ETA (an open-ended count,
  such as solver iterations, one line redrawn in place); in a log, a line every few
  seconds, with the ETA of a counted stage.
  """

  def __init__(self, quiet: bool):
    self.quiet = quiet
    self._tty = sys.stderr.isatty()
    self._interval = 0.2 if self._tty else 5.0
    self._last = -math.inf
    self._open = False
    self._bar: Any = None
    self._bar_stage: str | None = None
    self._started: dict[str, float] = {}

  def log(self, message: str) -> None:
    """A note; not shown with --quiet."""
    if not self.quiet:
      self._print(message)

  def warn(self, message: str) -> None:
    """A warning: always shown, even with --quiet."""
    self._print(message)

  def _print(self, message: str) -> None:
    if self._bar is not None:
      self._bar.write(message, file=sys.stderr)  # Above the bar, which stays drawn.
      return
    self.end_line()
    print(message, file=sys.stderr, flush=True)

  def progress(self, stage: str, done: int, total: int | None) -> None:
    """Stage progress; total None for an open-ended count (iterations)."""
    if self.quiet:
      return
    now = time.monotonic()
    started = self._started.setdefault(stage, now)
    if self._tty and total:
      self._draw_bar(stage, done, total)
      return
    if now - self._last < self._interval and done != total:
      return
    self._last = now
    if total:
      left = (now - started) / done * (total - done) if done else math.nan
      text = f"{stage}: {done}/{total}" + (f", about {left:.0f} s left" if done else "")
    else:
      text = f"{stage}: iteration {done}"
    if self._tty:
      print(f"\r{text:<60}", end="", file=sys.stderr, flush=True)
      self._open = True
    else:
      print(text, file=sys.stderr, flush=True)

  def _draw_bar(self, stage: str, done: int, total: int) -> None:
    from tqdm import tqdm  # noqa: PLC0415  # Only on a terminal.

    if self._bar is not None and (self._bar_stage != stage or self._bar.total != total):
      self._close_bar()
    if self._bar is None:
      self.end_line()
      self._bar = tqdm(total=total, desc=stage, file=sys.stderr, dynamic_ncols=True)
      self._bar_stage = stage
    self._bar.update(done - self._bar.n)
    if done >= total:
      self._close_bar()

  def _close_bar(self) -> None:
    if self._bar is not None:
      self._bar.close()
      self._bar, self._bar_stage = None, None

  def end_line(self) -> None:
    """Ends a progress line redrawn in place (or a bar), so the next output starts anew."""
    self._close_bar()
    if self._open:
      print(file=sys.stderr, flush=True)
      self._open = False
