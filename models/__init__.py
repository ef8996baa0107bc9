"""MJCF models shipped with fqi-mujoco, installed as package data."""

import importlib.resources
import pathlib

__all__ = ["path", "read", "names"]


def names() -> tuple[str, ...]:
  """Returns the file names of the shipped models, sorted."""
  root = importlib.resources.files(__name__)
  return tuple(sorted(p.name for p in root.iterdir() if p.name.endswith(".xml")))


def path(name: str) -> pathlib.Path:
  """Returns the path of a shipped model file.

  Raises:
    ValueError: no shipped model has that name.
  """
  if name not in names():
    raise ValueError(f"model name must be one of {names()}, got {name!r}")
  return pathlib.Path(str(importlib.resources.files(__name__) / name))


def read(name: str) -> str:
  """Returns the MJCF text of a shipped model."""
  return path(name).read_text()
