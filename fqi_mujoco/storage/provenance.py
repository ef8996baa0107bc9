"""What a result was computed with: package versions, this project's code, the machine.

`code()` is what every stored cell is keyed on besides its settings (`runner.cells`):
the versions of Python and of the libraries a result depends on, and one SHA-256 of this
project's installed code (its .py files and MJCF models), so that a cell computed by other
code, an edited checkout's or another release's, is computed again, never reused.
"""

import functools
import hashlib
import importlib.metadata
import importlib.util
import os
import pathlib
import platform

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

_PACKAGES = ("fqi-mujoco", "mujoco", "dm-control", "numpy", "numba", "scipy")


def project_version() -> str:
  """This project's version, from its installed metadata (its one home: pyproject.toml)."""
  try:
    return importlib.metadata.version("fqi-mujoco")
  except importlib.metadata.PackageNotFoundError:  # Imported from a tree not installed.
    return "0+unknown"


def versions() -> dict[str, str]:
  """The Python version and the installed versions of the packages a result depends on."""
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


@functools.cache
def _code() -> tuple[tuple[str, str], ...]:
  return (*versions().items(), ("fqi_mujoco_source", own_source()))


def code() -> dict[str, str]:
  """What computed a result besides its settings: `versions()` and this project's source
  (read once a process: a cell's check asks for it at every cell)."""
  return dict(_code())
