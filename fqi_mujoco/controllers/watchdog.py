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
import dataclasses
import signal
import sys
import threading
import time
from types import FrameType

from fqi_mujoco.errors import EntryError, ValidationError

__all__ = ["CallTimeout", "WARN_AFTER_S", "check_timeout", "watched", "where"]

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
  if (
    isinstance(timeout_s, bool)
    or not isinstance(timeout_s, (int, float))
    or not 0 < timeout_s < float("inf")
  ):
    raise ValidationError(f"call_timeout must be seconds > 0, got {timeout_s!r}")
  return float(timeout_s)


@dataclasses.dataclass
class _Call:
  """The call being watched: when it began, what it is, and whether it was warned of."""

  began: float
  name: str
  call: str
  step: int
  where: str
  timeout_s: float | None
  main: bool
  warned: bool = False
  ended: bool = False


class _Watcher:
  def __init__(self) -> None:
    self.current: _Call | None = None
    self.where: list[str] = []  # What `in_context` says of the running entry, innermost last.
    self._thread: threading.Thread | None = None
    self._handler_installed = False

  def start(self) -> None:
    if self._thread is None or not self._thread.is_alive():
      self._thread = threading.Thread(target=self._watch, name="fqi-mujoco call watch", daemon=True)
      self._thread.start()
    if not self._handler_installed and threading.current_thread() is threading.main_thread():
      signal.signal(_SIGNAL, self._on_signal)
      self._handler_installed = True

  def _on_signal(self, signum: int, frame: FrameType | None) -> None:
    del signum, frame
    call = self.current
    if call is not None and call.ended:
      call.ended = False  # Raised once; the contract reports it.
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
        if not call.ended:
          call.ended = True
          signal.pthread_kill(threading.main_thread().ident or 0, _SIGNAL)
      elif running > WARN_AFTER_S and not call.warned:
        call.warned = True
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


@contextlib.contextmanager
def watched(name: str, call: str, step: int, timeout_s: float | None) -> Iterator[None]:
  """Watches the entry `name`'s `call` ("__call__(state)") at control `step`."""
  _WATCHER.start()
  on_main = threading.current_thread() is threading.main_thread()
  place = _WATCHER.where[-1] if _WATCHER.where else ""
  _WATCHER.current = _Call(time.monotonic(), name, call, step, place, timeout_s, on_main)
  try:
    yield
  finally:
    _WATCHER.current = None
