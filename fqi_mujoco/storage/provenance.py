"""What a result was computed with: package versions and the machine."""

import importlib.metadata
import os
import platform

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

_PACKAGES = ("fqi-mujoco", "mujoco", "dm-control", "numpy", "numba", "scipy")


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
