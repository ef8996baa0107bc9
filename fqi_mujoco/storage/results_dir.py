"""A results directory that holds one run, whole: staged beside it, swapped in at the end.

A run writes every file into a hidden sibling folder, then its manifest (results.json,
or the command's own JSON, which lists each file with its SHA-256), then swaps the folder
into place in one atomic exchange (`renameat2`). So, whatever moment a run is interrupted
at (SIGINT, SIGTERM, SIGKILL, power loss):
- the directory holds either the previous complete run or the new complete run, and every
  file its manifest lists matches its hash;
- no file of an earlier run survives unless the current manifest lists it.
A lock file beside the directory keeps a second run from writing into it at the same time.

Where the exchange is missing (not Linux >= 3.15, or a file system that refuses it), the
swap is two renames, the old run first moved to `.NAME.previous`. A kill between them
leaves no directory for that instant, and the previous run whole beside it: the next run
(under the lock, before anything else) renames it back.

A resumable run (the leaderboard, the study: grids of cells that take minutes to hours)
stages in `.NAME.partial`, which survives a kill, so the next run resumes from its finished
cells; its first stage starts as a copy of the previous complete run. At commit, every
staged file the manifest does not list (a cell of a problem no longer asked for, a video
half-written when the run was killed) is deleted, so nothing stale is kept.
"""

import ctypes
import fcntl
import os
import pathlib
import shutil
import signal
from types import TracebackType
from typing import Any

from fqi_mujoco.errors import ValidationError
from fqi_mujoco.storage import json_file, manifests
from fqi_mujoco.storage.manifests import RESULTS_JSON, check_listed_files, sha256

__all__ = ["RESULTS_JSON", "ResultsDirectory", "check_listed_files", "sha256"]

_RENAME_EXCHANGE = 2  # renameat2 flag: swap two paths atomically (Linux >= 3.15).
_AT_FDCWD = -100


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
    with ResultsDirectory(out) as results:
      path = results.path("figure.png")   # write the file there ("models/a.npz" works too)
      results.add("figure", path)
      results.commit(payload)             # writes the manifest and swaps it all in
  Leaving the block without commit() (an exception, Ctrl-C) discards the staged files and
  leaves `out` as it was; a resumable run keeps them in `.NAME.partial` for the next run.

  Args:
    out: the directory.
    manifest: the file name of the manifest (JSON with `files`).
    resumable: stage in `.NAME.partial`, kept across failures and seeded from the
      previous complete run; unlisted staged files are deleted at commit.
  """

  def __init__(
    self,
    out: str | os.PathLike[str],
    *,
    manifest: str = RESULTS_JSON,
    resumable: bool = False,
  ):
    text = os.fspath(out)
    if not text.strip():
      raise ValidationError(f"out must name a directory, got {text!r}")
    self.out = pathlib.Path(text).absolute()
    self._option = "out"  # How messages name the directory: the parameter's name.
    self.manifest = manifest
    self.resumable = resumable
    cwd = pathlib.Path.cwd().resolve()
    resolved = self.out.resolve()
    if resolved == cwd or resolved in cwd.parents or resolved == pathlib.Path(resolved.anchor):
      raise ValidationError(
        f"out {text!r} is the current directory or one of its "
        f"parents; name a directory of its own, e.g. results/"
      )
    for path in (self.out, *self.out.parents):
      if path.exists() and not path.is_dir():
        what = "exists" if path == self.out else f"is under {str(path)!r}, which exists"
        raise ValidationError(f"out {text!r} {what} and is not a directory")
    self._check_only_earlier_results()
    self._files: dict[str, dict[str, str]] = {}
    self._lock_fd: int | None = None
    self._stage: pathlib.Path | None = None
    self._created: list[pathlib.Path] = []
    self._committed = False
    # A resumable stage as this run found or made it (path -> (size, mtime)): a run that
    # fails having added nothing to it leaves no folder behind that it did not find.
    self._stage_as_opened: dict[str, tuple[int, int]] | None = None
    self._stage_was_there = False

  def _check_only_earlier_results(self) -> None:
    """Refuses a directory that holds files no fqi-mujoco run listed: the swap would drop them."""
    if not self.out.is_dir():
      return
    present = manifests.relative_files(self.out)
    if not present:
      return
    listed = set(manifests.listed(self.out, self.manifest) or ()) | {self.manifest}
    foreign = [name for name in present if name not in listed]
    if foreign:
      other = manifests.other_run(self.out, present)
      if other is not None:
        raise ValidationError(
          f"{self._option} {str(self.out)!r} holds another kind of fqi-mujoco run (its "
          f"manifest is {other}, this run's {self.manifest}); a run replaces the whole "
          f"directory, so name another one for this run"
        )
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
      self._recover_previous()
      self._check_swappable()
      self._remove_leftovers()
      self._open_stage()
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

  def _previous(self) -> pathlib.Path:
    return self.out.parent / f".{self.out.name}.previous"

  def _partial(self) -> pathlib.Path:
    return self.out.parent / f".{self.out.name}.partial"

  def _recover_previous(self) -> None:
    """Puts back a run that a kill left between the fallback's two renames (we hold the lock)."""
    previous = self._previous()
    if not previous.exists():
      return
    if self.out.exists():  # Killed after the second rename: the new run is in place.
      shutil.rmtree(previous)
    else:
      os.rename(previous, self.out)

  def _check_swappable(self) -> None:
    """Refuses, before any work, a directory that the final swap could not replace: a mount
    point, or one that cannot be renamed (tried here, out and back, under the lock: a kill
    between the two renames leaves it as `.NAME.previous`, which the next run puts back)."""
    if not self.out.exists():
      return
    if os.path.ismount(self.out):
      raise ValidationError(
        f"{self._option} {str(self.out)!r} is a mount point, which a run cannot replace; "
        f"name a directory inside it"
      )
    try:
      os.rename(self.out, self._previous())
    except OSError as e:
      raise ValidationError(
        f"{self._option} {str(self.out)!r} cannot be renamed, so a run could not replace it: "
        f"{e.strerror or e}"
      ) from None
    os.rename(self._previous(), self.out)

  def _remove_leftovers(self) -> None:
    """Staging folders of killed runs into the same directory (we hold the lock)."""
    for path in self.out.parent.glob(f".{self.out.name}.staging-*"):
      shutil.rmtree(path, ignore_errors=True)
    if not self.resumable:
      shutil.rmtree(self._partial(), ignore_errors=True)

  def _own_staging(self) -> pathlib.Path:
    return self.out.parent / f".{self.out.name}.staging-{os.getpid()}"

  def _open_stage(self) -> None:
    """Makes `_stage`, the folder this run writes into: fresh, or a resumable run's
    partial one. Each folder is recorded before it is made, so that a Ctrl-C landing just
    after the mkdir still finds `_release` knowing what to remove."""
    if not self.resumable:
      self._stage = self._own_staging()
      self._stage.mkdir()
      return
    stage = self._partial()
    self._stage_was_there = stage.exists()
    if not self._stage_was_there:
      # The previous complete run's files, so that its finished cells can be reused; made
      # in this run's own staging folder, which `_release` removes if a Ctrl-C leaves it.
      tmp = self._own_staging()
      if self.out.is_dir():
        shutil.copytree(self.out, tmp)
        (tmp / self.manifest).unlink(missing_ok=True)
      else:
        tmp.mkdir()
      self._stage_as_opened = manifests.snapshot(tmp)  # A rename keeps sizes and mtimes.
      self._stage = stage
      os.rename(tmp, stage)
    else:
      self._stage_as_opened = manifests.snapshot(stage)
      self._stage = stage

  @property
  def root(self) -> pathlib.Path:
    """The staging folder itself (where a resumable run's cells live)."""
    if self._stage is None:
      raise RuntimeError("ResultsDirectory.root outside its with-block")
    return self._stage

  def path(self, name: str) -> pathlib.Path:
    """Where to write the file `name` ("a.png", or "models/a.npz") of this run, staged."""
    if self._stage is None:
      raise RuntimeError("ResultsDirectory.path() outside its with-block")
    parts = pathlib.PurePosixPath(name).parts
    if not parts or name.startswith("/") or ".." in parts or name == self.manifest:
      raise ValueError(
        f"name must be a relative file path inside the run, other than {self.manifest}, "
        f"got {name!r}"
      )
    path = self._stage.joinpath(*parts)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path

  def add(self, key: str, path: pathlib.Path) -> None:
    """Records a written file under `key` in the manifest's `files`, with its SHA-256."""
    if self._stage is None:
      raise RuntimeError("ResultsDirectory.add() outside its with-block")
    relative = path.relative_to(self._stage).as_posix()
    self._files[key] = {"path": relative, "sha256": sha256(path)}

  @property
  def files(self) -> dict[str, dict[str, str]]:
    return dict(self._files)

  def commit(self, payload: dict[str, Any]) -> pathlib.Path:
    """Writes the manifest (payload plus `files`) and swaps the run into `out`.

    Returns:
      The path of the manifest in `out`.
    """
    if self._stage is None:
      raise RuntimeError("ResultsDirectory.commit() outside its with-block")
    unlisted = set(manifests.relative_files(self._stage)) - {
      e["path"] for e in self._files.values()
    }
    if unlisted and not self.resumable:
      raise RuntimeError(f"files written but not added to {self.manifest}: {sorted(unlisted)}")
    for name in unlisted:  # A resumable run's stale files: earlier cells, half-written videos.
      (self._stage / name).unlink()
    for folder in sorted(self._stage.rglob("*"), key=lambda p: len(p.parts), reverse=True):
      if folder.is_dir() and not any(folder.iterdir()):
        folder.rmdir()
    json_file.write_json(self._stage / self.manifest, {**payload, "files": self._files})
    for path in self._stage.rglob("*"):
      _fsync(path)
    _fsync(self._stage)
    # Ctrl-C and SIGTERM wait until the swap and its bookkeeping are done.
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
      self._swap()
    finally:
      signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
    return self.out / self.manifest

  def _swap(self) -> None:
    assert self._stage is not None
    if self.out.exists():
      if not _exchange(self._stage, self.out):
        # No atomic exchange here: two renames. The old run waits whole at .NAME.previous
        # until the new one is in place; a kill between them is undone by the next run.
        previous = self._previous()
        os.rename(self.out, previous)
        _fsync(self.out.parent)
        os.rename(self._stage, self.out)
        self._stage = previous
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
    if not self._committed:  # Only ever transient: a Ctrl-C between its mkdir and rename.
      own = self._own_staging()
      if own != self._stage:
        shutil.rmtree(own, ignore_errors=True)
    if self._stage is not None:
      # The old run's files after a swap; else the new run's, kept if it can resume from
      # them: a run refused or failed before it finished anything leaves no folder.
      untouched = (
        not self._stage_was_there
        and self._stage_as_opened is not None
        and manifests.snapshot(self._stage) == self._stage_as_opened
      )
      if self._committed or not self.resumable or untouched:
        shutil.rmtree(self._stage, ignore_errors=True)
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
