"""Every bad input ends in one line on stderr, exit status 2, no traceback; bugs keep theirs."""

import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

from fqi_mujoco.cli import specs as specs_command
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.rendering import gl_backend
from support.cli import main_in_process, one_line_error, require_gl, run, run_here

_COARSE = ["--angle-cores=-180,-90,0,5,90", "--velocity-cores=-360,0,360"]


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
    (["reproduce", "--eps", "-1"], ["--eps"]),
    (["reproduce", "--gamma", "1.0"], ["--gamma"]),
    (["reproduce", "--max-iterations", "0"], ["--max-iterations"]),
    (["reproduce", "--angle-cores", "a,b"], ["--angle-cores"]),
    (["reproduce", "--seconds", "0.07", "--no-video"], ["--seconds"]),
    (["reproduce", "--fps", "33"], ["fps"]),
    (["reproduce", "--camera", "side"], ["camera"]),
    (["reproduce", "--width", "4000"], ["width"]),
    (["rollout", "none.npz"], ["none.npz"]),
    (["benchmark", "--out", "b", "--episodes", "abc"], ["--episodes", "must be one integer"]),
    (["benchmark", "--out", ""], ["--out", "must name a directory, got ''"]),
    (["benchmark", "--out", "b", "--near-goal", "x"], ["--near-goal", "comma-separated numbers"]),
    (
      ["benchmark", "--out", "b", "--near-goal", "0.1", "--problems", "point_mass/easy"],
      ["--near-goal", "point_mass/easy", "no goal with an angle"],
    ),
    (["benchmark", "--out", "b", "--near-goal", "4"], ["--near-goal", "<= 3.14159", "4"]),
    (["robustness", "--out", "r", "--steps", "0"], ["--steps", "an odd integer >= 3"]),
  ],
)
def test_bad_values_are_one_line(args, needles, tmp_path, monkeypatch, capsys):
  if "--out" not in args and args[0] == "reproduce":
    args = [*args, "--out", str(tmp_path / "out")]
  one_line_error(run_here(monkeypatch, capsys, *args), *needles)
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
  line = one_line_error(result, "400,000,000 sets", "GiB")
  assert "available" in line
  assert not (tmp_path / "out").exists()


def test_solve_output_that_is_a_directory(tmp_path):
  (tmp_path / "d.npz").mkdir()
  result = run("solve", "--out", str(tmp_path / "d.npz"), *_COARSE, check=False)
  one_line_error(result, "--out", "directory")


@pytest.mark.slow
def test_rollout_refuses_a_start_the_task_refuses(tmp_path):
  model = tmp_path / "m.npz"
  run("solve", "--out", str(model), *_COARSE, "--quiet")
  result = run("rollout", str(model), "--x0", "0,0,7,0", check=False)
  one_line_error(result, "--x0", "2 pi")


def test_damaged_model_file_through_the_command_line(tmp_path):
  bad = tmp_path / "bad.npz"
  bad.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
  one_line_error(run("rollout", str(bad), check=False), "bad.npz", "PNG")


@pytest.mark.parametrize("value", ["invalid", "EGL2"])
def test_unknown_mujoco_gl_is_one_line(value, tmp_path, monkeypatch):
  monkeypatch.setenv("MUJOCO_GL", value)
  for args in (["specs"], ["reproduce", "--out", str(tmp_path / "out")]):
    one_line_error(run(*args, check=False), "MUJOCO_GL", value)
  assert not (tmp_path / "out").exists()


def test_user_backend_that_cannot_render_fails_before_any_work(tmp_path, monkeypatch):
  # glfw needs a display; none is set here. The run must stop before building anything.
  monkeypatch.setenv("MUJOCO_GL", "glfw")
  monkeypatch.delenv("DISPLAY", raising=False)
  monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
  out = tmp_path / "out"
  result = run("reproduce", "--out", str(out), *_COARSE, check=False)
  one_line_error(result, "MUJOCO_GL=glfw", "OpenGL context")
  assert not out.exists() and not list(tmp_path.iterdir())
  # Without rendering, the backend is not used at all, so the run goes ahead.
  assert run("specs", check=False).returncode == 0


def test_mujoco_gl_osmesa_is_used_or_refused_in_one_line(tmp_path, monkeypatch):
  monkeypatch.setenv("MUJOCO_GL", "osmesa")
  result = run(
    "rollout", "none.npz", "--video", str(tmp_path / "v.mp4"), check=False
  )  # Fails at the model file if OSMesa works, at the backend if not: one line either way.
  works, _ = gl_backend.works("osmesa")
  one_line_error(result, "none.npz" if works else "MUJOCO_GL=osmesa")


@pytest.mark.slow
def test_unwritable_kernel_cache_falls_back_then_errors(tmp_path):
  # Through the command line, in a child process whose temporary folder is tmp_path's own,
  # so nothing is left in the machine's /tmp.
  blocker = tmp_path / "a_file"
  blocker.write_text("")
  temporary = tmp_path / "tmp"
  temporary.mkdir()
  env = {**os.environ, "FQI_MUJOCO_CACHE": str(blocker / "cache"), "TMPDIR": str(temporary)}
  solve = [
    sys.executable, "-m", "fqi_mujoco", "solve", "--domain", "pendulum", "--task", "swingup",
    "--sizes", "5,5", "--velocity-bounds", "200", "--quiet", "--out",
  ]  # fmt: skip
  fell_back = subprocess.run([*solve, str(tmp_path / "a.npz")], env=env, capture_output=True)
  assert fell_back.returncode == 0, fell_back.stderr
  assert list((temporary / "fqi_mujoco").glob("sweeps_m3_*.py"))  # The fallback folder.
  shutil.rmtree(temporary / "fqi_mujoco")
  (temporary / "fqi_mujoco").write_text("")  # The fallback cannot be a folder now either.
  refused = subprocess.run(
    [*solve, str(tmp_path / "b.npz")], env=env, capture_output=True, text=True
  )
  one_line_error(refused, "FQI_MUJOCO_CACHE")
  assert not (tmp_path / "b.npz").exists()


def test_a_bug_keeps_its_traceback_and_a_user_error_does_not(monkeypatch, capsys):
  def bug(args, reporter):
    raise ValueError("an internal ValueError, not a ValidationError")

  def mistake(args, reporter):
    raise ValidationError("--foo must be positive, got -1")

  monkeypatch.setattr(specs_command, "run", bug)
  with pytest.raises(ValueError, match="internal"):
    main_in_process(monkeypatch, ["specs"])
  monkeypatch.setattr(specs_command, "run", mistake)
  assert main_in_process(monkeypatch, ["specs"]) == 2
  assert capsys.readouterr().err.strip() == (
    "fqi-mujoco specs: error: --foo must be positive, got -1"
  )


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
    one_line_error(result, "MUJOCO_GL=osmesa", "unset MUJOCO_GL")
    assert not pathlib.Path(tmp_path / "out").exists()
