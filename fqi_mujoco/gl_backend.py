"""Choosing MuJoCo's off-screen OpenGL backend before mujoco is imported: EGL, else OSMesa.

MuJoCo and dm_control read MUJOCO_GL once, at import, so the choice is made by trying each
backend in a short-lived subprocess first.
"""

import os
import subprocess
import sys

__all__ = ["NoGLBackendError", "select"]

_PROBE = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"


class NoGLBackendError(RuntimeError):
  """No off-screen OpenGL backend can make a context on this machine."""


def _works(backend: str) -> tuple[bool, str]:
  env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
  try:
    result = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                            text=True, timeout=60)
  except subprocess.TimeoutExpired:
    return False, "timed out"
  lines = result.stderr.strip().splitlines()
  return result.returncode == 0, (lines[-1] if lines else f"exit {result.returncode}")


def select(*, rendering: bool, log=print) -> str:
  """Sets MUJOCO_GL (and PYOPENGL_PLATFORM) for this process; call before importing mujoco.

  Args:
    rendering: whether this process will render. If not, rendering is disabled so that no
      backend is loaded (and no display is looked for).
    log: where a note goes when EGL fails and OSMesa is used instead.

  Returns:
    The backend: the user's MUJOCO_GL if set, else "egl", "osmesa" or "disable".

  Raises:
    NoGLBackendError: rendering was asked for and neither EGL nor OSMesa works.
  """
  if os.environ.get("MUJOCO_GL"):
    return os.environ["MUJOCO_GL"]  # The user's explicit choice.
  if not rendering:
    os.environ["MUJOCO_GL"] = "disable"
    return "disable"
  egl_ok, egl_error = _works("egl")
  if egl_ok:
    backend = "egl"
  else:
    osmesa_ok, osmesa_error = _works("osmesa")
    if not osmesa_ok:
      raise NoGLBackendError(f"no off-screen OpenGL backend works here (EGL: {egl_error}; "
                             f"OSMesa: {osmesa_error}); install Mesa's EGL or OSMesa "
                             f"library, or run without rendering (reproduce --no-video, "
                             f"rollout without --video)")
    log(f"note: EGL is not available ({egl_error}); rendering with OSMesa (slower)")
    backend = "osmesa"
  os.environ["MUJOCO_GL"] = backend
  os.environ["PYOPENGL_PLATFORM"] = backend
  return backend
