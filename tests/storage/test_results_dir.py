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


@pytest.mark.parametrize("exchange", ["renameat2", "two renames (the fallback)"])
def test_a_new_run_replaces_the_old_one_whole(tmp_path, monkeypatch, exchange):
  if exchange != "renameat2":
    monkeypatch.setattr(results_dir, "_exchange", lambda a, b: False)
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


@pytest.mark.slow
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
    # Ctrl-C as from a terminal: a test run started in the background (a shell's `&`)
    # ignores SIGINT, and Python keeps an inherited SIG_IGN instead of raising
    # KeyboardInterrupt, so the child would finish its run.
    preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
  )


@pytest.mark.slow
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
        .endswith(
          "holds a complete run, never a mix of two (its results.json lists every file "
          "with its SHA-256)"
        )
      )
      assert "Traceback" not in stderr
  # The next run removes what a killed run left (its staging folder and lock).
  run("reproduce", "--no-video", "--quiet", "--out", str(out), *_COARSE)
  assert check_listed_files(out) == [] and _hidden(tmp_path) == []


def test_interrupted_first_run_leaves_no_folder(tmp_path):
  out = tmp_path / "new" / "out"
  process = _start(out)
  # Interrupt once the run is under way (its staging folder exists), long before its end.
  deadline = time.monotonic() + 60
  while not list((tmp_path / "new").glob(".out.staging-*")) and time.monotonic() < deadline:
    time.sleep(0.01)
  staged = time.monotonic() < deadline
  with open(f"/proc/{process.pid}/status") as f:  # What the child does with SIGINT.
    masks = {k: v for k, v in (line.split(":", 1) for line in f) if k in ("SigBlk", "SigIgn")}
  process.send_signal(signal.SIGINT)
  _, stderr = process.communicate(timeout=120)
  assert process.returncode == 130, (staged, masks, stderr[-2000:])
  assert os.listdir(tmp_path) == []


# The fallback swap (no renameat2), forced, with a SIGKILL at the n-th rename of the swap.
_KILLED_SWAP = """
import os, signal, sys
from fqi_mujoco.storage import results_dir
results_dir._exchange = lambda a, b: False
kill_at, calls, rename = int(sys.argv[2]), [0], os.rename
def renamed(a, b):
  calls[0] += 1
  if calls[0] == kill_at:
    os.kill(os.getpid(), signal.SIGKILL)
  rename(a, b)
with results_dir.ResultsDirectory(sys.argv[1]) as results:
  path = results.path("a.txt")
  path.write_text("second a.txt")
  results.add("a.txt", path)
  os.rename = renamed
  results.commit({"marker": "second"})
"""


@pytest.mark.parametrize("kill_at, expected", [(1, "first"), (2, "first"), (3, "second")])
def test_fallback_swap_killed_between_its_renames_loses_no_run(tmp_path, kill_at, expected):
  # 1: before the old run moves aside; 2: between the two renames, when the directory is
  # briefly missing; 3: killed never (only two renames), the new run lands.
  out = tmp_path / "out"
  _fake_run(out, ["a.txt", "b.txt"], "first")
  result = subprocess.run(
    [sys.executable, "-c", _KILLED_SWAP, str(out), str(kill_at)], capture_output=True
  )
  assert result.returncode == (-signal.SIGKILL if kill_at < 3 else 0), result.stderr
  if kill_at == 2:
    assert not out.exists() and (tmp_path / ".out.previous").is_dir()
  with ResultsDirectory(out):  # The next run puts the previous one back first.
    pass
  payload = json.loads((out / "results.json").read_text())
  assert payload["marker"] == expected and check_listed_files(out) == []
  assert _hidden(tmp_path) == []


def test_resumable_run_keeps_its_partial_stage_and_prunes_stale_files(tmp_path):
  out = tmp_path / "out"
  with ResultsDirectory(out, manifest="grid.json", resumable=True) as results:
    for name in ("cells/a.json", "cells/b.json"):
      results.path(name).write_text(name)
      results.add(name, results.path(name))
    results.commit({})
  with (
    pytest.raises(RuntimeError),
    ResultsDirectory(out, manifest="grid.json", resumable=True) as r,
  ):
    assert (r.root / "cells" / "a.json").read_text() == "cells/a.json"  # Seeded from out.
    r.path("videos/.x.partial.mp4").write_text("half")
    raise RuntimeError("killed")
  assert _hidden(tmp_path) == [".out.partial"]  # Kept, for the next run to resume.
  with ResultsDirectory(out, manifest="grid.json", resumable=True) as results:
    assert (results.root / "videos" / ".x.partial.mp4").exists()  # Resumed.
    results.add("cells/b.json", results.path("cells/b.json"))
    results.commit({})
  assert check_listed_files(out, manifest="grid.json") == []
  assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == [
    "cells",
    "cells/b.json",
    "grid.json",
  ]  # a.json and the half-written video are gone: not listed.
  assert _hidden(tmp_path) == []


def test_out_under_a_regular_file_is_refused_in_one_line(tmp_path):
  (tmp_path / "file").write_text("x")
  with pytest.raises(ValidationError, match="is under .* not a directory"):
    ResultsDirectory(tmp_path / "file" / "out")
  with pytest.raises(ValidationError, match="exists and is not a directory"):
    ResultsDirectory(tmp_path / "file")


def test_a_directory_that_cannot_be_renamed_is_refused_before_any_work(tmp_path, monkeypatch):
  out = tmp_path / "out"
  _fake_run(out, ["a.txt"], "first")

  def refuse(a, b):
    raise OSError(16, "Device or resource busy")

  monkeypatch.setattr(os, "rename", refuse)
  refused = pytest.raises(ValidationError, match="cannot be renamed, so a run could not replace")
  with refused, ResultsDirectory(out):
    pytest.fail("the run must not start")
  monkeypatch.undo()
  assert json.loads((out / "results.json").read_text())["marker"] == "first"
  assert _hidden(tmp_path) == []


@pytest.mark.parametrize("resumable", [False, True], ids=["fresh", "resumable"])
def test_a_ctrl_c_just_after_the_staging_folder_is_made_leaves_no_folder(
  tmp_path, monkeypatch, resumable
):
  # The window a Ctrl-C can land in: the folder exists, the statement after it has not run.
  made = os.mkdir

  def mkdir_then_interrupt(path, *args, **kwargs):
    made(path, *args, **kwargs)
    if ".staging-" in os.fspath(path):
      raise KeyboardInterrupt

  monkeypatch.setattr(os, "mkdir", mkdir_then_interrupt)
  with (
    pytest.raises(KeyboardInterrupt),
    ResultsDirectory(tmp_path / "new" / "out", resumable=resumable),
  ):
    pass
  assert os.listdir(tmp_path) == []
