"""A results directory holds one run, whole: interrupted, concurrent and repeated runs."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from fqi_mujoco.errors import ValidationError
from fqi_mujoco.storage import results_dir
from fqi_mujoco.storage.results_dir import ResultsDirectory, check_listed_files
from support.cli import run

_COARSE = ["--angle-cores=-180,-90,0,5,90", "--velocity-cores=-360,0,360", "--seconds", "1"]


def _fake_run(out, names, marker):
  """A complete earlier run written through the same API, with the files `names`."""
  with ResultsDirectory(out) as results:
    for name in names:
      path = results.path(name)
      path.write_text(f"{marker} {name}")
      results.add(name, path)
    results.commit({"marker": marker})


def _hidden(folder):
  return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_commit_lists_every_file_with_its_hash(tmp_path):
  out = tmp_path / "out"
  _fake_run(out, ["a.txt", "b.txt"], "first")
  assert check_listed_files(out) == []
  payload = json.loads((out / "results.json").read_text())
  assert payload["files"]["a.txt"] == {
    "path": "a.txt",
    "sha256": results_dir.sha256(out / "a.txt"),
  }
  (out / "a.txt").write_text("changed")
  assert check_listed_files(out) == ["a.txt does not match its listed SHA-256"]
  assert _hidden(tmp_path) == []


def test_a_new_run_replaces_the_old_one_whole(tmp_path):
  out = tmp_path / "out"
  _fake_run(out, ["a.txt", "trajectory.mp4"], "first")
  _fake_run(out, ["a.txt"], "second")
  assert sorted(p.name for p in out.iterdir()) == ["a.txt", "results.json"]
  assert (out / "a.txt").read_text() == "second a.txt"
  assert check_listed_files(out) == [] and _hidden(tmp_path) == []


def test_an_exception_keeps_the_old_run_and_creates_nothing(tmp_path):
  out = tmp_path / "out"
  _fake_run(out, ["a.txt"], "first")
  with pytest.raises(RuntimeError), ResultsDirectory(out) as results:
    results.path("a.txt").write_text("half")
    raise RuntimeError("failed mid-way")
  assert (out / "a.txt").read_text() == "first a.txt" and _hidden(tmp_path) == []
  deep = tmp_path / "new" / "deeper" / "out"
  with pytest.raises(RuntimeError), ResultsDirectory(deep):
    raise RuntimeError("failed mid-way")
  assert not (tmp_path / "new").exists()  # No empty folders left behind.


def test_files_not_added_cannot_be_committed(tmp_path):
  with pytest.raises(RuntimeError, match="not added"), ResultsDirectory(tmp_path / "o") as r:
    r.path("stray.txt").write_text("x")
    r.commit({})


def test_a_directory_with_foreign_files_is_refused(tmp_path):
  out = tmp_path / "out"
  out.mkdir()
  (out / "notes.txt").write_text("mine")
  with pytest.raises(ValidationError, match="notes.txt"):
    ResultsDirectory(out)
  result = run("reproduce", "--no-video", "--out", str(out), *_COARSE, check=False)
  assert result.returncode == 2 and "notes.txt" in result.stderr
  assert (out / "notes.txt").read_text() == "mine"


def test_a_concurrent_run_is_refused(tmp_path):
  out = tmp_path / "out"
  with ResultsDirectory(out):
    result = run("reproduce", "--no-video", "--out", str(out), *_COARSE, check=False)
  assert result.returncode == 2
  assert "another fqi-mujoco run is writing" in result.stderr
  assert len(result.stderr.strip().splitlines()) == 1


def test_no_video_rerun_drops_the_old_video(tmp_path):
  out = tmp_path / "out"
  _fake_run(out, ["trajectory.mp4", "figure3_trajectory.png"], "earlier")
  run("reproduce", "--no-video", "--quiet", "--out", str(out), *_COARSE)
  assert not (out / "trajectory.mp4").exists()
  assert check_listed_files(out) == [] and _hidden(tmp_path) == []
  listed = json.loads((out / "results.json").read_text())["files"]
  assert set(listed) == {"figure3", "figure4", "theta_parallel", "theta_serial"}


def _start(out):
  return subprocess.Popen(
    [
      sys.executable,
      "-m",
      "fqi_mujoco",
      "reproduce",
      "--no-video",
      "--quiet",
      "--out",
      str(out),
      *_COARSE,
    ],
    stdout=subprocess.PIPE,
    stderr=subprocess.PIPE,
    text=True,
  )


@pytest.mark.parametrize(
  "signum, delays",
  [
    (signal.SIGKILL, (0.4, 0.9, 1.4, 1.9, 2.4, 3.0)),
    (signal.SIGTERM, (0.9, 1.6, 2.3)),
    (signal.SIGINT, (0.9, 1.6, 2.3)),
  ],
)
def test_interrupted_at_any_moment_leaves_a_whole_run(tmp_path, signum, delays):
  out = tmp_path / "out"
  _fake_run(out, ["theta_serial.npz", "trajectory.mp4"], "earlier")
  for delay in delays:
    process = _start(out)
    time.sleep(delay)
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=120)
    # Either the earlier run or a new one, never a mix, every listed file matching.
    assert check_listed_files(out) == [], (delay, stderr)
    payload = json.loads((out / "results.json").read_text())
    assert payload.get("marker") == "earlier" or "n_sets" in payload
    if signum != signal.SIGKILL and process.returncode == 130:
      assert (
        stderr.strip()
        .splitlines()[-1]
        .endswith("never a mix of the two (its results.json lists every file with its SHA-256)")
      )
      assert "Traceback" not in stderr
  # The next run removes what a killed run left (its staging folder and lock).
  run("reproduce", "--no-video", "--quiet", "--out", str(out), *_COARSE)
  assert check_listed_files(out) == [] and _hidden(tmp_path) == []


def test_interrupted_first_run_leaves_no_folder(tmp_path):
  out = tmp_path / "new" / "out"
  process = _start(out)
  time.sleep(1.0)
  process.send_signal(signal.SIGINT)
  process.communicate(timeout=120)
  if process.returncode == 130:  # Interrupted before the end: nothing is left.
    assert not (tmp_path / "new").exists()
  else:  # It had finished: a whole run.
    assert check_listed_files(out) == []
  assert os.listdir(tmp_path) in ([], ["new"])
