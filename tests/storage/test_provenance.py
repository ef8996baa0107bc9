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
