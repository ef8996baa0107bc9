"""Running the command line in a child process, decoding its videos, and requiring GL."""

import os
import subprocess
import sys

import imageio_ffmpeg
import numpy as np
import pytest

from fqi_mujoco.rendering import gl_backend

_TESTS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def child_env() -> dict[str, str]:
  """The environment of a child command line: this one's, with the tests' folder on the
  module path, so that `--controllers support.user_entry:make` finds the test entries."""
  paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
  return {**os.environ, "PYTHONPATH": os.pathsep.join([_TESTS, *paths])}


def run(*args, check=True):
  result = subprocess.run(
    [sys.executable, "-m", "fqi_mujoco", *args],
    capture_output=True,
    text=True,
    timeout=300,
    env=child_env(),
  )
  if check and result.returncode != 0:
    raise AssertionError(f"exit {result.returncode}:\n{result.stderr}")
  return result


def decode_mp4(path) -> tuple[np.ndarray, float]:
  """(frames, fps) through the packaged ffmpeg (mediapy's reader passes an option that
  ffmpeg 9 removed)."""
  reader = imageio_ffmpeg.read_frames(str(path))
  meta = next(reader)
  width, height = meta["size"]
  frames = [np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader]
  return np.array(frames), meta["fps"]


def require_gl():
  """Rendering tests skip only where no GL backend loads at all; under CI they must run."""
  for backend in ("egl", "osmesa"):
    if gl_backend.works(backend)[0]:
      return
  if os.environ.get("CI"):
    pytest.fail("no OpenGL backend (EGL or OSMesa) loads on this CI machine")
  pytest.skip("no OpenGL backend (EGL or OSMesa) loads on this machine")


def one_line_error(result, *needles):
  """Asserts exit status 2 and one line on stderr holding every needle; returns the line."""
  assert result.returncode == 2, result.stderr
  lines = result.stderr.strip().splitlines()
  assert len(lines) == 1, result.stderr
  assert "Traceback" not in result.stderr
  for needle in needles:
    assert needle in lines[0], lines[0]
  return lines[0]


def main_in_process(monkeypatch, argv):
  """`fqi-mujoco ARGV` in this process: its exit status. What the command line changes for
  its process (the GL backend's variables, the module path, PYTHONPATH, the handlers of
  SIGINT and SIGTERM, the unraisable hook) is put back after the test, so that later tests
  and their child processes do not inherit it."""
  import signal

  from fqi_mujoco.cli import main as cli

  for name in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "PYTHONPATH"):
    if name in os.environ:
      monkeypatch.setenv(name, os.environ[name])
    else:  # Recorded as absent, so that undo removes what the command line sets.
      monkeypatch.setenv(name, "")
      monkeypatch.delenv(name)
  monkeypatch.setattr(sys, "path", list(sys.path))
  monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)
  previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
  try:
    return cli.main(list(argv))
  except SystemExit as e:  # argparse's own usage errors exit from inside.
    return int(e.code or 0)
  finally:
    for signum, handler in previous.items():
      signal.signal(signum, handler)


def run_here(monkeypatch, capsys, *args):
  """`run(*args, check=False)` in this process (no interpreter to start: a fraction of the
  time): a CompletedProcess with the exit status and what was printed."""
  capsys.readouterr()  # Only this command's output.
  code = main_in_process(monkeypatch, [str(a) for a in args])
  out = capsys.readouterr()
  return subprocess.CompletedProcess(list(args), code, out.out, out.err)
