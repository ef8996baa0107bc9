"""Every bad input ends in one line on stderr, exit status 2, no traceback; bugs keep theirs."""

import os
import pathlib
import signal

import numpy as np
import pytest

from fqi_mujoco.algorithm import sweeps
from fqi_mujoco.app import cli, commands
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.rendering import gl_backend
from support.cli import require_gl, run

_COARSE = ["--angle-cores=-180,-90,0,5,90", "--velocity-cores=-360,0,360"]


def _one_line_error(result, *needles):
  assert result.returncode == 2, result.stderr
  lines = result.stderr.strip().splitlines()
  assert len(lines) == 1, result.stderr
  assert "Traceback" not in result.stderr
  for needle in needles:
    assert needle in lines[0], lines[0]
  return lines[0]


@pytest.mark.parametrize(
  "args, needles",
  [
    (["reproduce", "--out", ""], ["--out", "''"]),
    (["reproduce", "--out", ".", "--no-video"], ["--out", "current directory"]),
    (["reproduce", "--no-video", "--angle-cores=10,0,-10"], ["--angle-cores", "deg"]),
    (["reproduce", "--no-video", "--angle-cores=0,400"], ["--angle-cores", "one turn"]),
    (["reproduce", "--no-video", "--velocity-cores=-36000,0,36000"], ["--velocity-cores", "deg/s"]),
    (["reproduce", "--no-video", "--seconds", "1e12"], ["trajectory", "GiB"]),
    (["rollout", "m.npz", "--x0", "1,b"], ["--x0"]),
  ],
)
def test_bad_values_are_one_line(args, needles, tmp_path):
  if "--out" not in args and args[0] == "reproduce":
    args = [*args, "--out", str(tmp_path / "out")]
  _one_line_error(run(*args, check=False), *needles)
  assert not (tmp_path / "out").exists()


def test_a_partition_too_large_is_refused_with_its_size(tmp_path):
  angles = ",".join(f"{v:g}" for v in np.linspace(-180, 180, 200, endpoint=False))
  velocities = ",".join(f"{v:g}" for v in np.linspace(-360, 360, 100))
  result = run(
    "reproduce",
    "--no-video",
    "--out",
    str(tmp_path / "out"),
    f"--angle-cores={angles}",
    f"--velocity-cores={velocities}",
    check=False,
  )
  line = _one_line_error(result, "400,000,000 sets", "GiB")
  assert "available" in line
  assert not (tmp_path / "out").exists()


def test_solve_output_that_is_a_directory(tmp_path):
  (tmp_path / "d.npz").mkdir()
  result = run("solve", "--output", str(tmp_path / "d.npz"), *_COARSE, check=False)
  _one_line_error(result, "--output", "directory")


def test_rollout_refuses_a_start_the_task_refuses(tmp_path):
  model = tmp_path / "m.npz"
  run("solve", "--output", str(model), *_COARSE, "--quiet")
  result = run("rollout", str(model), "--x0", "0,0,7,0", check=False)
  _one_line_error(result, "--x0", "2 pi")


def test_damaged_model_file_through_the_command_line(tmp_path):
  bad = tmp_path / "bad.npz"
  bad.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
  _one_line_error(run("rollout", str(bad), check=False), "bad.npz", "PNG")


@pytest.mark.parametrize("value", ["invalid", "EGL2"])
def test_unknown_mujoco_gl_is_one_line(value, tmp_path, monkeypatch):
  monkeypatch.setenv("MUJOCO_GL", value)
  for args in (["specs"], ["reproduce", "--out", str(tmp_path / "out")]):
    _one_line_error(run(*args, check=False), "MUJOCO_GL", value)
  assert not (tmp_path / "out").exists()


def test_user_backend_that_cannot_render_fails_before_any_work(tmp_path, monkeypatch):
  # glfw needs a display; none is set here. The run must stop before building anything.
  monkeypatch.setenv("MUJOCO_GL", "glfw")
  monkeypatch.delenv("DISPLAY", raising=False)
  monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
  out = tmp_path / "out"
  result = run("reproduce", "--out", str(out), *_COARSE, check=False)
  _one_line_error(result, "MUJOCO_GL=glfw", "OpenGL context")
  assert not out.exists() and not list(tmp_path.iterdir())
  # Without rendering, the backend is not used at all, so the run goes ahead.
  assert run("specs", check=False).returncode == 0


def test_mujoco_gl_osmesa_is_used_or_refused_in_one_line(tmp_path, monkeypatch):
  monkeypatch.setenv("MUJOCO_GL", "osmesa")
  result = run(
    "rollout", "none.npz", "--video", str(tmp_path / "v.mp4"), check=False
  )  # Fails at the model file if OSMesa works, at the backend if not: one line either way.
  works, _ = gl_backend.works("osmesa")
  _one_line_error(result, "none.npz" if works else "MUJOCO_GL=osmesa")


def test_unwritable_kernel_cache_falls_back_then_errors(tmp_path, monkeypatch):
  blocker = tmp_path / "a_file"
  blocker.write_text("")
  monkeypatch.setenv("FQI_MUJOCO_CACHE", str(blocker / "cache"))
  # The temporary folder is the fallback: the kernels are written and found there.
  path = sweeps._write_once("probe.py", "x = 1\n")
  assert path.parent != blocker / "cache" and path.read_text() == "x = 1\n"
  monkeypatch.setattr(sweeps.tempfile, "gettempdir", lambda: str(blocker / "tmp"))
  with pytest.raises(ValidationError, match="FQI_MUJOCO_CACHE"):
    sweeps._write_once("probe.py", "x = 1\n")


def test_a_bug_keeps_its_traceback_and_a_user_error_does_not(monkeypatch, capsys):
  monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "egl"))  # Restored after.
  previous = signal.getsignal(signal.SIGTERM)

  def bug(args, reporter):
    raise ValueError("an internal ValueError, not a ValidationError")

  def mistake(args, reporter):
    raise ValidationError("--foo must be positive, got -1")

  try:
    monkeypatch.setattr(commands, "specs", bug)
    with pytest.raises(ValueError, match="internal"):
      cli.main(["specs"])
    monkeypatch.setattr(commands, "specs", mistake)
    assert cli.main(["specs"]) == 2
    assert capsys.readouterr().err.strip() == (
      "fqi-mujoco specs: error: --foo must be positive, got -1"
    )
  finally:
    signal.signal(signal.SIGTERM, previous)


def test_version_flag_is_the_package_metadata():
  import importlib.metadata

  result = run("--version")
  assert result.stdout.strip() == f"fqi-mujoco {importlib.metadata.version('fqi-mujoco')}"


def test_gl_error_through_the_command_line_when_nothing_renders(tmp_path, monkeypatch):
  # A rendering command with a backend that cannot make a context, set by the user.
  require_gl()
  monkeypatch.setenv("MUJOCO_GL", "osmesa")
  works, _ = gl_backend.works("osmesa")
  if works:  # OSMesa is installed here: then the video must actually be written.
    out = tmp_path / "out"
    run(
      "reproduce",
      "--out",
      str(out),
      *_COARSE,
      "--seconds",
      "0.5",
      "--width",
      "32",
      "--height",
      "32",
      "--fps",
      "10",
      "--quiet",
    )
    assert (out / "trajectory.mp4").is_file()
  else:
    result = run("reproduce", "--out", str(tmp_path / "out"), *_COARSE, check=False)
    _one_line_error(result, "MUJOCO_GL=osmesa", "unset MUJOCO_GL")
    assert not pathlib.Path(tmp_path / "out").exists()
