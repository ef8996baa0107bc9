"""Atomic file writes: a temporary file in the target's folder, renamed into place.

An interrupted run leaves either the previous file or the complete new one, never a
truncated one.
"""

from collections.abc import Iterator
import contextlib
import os
import pathlib
import tempfile
import threading

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

_lock = threading.Lock()
_file_mode: int | None = None


def file_mode() -> int:
  """0666 less the process umask: the mode a plain open() gives a new file.

  The umask can only be read by setting it, which is not safe while other threads create
  files; so it is read once, under a lock (the start-up step calls this first).
  """
  global _file_mode
  with _lock:
    if _file_mode is None:
      umask = os.umask(0o022)
      os.umask(umask)
      _file_mode = 0o666 & ~umask
    return _file_mode


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[pathlib.Path]:
  """Yields a temporary path beside `path` (same suffix) to write; renames it on success.

  The temporary name starts with a dot and ends in `.partial` plus the suffix, so an
  interrupted write leaves nothing that looks like a finished file.
  """
  path = pathlib.Path(path)
  path.parent.mkdir(parents=True, exist_ok=True)
  fd, name = tempfile.mkstemp(
    dir=path.parent, prefix=f".{path.stem}.", suffix=f".partial{path.suffix}"
  )
  os.close(fd)
  tmp = pathlib.Path(name)
  try:
    yield tmp
    os.chmod(tmp, file_mode())
    os.replace(tmp, path)
  finally:
    tmp.unlink(missing_ok=True)


def write_text(path: str | os.PathLike[str], text: str) -> pathlib.Path:
  """Writes text atomically (temporary file, then rename): a table, a page."""
  with atomic_path(path) as tmp:
    tmp.write_text(text)
  return pathlib.Path(path)
