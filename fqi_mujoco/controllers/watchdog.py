"""A watch on each control step's call into an entry: a stalled entry is named, not waited
on in silence.

When a call has not returned after `WARN_AFTER_S` (60 s), one line on stderr names the
entry, where it runs (problem, episode or start) and the control step. With a timeout
(`--call-timeout S`), a call still running after S seconds is ended: the main thread is
sent a signal whose handler raises `CallTimeout` inside the entry's code, which the
contract reports as the entry's error (one line, exit status 2), and the cells finished
before it are kept.

One daemon thread per process does the watching, woken a few times a second; a call only
writes its start time and step into a slot (a few hundred nanoseconds, so the measured
per-call times are the entry's own). The handler can only be installed from the main
thread, and only the main thread can be interrupted: a call made from another thread is
warned about but never ended.
"""

from collections.abc import Iterator
import contextlib
import os
import signal
import sys
import threading
import time
from types import FrameType
from typing import NamedTuple

from fqi_mujoco import interrupts, validation
from fqi_mujoco.errors import EntryError

__all__ = ["CallTimeout", "WARN_AFTER_S", "begin", "check_timeout", "end", "where"]

WARN_AFTER_S = 60.0  # A call running this long is named on stderr, once.
_POLL_S = 0.1  # How often the watcher looks: the timeout is kept to about this.
_SIGNAL = signal.SIGUSR2  # Sent to the main thread to end a call past its timeout.


class CallTimeout(EntryError):
  """An entry's call that did not return within the run's --call-timeout."""


def check_timeout(timeout_s: float | None) -> float | None:
  """The call timeout as seconds > 0, or None for none.

  Raises:
    ValidationError: not a positive finite number.
  """
  if timeout_s is None:
    return None
  return float(validation.number("call_timeout", timeout_s, above=0, finite=True, unit="seconds"))


class _Call(NamedTuple):
  """The call being watched: when it began and what it is (a new tuple per call, so that
  the watcher's "warned" and "ended" marks, kept by identity, are per call)."""

  began: float
  name: str
  call: str
  step: int
  where: str
  timeout_s: float | None
  main: bool


class _Watcher:
  def __init__(self) -> None:
    self.current: _Call | None = None
    self.where: list[str] = []  # What `in_context` says of the running entry, innermost last.
    self.warned: _Call | None = None
    self.ended: _Call | None = None
    self.started = False
    self.handler = False  # Whether the signal's handler is ours (only then is it sent).
    self.main_ident = threading.main_thread().ident
    os.register_at_fork(after_in_child=self._forked)

  def _forked(self) -> None:
    self.started = False  # A forked child has no watcher thread: start its own.
    self.main_ident = threading.main_thread().ident

  def start(self) -> None:
    self.started = True
    threading.Thread(target=self._watch, name="fqi-mujoco call watch", daemon=True).start()

  def install_handler(self) -> None:
    """From the main thread only (Python's rule), before its first watched call."""
    signal.signal(_SIGNAL, self._on_signal)
    self.handler = True

  def _on_signal(self, signum: int, frame: FrameType | None) -> None:
    call = self.current
    if call is not None and self.ended is call:
      if not interrupts.interruptible(frame):  # Inside an import the entry makes.
        interrupts.redeliver(signum)
        return
      self.ended = None  # Raised once; the contract reports it.
      raise CallTimeout(
        f"{call.name}: {call.call} at control step {call.step} did not return within "
        f"{call.timeout_s:g} s (call_timeout)"
      )

  def _watch(self) -> None:
    while True:
      time.sleep(_POLL_S)
      call = self.current
      if call is None:
        continue
      running = time.monotonic() - call.began
      if call.timeout_s is not None and running > call.timeout_s and call.main:
        if self.ended is not call and self.handler:
          self.ended = call
          signal.pthread_kill(self.main_ident or 0, _SIGNAL)
      elif running > WARN_AFTER_S and self.warned is not call:
        self.warned = call
        where = f" on {call.where}" if call.where else ""
        print(
          f"fqi-mujoco: {call.name}{where}: {call.call} at control step {call.step} has not "
          f"returned after {running:.0f} s",
          file=sys.stderr,
          flush=True,
        )


_WATCHER = _Watcher()


@contextlib.contextmanager
def where(text: str) -> Iterator[None]:
  """Names where the entry runs (problem, episode) in the watcher's lines, inside."""
  _WATCHER.where.append(text)
  try:
    yield
  finally:
    _WATCHER.where.pop()


def begin(name: str, call: str, step: int, timeout_s: float | None) -> None:
  """Watches the entry `name`'s `call` ("__call__(state)") at control `step`, until `end()`.
  A few hundred nanoseconds: it only fills the watcher's slot."""
  if not _WATCHER.started:
    _WATCHER.start()
  on_main = threading.get_ident() == _WATCHER.main_ident
  if on_main and not _WATCHER.handler:
    _WATCHER.install_handler()
  place = _WATCHER.where[-1] if _WATCHER.where else ""
  _WATCHER.current = _Call(time.monotonic(), name, call, step, place, timeout_s, on_main)


def end() -> None:
  """The watched call returned (or raised)."""
  _WATCHER.current = None
