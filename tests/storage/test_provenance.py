"""A results file's record of its making: versions, command, dates, machine, commit."""

import datetime
import subprocess

import mujoco

from fqi_mujoco.storage import provenance


def test_a_record_from_python_has_no_command_and_true_dates_and_versions():
  before = datetime.datetime.now(datetime.timezone.utc)
  record = provenance.record()
  run, versions = record["run"], record["versions"]
  assert run["command"] is None  # pytest, not the command line.
  started = datetime.datetime.fromisoformat(run["started_utc"])
  finished = datetime.datetime.fromisoformat(run["finished_utc"])
  assert started <= finished and finished >= before.replace(microsecond=0)
  assert run["wall_s"] >= 0 and run["cores"] >= 1
  assert versions["mujoco"] == mujoco.__version__


def test_the_commit_is_the_checkouts_where_the_code_is_one():
  root = provenance.own_folders()[0].parent
  commit = provenance.record()["run"]["commit"]
  if not (root / ".git").exists():
    assert commit is None  # An installed release has no commit to name.
    return
  head = subprocess.run(
    ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
  ).stdout.strip()
  assert commit.removesuffix("+dirty") == head[:12]


def test_the_record_names_the_commit_read_at_the_start_not_the_one_at_the_end(monkeypatch):
  # A checkout that moves on during a run: the record must name the code the run loaded.
  monkeypatch.setattr(provenance, "_AT_START", {})
  monkeypatch.setattr(provenance, "_READER", [])
  monkeypatch.setattr(provenance, "_commit", lambda: "aaaaaaaaaaaa")
  provenance.read_commit_at_start()
  monkeypatch.setattr(provenance, "_commit", lambda: "bbbbbbbbbbbb+dirty")
  provenance.read_commit_at_start()  # A second call reads nothing again.
  assert provenance.record()["run"]["commit"] == "aaaaaaaaaaaa"


def test_without_a_start_the_record_reads_the_commit_when_it_is_made(monkeypatch):
  monkeypatch.setattr(provenance, "_READER", [])
  monkeypatch.setattr(provenance, "_commit", lambda: "cccccccccccc")
  assert provenance.record()["run"]["commit"] == "cccccccccccc"
