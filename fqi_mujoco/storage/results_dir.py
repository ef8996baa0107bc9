"""A results directory that holds one run, whole: staged beside it, swapped in at the end.

A run writes every file into a hidden sibling folder, then results.json (which lists each
file with its SHA-256), then swaps the folder into place in one rename. So, whatever
moment a run is interrupted at (SIGINT, SIGTERM, SIGKILL, power loss):
- the directory holds either the previous complete run or the new complete run, and every
  file its results.json lists matches its hash;
- no file of an earlier run survives unless the current results.json lists it.
A lock file beside the directory keeps a second run from writing into it at the same time.
Leftovers of a killed run (its staging folder) are removed by the next run.
"""

import ctypes
import fcntl
import hashlib
import json
import os
import pathlib
import shutil
import signal
from types import TracebackType
from typing import Any

from fqi_mujoco.errors import ValidationError
from fqi_mujoco.storage import json_file

__all__ = ["ResultsDirectory", "sha256", "RESULTS_JSON", "check_listed_files"]

RESULTS_JSON = "results.json"
_RENAME_EXCHANGE = 2  # renameat2 flag: swap two paths atomically (Linux >= 3.15).
_AT_FDCWD = -100


def sha256(path: str | os.PathLike[str]) -> str:
  """The hex SHA-256 of a file's bytes."""
  h = hashlib.sha256()
  with open(path, "rb") as f:
    for block in iter(lambda: f.read(1 << 20), b""):
      h.update(block)
  return h.hexdigest()


def check_listed_files(directory: str | os.PathLike[str]) -> list[str]:
  """Problems of a results directory: listed files missing or changed, unlisted files.

  Returns:
    One line per problem; empty when results.json's `files` is exactly what is there.
  """
  directory = pathlib.Path(directory)
  payload = json.loads((directory / RESULTS_JSON).read_text())
  listed = {entry["path"]: entry["sha256"] for entry in payload["files"].values()}
  problems = []
  for name, digest in listed.items():
    if not (directory / name).is_file():
      problems.append(f"{name} is listed but missing")
    elif sha256(directory / name) != digest:
      problems.append(f"{name} does not match its listed SHA-256")
  for path in directory.iterdir():
    if path.name != RESULTS_JSON and path.name not in listed:
      problems.append(f"{path.name} is not listed in {RESULTS_JSON}")
  return problems


def _exchange(a: pathlib.Path, b: pathlib.Path) -> bool:
  """Swaps two paths in one atomic step; False where the system cannot."""
  try:
    libc = ctypes.CDLL(None, use_errno=True)
    renameat2 = libc.renameat2
  except (OSError, AttributeError):
    return False
  result = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
  return result == 0


class ResultsDirectory:
  """The staging area of one run into `out`; use as a context manager.

  Usage:
    with ResultsDirectory(out, option="--out") as results:
      path = results.path("figure.png")   # write the file there
      results.add("figure", path)
      results.commit(payload)             # writes results.json and swaps it all in
  Leaving the block without commit() (an exception, Ctrl-C) discards the staged files and
  leaves `out` as it was.
  """

  def __init__(self, out: str | os.PathLike[str], *, option: str = "out"):
    text = os.fspath(out)
    if not text.strip():
      raise ValidationError(f"{option} must name a directory, got {text!r}")
    self.out = pathlib.Path(text).absolute()
    self._option = option
    cwd = pathlib.Path.cwd().resolve()
    resolved = self.out.resolve()
    if resolved == cwd or resolved in cwd.parents or resolved == pathlib.Path(resolved.anchor):
      raise ValidationError(
        f"{option} {text!r} is the current directory or one of its "
        f"parents; name a directory of its own, e.g. results/"
      )
    if self.out.exists() and not self.out.is_dir():
      raise ValidationError(f"{option} {text!r} exists and is not a directory")
    self._check_only_earlier_results()
    self._files: dict[str, dict[str, str]] = {}
    self._lock_fd: int | None = None
    self._stage: pathlib.Path | None = None
    self._created: list[pathlib.Path] = []
    self._committed = False

  def _check_only_earlier_results(self) -> None:
    """Refuses a directory that holds files no fqi-mujoco run listed: the swap would drop them."""
    if not self.out.is_dir():
      return
    present = sorted(p.name for p in self.out.iterdir())
    if not present:
      return
    try:
      payload = json.loads((self.out / RESULTS_JSON).read_text())
      listed = {entry["path"] for entry in payload["files"].values()} | {RESULTS_JSON}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
      listed = set()
    foreign = [name for name in present if name not in listed]
    if foreign:
      shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
      raise ValidationError(
        f"{self._option} {str(self.out)!r} holds files that no "
        f"fqi-mujoco run wrote ({shown}); a run replaces the whole "
        f"directory, so name a new or empty one"
      )

  # The lock and the staging folder.

  def __enter__(self) -> "ResultsDirectory":
    parent = self.out.parent
    missing = [p for p in (parent, *parent.parents) if not p.exists()]
    try:
      parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
      raise ValidationError(
        f"{self._option}: cannot create {str(parent)!r}: {e.strerror or e}"
      ) from None
    self._created = sorted(missing, key=lambda p: len(p.parts), reverse=True)
    try:
      self._lock()
      self._remove_leftovers()
      self._stage = parent / f".{self.out.name}.staging-{os.getpid()}"
      self._stage.mkdir()
    except OSError as e:
      self._release()
      raise ValidationError(
        f"{self._option} {str(self.out)!r} is not writable: {e.strerror or e}"
      ) from None
    except BaseException:
      self._release()
      raise
    return self

  def _lock_path(self) -> pathlib.Path:
    return self.out.parent / f".{self.out.name}.lock"

  def _lock(self) -> None:
    while True:
      fd = os.open(self._lock_path(), os.O_RDWR | os.O_CREAT, 0o644)
      try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
      except BlockingIOError:
        os.close(fd)
        raise ValidationError(
          f"another fqi-mujoco run is writing into {str(self.out)!r}; "
          f"wait for it or choose another {self._option}"
        ) from None
      # The previous holder may have removed the file after we opened it: lock the live one.
      try:
        if os.stat(self._lock_path()).st_ino == os.fstat(fd).st_ino:
          self._lock_fd = fd
          return
      except FileNotFoundError:
        pass
      os.close(fd)

  def _remove_leftovers(self) -> None:
    """Staging folders of killed runs into the same directory (we hold the lock)."""
    for path in self.out.parent.glob(f".{self.out.name}.staging-*"):
      shutil.rmtree(path, ignore_errors=True)

  def path(self, name: str) -> pathlib.Path:
    """Where to write the file `name` of this run (inside the staging folder)."""
    if self._stage is None:
      raise RuntimeError("ResultsDirectory.path() outside its with-block")
    if pathlib.Path(name).name != name or name == RESULTS_JSON:
      raise ValueError(f"name must be a plain file name other than {RESULTS_JSON}, got {name!r}")
    return self._stage / name

  def add(self, key: str, path: pathlib.Path) -> None:
    """Records a written file under `key` in results.json's `files`, with its SHA-256."""
    self._files[key] = {"path": path.name, "sha256": sha256(path)}

  @property
  def files(self) -> dict[str, dict[str, str]]:
    return dict(self._files)

  def commit(self, payload: dict[str, Any]) -> pathlib.Path:
    """Writes results.json (payload plus `files`) and swaps the run into `out`.

    Returns:
      The path of results.json in `out`.
    """
    if self._stage is None:
      raise RuntimeError("ResultsDirectory.commit() outside its with-block")
    unlisted = {p.name for p in self._stage.iterdir()} - {e["path"] for e in self._files.values()}
    if unlisted:
      raise RuntimeError(f"files written but not added to results.json: {sorted(unlisted)}")
    json_file.write_json(self._stage / RESULTS_JSON, {**payload, "files": self._files})
    for path in self._stage.iterdir():
      _fsync(path)
    _fsync(self._stage)
    # Ctrl-C and SIGTERM wait until the swap and its bookkeeping are done.
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
      self._swap()
    finally:
      signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
    return self.out / RESULTS_JSON

  def _swap(self) -> None:
    assert self._stage is not None
    if self.out.exists():
      if not _exchange(self._stage, self.out):
        # No atomic exchange here: two renames, with the old run kept until the second.
        old = self.out.parent / f".{self.out.name}.staging-old-{os.getpid()}"
        os.rename(self.out, old)
        os.rename(self._stage, self.out)
        self._stage = old
    else:
      os.rename(self._stage, self.out)
      self._stage = None
    _fsync(self.out.parent)
    self._committed = True

  def __exit__(
    self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
  ) -> None:
    self._release()

  def _release(self) -> None:
    if self._stage is not None:
      shutil.rmtree(self._stage, ignore_errors=True)  # The new run's files, or the old run's.
      self._stage = None
    if self._lock_fd is not None:
      # Removed while still held, so that the folder keeps no hidden files between runs.
      pathlib.Path(self._lock_path()).unlink(missing_ok=True)
      os.close(self._lock_fd)
      self._lock_fd = None
    if not self._committed:
      for path in self._created:  # Parents this run created, deepest first.
        try:
          path.rmdir()
        except OSError:
          break


def _fsync(path: pathlib.Path) -> None:
  fd = os.open(path, os.O_RDONLY)
  try:
    os.fsync(fd)
  finally:
    os.close(fd)
