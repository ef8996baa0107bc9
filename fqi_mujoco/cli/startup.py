"""The process's start-up, in one named step: everything done once, before a command runs.

The steps, in order, and why each is here rather than in the code that benefits:
1. Garbage collection waits until the start-up imports are done, then they are frozen:
   the imports allocate about a million long-lived objects, and collecting among them
   is wasted work (the benchmark's end-to-end figure shows the start-up's share).
2. The OpenGL backend is chosen, before mujoco is imported (it reads MUJOCO_GL once).
3. The umask is read, once, before any thread writes a file (see `storage.atomic`).
4. SIGTERM is made to act as Ctrl-C, so a terminated run cleans up the same way, and
   neither is raised where Python cannot take it (inside its import machinery, or lost in
   a finalizer): it is sent again a moment later (`fqi_mujoco.interrupts`).
5. The command's own module is imported, with the heavy modules it needs (no other
   subcommand's: `--help` and `--version` import none of them).
6. A second thread loads numba's machine code for the sweeps, imports matplotlib and reads
   the installed versions, while the main thread builds the model with the GIL released.
7. Python warnings (a model whose next states leave the partition's bounds) print as one
   line, "warning: ...", like the command line's own.

`end` is the last step, when the command line (not Python code calling `main`) is done.
"""

from collections.abc import Callable
import contextlib
import gc
import importlib
import signal
import sys
import threading
from types import FrameType
from typing import TextIO
import warnings

from fqi_mujoco import interrupts

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


def _one_line_warning(
  message: Warning | str,
  category: type[Warning],
  filename: str,
  lineno: int,
  file: TextIO | None = None,
  line: str | None = None,
) -> None:
  del category, filename, lineno, line
  print(f"warning: {message}", file=file or sys.stderr, flush=True)


def _interrupt(signum: int, frame: FrameType | None) -> None:
  """Ctrl-C's and SIGTERM's handler: KeyboardInterrupt, where Python can take it."""
  if not interrupts.interruptible(frame):
    interrupts.redeliver(signum)
    return
  raise KeyboardInterrupt


def _on_unraisable(
  previous: Callable[["sys.UnraisableHookArgs"], object],
) -> Callable[["sys.UnraisableHookArgs"], None]:
  """`sys.unraisablehook` that sends a swallowed interrupt again (one raised in a
  finalizer or weakref callback, which Python would only report); others go to
  `previous`."""

  def hook(unraisable: "sys.UnraisableHookArgs") -> None:
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
      interrupts.redeliver(signal.SIGINT)
    else:
      previous(unraisable)

  hook.redelivers_interrupts = True  # type: ignore[attr-defined]  # Ours: installed once.
  return hook


def handle_interrupts() -> None:
  """Installs Ctrl-C's and SIGTERM's handler and the hook for swallowed interrupts (from
  the main thread: Python's rule for handlers)."""
  signal.signal(signal.SIGINT, _interrupt)
  signal.signal(signal.SIGTERM, _interrupt)
  if not getattr(sys.unraisablehook, "redelivers_interrupts", False):  # A second `main`.
    sys.unraisablehook = _on_unraisable(sys.unraisablehook)


def _warm_up_reproduce() -> None:
  """What `reproduce` needs after the model build: the sweep kernels, matplotlib and the
  installed versions its record names."""
  from fqi_mujoco.algorithm import sweeps  # noqa: PLC0415
  from fqi_mujoco.problems import paper_setup  # noqa: PLC0415
  from fqi_mujoco.storage import provenance  # noqa: PLC0415

  provenance.versions()
  # A failure here (an unwritable kernel cache) is reported by the main thread's own call.
  with contextlib.suppress(Exception):
    sweeps.kernels(paper_setup.N_ACTIONS)
  importlib.import_module("fqi_mujoco.rendering.figures")


_WARM_UPS: dict[str, Callable[[], None]] = {"reproduce": _warm_up_reproduce}


def prepare(*, command: str, rendering: bool, log: Callable[[str], object]) -> None:
  """Runs the start-up steps for `command`.

  Args:
    command: the subcommand's name (decides what the second thread prepares).
    rendering: whether the command renders (decides the GL backend).
    log: where notes go (a GL fallback).

  Raises:
    NoGLBackendError: (a ValidationError) no usable GL backend for a rendering command, or
      a MUJOCO_GL that names none.
  """
  gc.disable()
  try:
    from fqi_mujoco.rendering import gl_backend  # noqa: PLC0415  # Before mujoco loads.

    gl_backend.select(rendering=rendering, log=log)
    from fqi_mujoco.storage import atomic  # noqa: PLC0415

    atomic.file_mode()
    handle_interrupts()
    warnings.showwarning = _one_line_warning
    from fqi_mujoco.cli import subcommands  # noqa: PLC0415

    if command in subcommands.SUBCOMMANDS:
      subcommands.subcommand(command)  # Its own module alone: a command imports what it runs.
    warm_up = _WARM_UPS.get(command)
    if warm_up is not None:
      # A daemon: a usage error then exits at once instead of waiting for it.
      threading.Thread(target=warm_up, name="fqi-warm-up", daemon=True).start()
    gc.freeze()
  finally:
    gc.enable()


def end() -> None:
  """The process's last step: every object it holds is frozen before Python exits.

  Python's finalization would run the cyclic garbage collector over every object the run
  left (numba's, matplotlib's, dm_control's and the run's own), about 0.3 s after
  `reproduce` on 2 cores, only for the process to hand all its memory back to the OS a
  moment later; frozen objects are skipped. It changes nothing else: `atexit` handlers and
  `weakref.finalize` callbacks still run, and every file a subcommand writes is closed
  before it returns. Only for a process that ends next: frozen objects are never collected.
  """
  gc.freeze()
