"""A run's manifest and its folder's files: what a results directory lists and holds.

The manifest is one JSON file of the run (results.json, or a command's own) whose `files`
maps each key to a file's relative `path` and `sha256`. `check_listed_files` says where a
folder differs from its manifest; the results directory (`results_dir`) uses the rest to
tell its own earlier runs from a user's files and from another command's run.
"""

import hashlib
import json
import os
import pathlib

__all__ = ["RESULTS_JSON", "check_listed_files", "sha256"]

RESULTS_JSON = "results.json"


def sha256(path: str | os.PathLike[str]) -> str:
  """The hex SHA-256 of a file's bytes."""
  h = hashlib.sha256()
  with open(path, "rb") as f:
    for block in iter(lambda: f.read(1 << 20), b""):
      h.update(block)
  return h.hexdigest()


def relative_files(directory: pathlib.Path) -> list[str]:
  """Every file below directory, as paths relative to it (with / between folders)."""
  return sorted(
    path.relative_to(directory).as_posix() for path in directory.rglob("*") if not path.is_dir()
  )


def check_listed_files(
  directory: str | os.PathLike[str], *, manifest: str = RESULTS_JSON
) -> list[str]:
  """Problems of a results directory: listed files missing or changed, unlisted files.

  Returns:
    One line per problem; empty when the manifest's `files` is exactly what is there.
  """
  directory = pathlib.Path(directory)
  payload = json.loads((directory / manifest).read_text())
  listed = {entry["path"]: entry["sha256"] for entry in payload["files"].values()}
  problems = []
  for name, digest in listed.items():
    if not (directory / name).is_file():
      problems.append(f"{name} is listed but missing")
    elif sha256(directory / name) != digest:
      problems.append(f"{name} does not match its listed SHA-256")
  for name in relative_files(directory):
    if name != manifest and name not in listed:
      problems.append(f"{name} is not listed in {manifest}")
  return problems


def listed(directory: pathlib.Path, manifest: str) -> dict[str, str] | None:
  """The manifest's files (path -> sha256), or None where there is no readable manifest."""
  try:
    payload = json.loads((directory / manifest).read_text())
    return {entry["path"]: entry["sha256"] for entry in payload["files"].values()}
  except (OSError, ValueError, KeyError, TypeError, AttributeError):
    return None


def other_run(directory: pathlib.Path, present: list[str]) -> str | None:
  """The manifest of another command's complete run that `directory` holds (one of its
  top-level .json files listing every other file there), or None."""
  for name in present:
    if "/" in name or not name.endswith(".json"):
      continue
    files = listed(directory, name)
    if files and set(present) <= set(files) | {name}:
      return name
  return None


def snapshot(folder: pathlib.Path) -> dict[str, tuple[int, int]]:
  """Every file below folder: relative path -> (size, modification time in ns)."""
  out = {}
  for path in folder.rglob("*"):
    if path.is_file():
      info = path.stat()
      out[path.relative_to(folder).as_posix()] = (info.st_size, info.st_mtime_ns)
  return out
