"""What a result was computed with: package versions, this project's code, the machine.

`code()` is what every stored cell is keyed on besides its settings (`runner.cells`):
the versions of Python and of the libraries a result depends on, one SHA-256 of this
project's installed code (its .py files and MJCF models), and the CPU kernels numpy and
OpenBLAS choose here (`kernels()`), so that a cell computed by other code, an edited
checkout's or another release's, or on a CPU whose kernels round otherwise, is computed
again, never reused.
`record()` is what a results file says of its making: the versions, the command, its
dates and wall time, the machine and the commit. The command line reads the commit as it
starts (`read_commit_at_start`): a checkout can move on during a run of hours, and the
record must name the code the run loaded, not the one it finished beside.
"""

import datetime
import functools
import hashlib
import importlib.metadata
import importlib.util
import os
import pathlib
import platform
import shlex
import subprocess
import sys
import threading
import time
from typing import Any

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

_PACKAGES = ("fqi-mujoco", "mujoco", "dm-control", "numpy", "numba", "scipy")


def project_version() -> str:
  """This project's version, from its installed metadata (its one home: pyproject.toml)."""
  try:
    return importlib.metadata.version("fqi-mujoco")
  except importlib.metadata.PackageNotFoundError:  # Imported from a tree not installed.
    return "0+unknown"


def versions() -> dict[str, str]:
  """The Python version and the installed versions of the packages a result depends on,
  as installed when this process first asked (a new dict each call)."""
  return dict(_installed_versions())


@functools.cache
def _installed_versions() -> dict[str, str]:
  # Read once a process: each read scans the installed distributions (some 35 ms here), and
  # a run's record asks twice; nothing a run does installs a package into its own Python.
  out = {"python": platform.python_version()}
  for name in _PACKAGES:
    try:
      out[name.replace("-", "_")] = importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
      out[name.replace("-", "_")] = "not installed"
  return out


def machine() -> dict[str, str | int]:
  """The CPU model and the cores this process may use, with `versions()`."""
  cpu = platform.processor()
  try:
    with open("/proc/cpuinfo") as f:
      cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
  except (OSError, StopIteration):
    pass
  return {"cpu": cpu, "cores": len(os.sched_getaffinity(0)), **versions()}


@functools.cache
def own_folders() -> tuple[pathlib.Path, ...]:
  """The folders of this project's installed code: fqi_mujoco, and the tasks/ and models/
  it installs inside (found, not imported)."""
  root = pathlib.Path(__file__).resolve().parents[1]
  folders = [root]
  for name in ("fqi_mujoco.tasks", "fqi_mujoco.models"):
    spec = importlib.util.find_spec(name)
    for location in (spec.submodule_search_locations or []) if spec is not None else []:
      folder = pathlib.Path(location).resolve()
      if not folder.is_relative_to(root):
        folders.append(folder)
  return tuple(folders)


@functools.cache
def own_source() -> str:
  """SHA-256 of every .py and .xml file of this project's installed code, by sorted path."""
  digest = hashlib.sha256()
  for folder in own_folders():
    files = sorted(
      p for p in folder.rglob("*") if p.suffix in (".py", ".xml") and "__pycache__" not in p.parts
    )
    for path in files:
      digest.update(path.relative_to(folder.parent).as_posix().encode() + b"\0")
      digest.update(path.read_bytes())
  return digest.hexdigest()


def kernels() -> dict[str, str]:
  """The CPU kernels this process's numeric libraries choose, which decide a result's last
  bits: numpy's dispatch targets enabled here (its AVX-512 ones, or not), the CPU features
  numpy reads (OpenBLAS picks its kernels from the same CPU), and the `OPENBLAS_*`
  variables, which can force OpenBLAS's core (`OPENBLAS_CORETYPE`), its blocking and its
  threads ("" where none is set).

  A closed loop can carry a last-bit difference a long way: iLQG at a 0.5 s horizon on
  cartpole balance, which does not hold the pole, scores 569.3 on the tuning seeds with
  numpy's AVX-512 kernels here and 589.0 with them disabled (`NPY_DISABLE_CPU_FEATURES`).
  This project's own arithmetic (the numba sweeps) gives the same bits on every x86-64
  CPU, and is not named here.
  """
  # numpy 2's own tables of its dispatch targets and the CPU's features (no typed face).
  tables = importlib.import_module("numpy._core._multiarray_umath")
  features: dict[str, bool] = tables.__cpu_features__
  enabled = sorted(name for name, on in features.items() if on)
  return {
    "numpy_dispatch": " ".join(t for t in tables.__cpu_dispatch__ if features.get(t)),
    "cpu_features": " ".join(enabled),
    "openblas_env": " ".join(
      f"{name}={value}"
      for name, value in sorted(os.environ.items())
      if name.startswith("OPENBLAS_")
    ),
  }


@functools.cache
def _code() -> tuple[tuple[str, str], ...]:
  return (*versions().items(), ("fqi_mujoco_source", own_source()), *kernels().items())


def code() -> dict[str, str]:
  """What computed a result besides its settings: `versions()`, this project's source and
  the CPU's kernels (`kernels()`; read once a process: a cell's check asks at every cell).

  On a Ray cluster the driver checks and stores the cells, so the record names the
  driver's kernels: on a cluster of mixed CPUs a worker may compute with others."""
  return dict(_code())


def _started_epoch() -> float | None:
  """When this process started, seconds since the epoch (Linux's /proc), or None."""
  try:
    fields = pathlib.Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
    uptime = float(pathlib.Path("/proc/uptime").read_text().split()[0])
    ticks = os.sysconf("SC_CLK_TCK")
  except (OSError, ValueError, IndexError):
    return None
  # Field 22 of stat is the start time in clock ticks since boot; after the ")" the
  # fields are numbered from 3.
  return time.time() - uptime + int(fields[19]) / ticks


def _commit() -> str | None:
  """The git commit of this project's source where it runs from a checkout ("+dirty" when
  its code, the package, tasks/ or models/, differs from it), or None (an installed
  release)."""
  root = own_folders()[0].parent
  if not (root / ".git").exists():
    return None
  try:
    head = subprocess.run(
      ["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
      capture_output=True, text=True, timeout=10, check=True,
    ).stdout.strip()  # fmt: skip
    dirty = subprocess.run(
      ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--",
       "fqi_mujoco", "tasks", "models"],
      capture_output=True, text=True, timeout=10, check=True,
    ).stdout.strip()  # fmt: skip
  except (OSError, subprocess.SubprocessError):
    return None
  return head + ("+dirty" if dirty else "")


# The commit read as this process started, once `read_commit_at_start` has been called.
_AT_START: dict[str, str | None] = {}
_READER: list[threading.Thread] = []


def read_commit_at_start() -> None:
  """Reads the commit (and whether the code differs from it) now, on a thread of its own,
  since its two git calls take some 20 ms that a run's start need not wait for; `record`
  names that commit. Called by the command line before a subcommand runs; a second call
  does nothing."""
  if _READER:
    return
  read = _commit  # Bound now: the thread may run after this module's names are rebound.
  reader = threading.Thread(
    target=lambda: _AT_START.setdefault("commit", read()), name="fqi-commit", daemon=True
  )
  _READER.append(reader)
  reader.start()


def _run_commit() -> str | None:
  """The commit read at the start where it was, else the checkout's now (a study run from
  Python, whose start this module does not see)."""
  if not _READER:
    return _commit()
  _READER[0].join()
  return _AT_START.get("commit")


def _command() -> str | None:
  """The command as typed, where this process is the command line, else None."""
  program = pathlib.Path(sys.argv[0]).name if sys.argv else ""
  if program == "fqi-mujoco" or sys.argv[0].endswith(os.path.join("fqi_mujoco", "__main__.py")):
    return shlex.join(["fqi-mujoco", *sys.argv[1:]])
  return None


def record() -> dict[str, Any]:
  """What a results file says of how it was made: `versions` and `run` (the command, when
  it started and finished in UTC, its wall seconds, the CPU and cores, and the commit
  where the code is a checkout). Studies write it beside their results."""
  now = time.time()
  started = _started_epoch()

  def utc(epoch: float) -> str:
    return datetime.datetime.fromtimestamp(epoch, datetime.timezone.utc).isoformat(
      timespec="seconds"
    )

  found = machine()
  run = {
    "command": _command(),
    "started_utc": None if started is None else utc(started),
    "finished_utc": utc(now),
    "wall_s": None if started is None else round(now - started, 1),
    "cpu": found["cpu"],
    "cores": found["cores"],
    "commit": _run_commit(),
  }
  return {"versions": versions(), "run": run}
