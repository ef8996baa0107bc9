"""A results file's record of its making: versions, command, dates, machine, commit."""

import datetime
import json
import os
import subprocess
import sys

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


def _kernels_in_child(env):
  script = (
    "import json; from fqi_mujoco.storage import provenance as p; print(json.dumps(p.kernels()))"
  )
  clean = {k: v for k, v in os.environ.items() if not k.startswith(("OPENBLAS_", "NPY_"))}
  out = subprocess.run(
    [sys.executable, "-c", script], env={**clean, **env}, capture_output=True, text=True, check=True
  )
  return json.loads(out.stdout)


def test_the_kernels_are_what_numpy_and_openblas_choose_in_the_process():
  here = _kernels_in_child({})
  from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

  enabled = [t for t in __cpu_dispatch__ if __cpu_features__.get(t)]
  assert here["numpy_dispatch"] == " ".join(enabled) and here["openblas_env"] == ""
  assert "SSE2" in here["cpu_features"].split()  # Every x86-64 CPU's.
  assert provenance.code().items() >= provenance.kernels().items()
  # OpenBLAS told which core to use: other kernels, another key.
  forced = _kernels_in_child({"OPENBLAS_CORETYPE": "Haswell"})
  assert forced["openblas_env"] == "OPENBLAS_CORETYPE=Haswell"
  if enabled:  # Without numpy's best dispatch target here, as on an older CPU.
    older = _kernels_in_child({"NPY_DISABLE_CPU_FEATURES": enabled[-1]})
    assert older["numpy_dispatch"] == " ".join(enabled[:-1])
