"""Exceptions raised from signal handlers, only where Python can take them.

A Python signal handler runs in the main thread between two bytecodes of whatever code is
running there, and an exception it raises appears at that point. Two kinds of point lose
the exception or worse:

- **Python's import machinery** (`<frozen importlib._bootstrap>`) takes and releases the
  global import lock between its own bytecodes, with no `try` around every pair: an
  exception right after `_imp.acquire_lock()` in the weakref callback of a module lock
  (`_get_module_lock`'s `cb`, Python 3.10 to 3.13) leaves the lock held. Every other thread's
  next import then waits forever, and so does the main thread once it needs a module
  that thread is importing: a Ctrl-C that hangs the process instead of ending it.
- **Finalizers and weakref callbacks** (`__del__`, `weakref.finalize`, that same `cb`):
  Python reports an exception raised there as unraisable ("Exception ignored in ...") and
  goes on, so the interrupt is lost and the run carries on as if never stopped.

So a handler asks `interruptible(frame)` first, and where it is not, `redeliver` sends
the same signal to the main thread again a moment later, when it has left that code; a
swallowed exception is sent again the same way (`sys.unraisablehook`, `cli.startup`).
"""

import signal
import threading
from types import FrameType

__all__ = ["interruptible", "redeliver"]

REDELIVER_AFTER_S = 0.005  # Long enough to leave a few bytecodes of importlib behind.


def interruptible(frame: FrameType | None) -> bool:
  """Whether an exception may be raised in `frame`, the innermost frame a signal handler
  was given: False inside Python's import machinery, whose lock handling it would break.

  The frames of a module being imported are the module's own code, not the machinery's,
  and are interruptible: importlib releases its locks around them.
  """
  return frame is None or not frame.f_code.co_filename.startswith("<frozen importlib")


def redeliver(signum: int, *, after_s: float = REDELIVER_AFTER_S) -> None:
  """Sends `signum` to the main thread again after `after_s` seconds, from a daemon thread
  (to the main thread itself, so that a blocking call there is interrupted as by the first
  signal)."""
  main = threading.main_thread().ident
  timer = threading.Timer(after_s, signal.pthread_kill, (main, signum))
  timer.daemon = True
  timer.start()
