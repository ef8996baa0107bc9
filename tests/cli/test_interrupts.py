"""Ctrl-C and SIGTERM end a command wherever they land: never a hang, never lost.

Each case runs in a child interpreter (its signal handlers and import lock are its own),
with the command line's handlers installed as `startup.prepare` installs them.
"""

import subprocess
import sys
import textwrap

import pytest

# The import machinery's own frames, recorded during a real import of a module not yet
# loaded: none is interruptible; this module's code is.
_IMPORT_FRAMES = """
import sys
from fqi_mujoco import interrupts
frames = []
def record(frame, event, arg):
  if frame.f_code.co_filename.startswith("<frozen importlib"):
    frames.append(frame)
sys.setprofile(record)
import fractions
sys.setprofile(None)
print(len(frames) > 0, any(map(interrupts.interruptible, frames)))
print(interrupts.interruptible(sys._getframe()), interrupts.interruptible(None))
"""


def _child(code: str) -> subprocess.CompletedProcess:
  return subprocess.run(
    [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=60
  )


def test_the_import_machinery_is_not_interruptible_and_a_modules_own_code_is():
  assert _child(_IMPORT_FRAMES).stdout.splitlines() == ["True False", "True True"]


# Ctrl-C right after the callback of a module lock took the global import lock: what
# Python does when the signal arrives at that bytecode is to call the handler with that
# frame, which the profile hook does here at that very point.
_CTRL_C_IN_LOCK_CALLBACK = """
import _imp, signal, sys, threading, time
{install}
def ctrl_c_inside_cb(frame, event, arg):
  if event == "c_return" and frame.f_code.co_name == "cb" and arg is _imp.acquire_lock:
    sys.setprofile(None)
    signal.getsignal(signal.SIGINT)(signal.SIGINT, frame)
try:
  sys.setprofile(ctrl_c_inside_cb)
  import fractions  # Not yet loaded: its module lock is made, then dropped (cb runs).
  sys.setprofile(None)
  time.sleep(3)
  print("carried on", flush=True)
except KeyboardInterrupt:
  print("interrupted", flush=True)
other = threading.Thread(target=__import__, args=("xml.dom.minidom",), daemon=True)
other.start()
other.join(5)
print("another thread can import:", not other.is_alive(), flush=True)
"""
_OURS = "from fqi_mujoco.cli import startup\nstartup.handle_interrupts()"


def test_ctrl_c_in_the_import_locks_callback_ends_the_run_and_holds_no_lock():
  result = _child(_CTRL_C_IN_LOCK_CALLBACK.format(install=_OURS))
  assert result.stdout.splitlines() == ["interrupted", "another thread can import: True"], (
    result.stderr
  )


def test_pythons_own_handler_there_leaks_the_import_lock_and_the_interrupt():
  # The case the handler exists for, shown with Python's default: the other thread's
  # import waits forever and the run carries on.
  result = _child(_CTRL_C_IN_LOCK_CALLBACK.format(install=""))
  assert result.stdout.splitlines() == ["carried on", "another thread can import: False"]
  assert "Exception ignored in" in result.stderr


_CTRL_C_IN_A_FINALIZER = """
import signal, time
{install}
class Held:
  def __del__(self):
    signal.raise_signal(signal.SIGINT)  # Handled here, in the finalizer.
try:
  Held()
  time.sleep(3)
  print("carried on", flush=True)
except KeyboardInterrupt:
  print("interrupted", flush=True)
"""


@pytest.mark.parametrize("install, expected", [(_OURS, "interrupted"), ("", "carried on")])
def test_ctrl_c_swallowed_by_a_finalizer_is_sent_again(install, expected):
  result = _child(_CTRL_C_IN_A_FINALIZER.format(install=install))
  assert result.stdout.splitlines() == [expected], result.stderr


def test_sigterm_acts_as_ctrl_c():
  code = f"{_OURS}\nimport os, signal, time\ntry:\n"
  code += "  os.kill(os.getpid(), signal.SIGTERM)\n  time.sleep(10)\n"
  code += "except KeyboardInterrupt:\n  print('interrupted')\n"
  assert _child(code).stdout.splitlines() == ["interrupted"]


def test_installing_twice_wraps_the_unraisable_hook_once():
  code = f"{_OURS}\nimport sys\nfirst = sys.unraisablehook\nstartup.handle_interrupts()\n"
  code += "print(sys.unraisablehook is first)\n"
  assert _child(code).stdout.strip() == "True"


# The call watch's timeout, due while the entry's call is inside an import, is the same
# case: raised once the import machinery is left, in the entry's own code.
_TIMEOUT_IN_LOCK_CALLBACK = """
import _imp, signal, sys, time
from fqi_mujoco.controllers import watchdog
watchdog.begin("slow:make", "__call__(state)", 0, 1e6)  # Installs the handler.
watcher = watchdog._WATCHER
watcher.ended = watcher.current  # As the watcher marks a call past its timeout.
def timeout_inside_cb(frame, event, arg):
  if event == "c_return" and frame.f_code.co_name == "cb" and arg is _imp.acquire_lock:
    sys.setprofile(None)
    watcher._on_signal(signal.SIGUSR2, frame)
try:
  sys.setprofile(timeout_inside_cb)
  import fractions
  sys.setprofile(None)
  time.sleep(3)
  print("carried on", flush=True)
except watchdog.CallTimeout as e:
  print("ended:", e, flush=True)
print("import lock held:", _imp.lock_held(), flush=True)
"""


def test_a_call_timeout_due_inside_an_import_is_raised_after_it():
  result = _child(_TIMEOUT_IN_LOCK_CALLBACK)
  assert result.stdout.splitlines() == [
    "ended: slow:make: __call__(state) at control step 0 did not return within 1e+06 s "
    "(call_timeout)",
    "import lock held: False",
  ], result.stderr
