"""The command line end to end on a coarse partition: files, contract, errors."""

import json
import os

import numpy as np
from PIL import Image
import pytest

from fqi_mujoco.rendering import gl_backend
from fqi_mujoco.rendering.figures import DPI, FIGURE3_SIZE, FIGURE4_SIZE
from fqi_mujoco.storage import saved_model
from support.cli import decode_mp4, require_gl, run

_COARSE = ["--angle-cores=-180,-90,-30,-5,0,5,30,90", "--velocity-cores=-360,-30,0,30,360"]
_SECONDS, _FPS, _WIDTH, _HEIGHT = 2.0, 10.0, 160, 120


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
  require_gl()
  out = tmp_path_factory.mktemp("reproduce")
  result = run(
    "reproduce",
    "--out",
    str(out),
    "--seconds",
    str(_SECONDS),
    "--fps",
    str(_FPS),
    "--width",
    str(_WIDTH),
    "--height",
    str(_HEIGHT),
    *_COARSE,
  )
  return out, result


@pytest.mark.slow
def test_reproduce_writes_the_contract(reproduced):
  out, result = reproduced
  assert "sets x actions" in result.stdout and "1600 x 9" in result.stdout
  results = json.loads((out / "results.json").read_text())
  for key in (
    "n_sets",
    "n_actions",
    "gamma",
    "eps",
    "build_seconds",
    "parallel",
    "serial",
    "closed_loop",
  ):
    assert key in results
  assert results["n_sets"] == 8 * 8 * 5 * 5 and results["n_actions"] == 9
  made = results["run"]  # How it was made, as the documentation renders it.
  assert made["command"].startswith("fqi-mujoco reproduce --out ")
  assert made["started_utc"] <= made["finished_utc"] and made["wall_s"] > 0
  assert made["cores"] >= 1 and made["cpu"] and results["versions"]["mujoco"]
  assert results["gamma"] == 0.98 and results["eps"] == 1e-7 and results["build_seconds"] > 0
  for name in ("parallel", "serial"):
    r = results[name]
    assert r["converged"] and r["iterations"] == len(r["delta"]) == len(r["distance_to_optimum"])
    assert r["delta"][-1] <= results["eps"] and r["solve_seconds"] > 0
    assert np.all(np.diff(r["distance_to_optimum"]) <= 1e-9)  # A contraction: monotone.
  assert results["theta_star_residual"] <= 1e-9
  for name in ("parallel", "serial"):
    d = np.array(results[name]["distance_to_optimum"])
    assert d.min() > 0  # theta* is the fixed point itself, not either solver's last iterate.
    first = results[name]["iterations_to_tolerance"]
    assert d[first - 1] <= 1e-5 and (first == 1 or d[first - 2] > 1e-5)
  assert results["serial"]["iterations"] <= results["parallel"]["iterations"]
  loop = results["closed_loop"]
  assert loop["x0"] == [-np.pi, -np.pi, 0.0, 0.0]
  assert set(loop) >= {"time_to_goal_s", "stays_in_goal", "discounted_return"}
  assert -1 / (1 - 0.98) <= loop["discounted_return"] <= 0
  assert not list(out.glob(".*"))  # No temporary files left behind.


@pytest.mark.slow
def test_reproduce_npz_files_load_into_policies(reproduced):
  out, _ = reproduced
  for name in ("parallel", "serial"):
    saved = saved_model.load(out / f"theta_{name}.npz")
    assert saved.theta.shape == (1600, 9) and saved.algorithm == name
    action = saved.policy()(np.array([-np.pi, -np.pi, 0.0, 0.0]))
    assert action.shape == (2,) and np.all(np.abs(action) <= [1.5, 1.0])


@pytest.mark.slow
def test_reproduce_figures_are_pngs_of_the_expected_size(reproduced):
  out, _ = reproduced
  for name, size in (
    ("figure3_trajectory.png", FIGURE3_SIZE),
    ("figure4_convergence.png", FIGURE4_SIZE),
  ):
    with Image.open(out / name) as image:
      assert image.format == "PNG"
      assert image.size == (int(size[0] * DPI), int(size[1] * DPI))


@pytest.mark.slow
def test_reproduce_video_decodes(reproduced):
  out, _ = reproduced
  video, fps = decode_mp4(out / "trajectory.mp4")
  assert video.shape == (int(_SECONDS * _FPS) + 1, _HEIGHT, _WIDTH, 3)
  assert fps == pytest.approx(_FPS)
  assert video.std() > 5  # Not a blank image: the arm, the floor and the text are there.
  assert not np.array_equal(video[0], video[-1])  # The arm moved.


@pytest.mark.slow
def test_rollout_and_solve_and_specs(reproduced, tmp_path):
  out, _ = reproduced
  trajectory = tmp_path / "rollout.json"
  run(
    "rollout",
    str(out / "theta_serial.npz"),
    "--x0",
    "0.5,-0.5,0,0",
    "--seconds",
    "1",
    "--json",
    str(trajectory),
    "--video",
    str(tmp_path / "r.gif"),
    "--width",
    "64",
    "--height",
    "48",
    "--fps",
    "10",
  )
  data = json.loads(trajectory.read_text())
  assert len(data["times"]) == 21 and np.array(data["states"]).shape == (21, 4)
  with Image.open(tmp_path / "r.gif") as gif:
    assert gif.n_frames == 11 and gif.size == (64, 48)
  # The same rollout as WebM (VP9, what the site's gallery shows): the same frames' count.
  webm = ["--video", str(tmp_path / "r.webm"), "--width", "64", "--height", "48", "--fps", "10"]
  run("rollout", str(out / "theta_serial.npz"), "--x0", "0.5,-0.5,0,0", "--seconds", "1", *webm)
  frames, fps = decode_mp4(tmp_path / "r.webm")
  assert frames.shape == (11, 48, 64, 3) and fps == pytest.approx(10)
  solved = tmp_path / "solved.npz"
  result = run("solve", "--out", str(solved), "--algorithm", "parallel", *_COARSE, "--quiet")
  assert "parallel" in result.stdout
  assert saved_model.load(solved).algorithm == "parallel"
  assert "control timestep" in run("specs").stdout


def test_no_gl_backend_is_a_clear_error(monkeypatch):
  monkeypatch.delenv("MUJOCO_GL", raising=False)
  monkeypatch.setattr(gl_backend, "_works", lambda backend: (False, f"{backend} missing"))
  with pytest.raises(gl_backend.NoGLBackendError, match="--no-video"):
    gl_backend.select(rendering=True)


def test_egl_failure_falls_back_to_osmesa_and_says_so(monkeypatch):
  monkeypatch.delenv("MUJOCO_GL", raising=False)
  monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
  monkeypatch.setattr(gl_backend, "_works", lambda backend: (backend == "osmesa", "no EGL"))
  notes = []
  assert gl_backend.select(rendering=True, log=notes.append) == "osmesa"
  assert os.environ["MUJOCO_GL"] == "osmesa" and "OSMesa" in notes[0]
