"""Choosing MuJoCo's off-screen OpenGL backend before mujoco is imported: EGL, else OSMesa.

MuJoCo and dm_control read MUJOCO_GL once, at import, so the choice is made by trying each
backend in a short-lived subprocess first. A backend the user named in MUJOCO_GL is tried
the same way, so that a missing library or display fails before any work, in one line.
"""

from collections.abc import Callable
import os
import subprocess
import sys

from fqi_mujoco.errors import ValidationError

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

BACKENDS = ("egl", "osmesa", "glfw")  # What MuJoCo's Python bindings accept, with "disable".

# A real render of an empty model, with warnings as errors: some backends (glfw without a
# display) only warn when the context fails, and fail later, at the first frame.
_PROBE = (
  "import warnings; warnings.simplefilter('error'); import mujoco; "
  "m = mujoco.MjModel.from_xml_string('<mujoco/>'); r = mujoco.Renderer(m, 16, 16); "
  "r.render(); r.close()"
)


class NoGLBackendError(ValidationError):
  """No usable OpenGL backend: none can make a context here, or MUJOCO_GL names a bad one."""


def works(backend: str) -> tuple[bool, str]:
  """Whether `backend` makes an OpenGL context in a fresh process, and the error if not."""
  return _works(backend)


def _works(backend: str) -> tuple[bool, str]:
  env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
  try:
    result = subprocess.run(
      [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=60
    )
  except subprocess.TimeoutExpired:
    return False, "timed out"
  lines = result.stderr.strip().splitlines()
  return result.returncode == 0, (lines[-1] if lines else f"exit {result.returncode}")


def select(*, rendering: bool, log: Callable[[str], object] = print) -> str:
  """Sets MUJOCO_GL (and PYOPENGL_PLATFORM) for this process; call before importing mujoco.

  Args:
    rendering: whether this process will render. If not, rendering is disabled so that no
      backend is loaded (and no display is looked for), whatever MUJOCO_GL says.
    log: where a note goes when EGL fails and OSMesa is used instead.

  Returns:
    The backend: the user's MUJOCO_GL if set and rendering, else "egl", "osmesa" or
    "disable".

  Raises:
    NoGLBackendError: MUJOCO_GL names no backend, or rendering was asked for and the
      user's backend, or else both EGL and OSMesa, cannot make a context.
  """
  chosen = os.environ.get("MUJOCO_GL", "")
  if chosen and chosen.lower() not in (*BACKENDS, "disable"):
    raise NoGLBackendError(
      f"MUJOCO_GL={chosen!r} is not an OpenGL backend MuJoCo knows; "
      f"set it to one of {', '.join(BACKENDS)} or unset it"
    )
  if chosen and rendering and chosen.lower() != "disable":
    ok, error = _works(chosen.lower())
    if not ok:
      raise NoGLBackendError(
        f"MUJOCO_GL={chosen} cannot make an OpenGL context here "
        f"({error}); unset MUJOCO_GL to let fqi-mujoco choose, or run "
        f"without rendering (reproduce --no-video, no --video)"
      )
    os.environ["PYOPENGL_PLATFORM"] = chosen.lower()
    return chosen  # The user's explicit choice, which works.
  if chosen and rendering:
    raise NoGLBackendError(
      "MUJOCO_GL=disable turns rendering off, but this command renders; "
      "unset MUJOCO_GL, or run without rendering"
    )
  if not rendering:
    os.environ["MUJOCO_GL"] = "disable"
    return "disable"
  egl_ok, egl_error = _works("egl")
  if egl_ok:
    backend = "egl"
  else:
    osmesa_ok, osmesa_error = _works("osmesa")
    if not osmesa_ok:
      raise NoGLBackendError(
        f"no off-screen OpenGL backend works here (EGL: {egl_error}; "
        f"OSMesa: {osmesa_error}); install Mesa's EGL or OSMesa "
        f"library, or run without rendering (reproduce --no-video, "
        f"rollout without --video)"
      )
    log(f"note: EGL is not available ({egl_error}); rendering with OSMesa (slower)")
    backend = "osmesa"
  os.environ["MUJOCO_GL"] = backend
  os.environ["PYOPENGL_PLATFORM"] = backend
  return backend
