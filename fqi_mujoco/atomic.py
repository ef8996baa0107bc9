"""Atomic file writes: a temporary file in the target's folder, renamed into place.

An interrupted run leaves either the previous file or the complete new one, never a
truncated one.
"""

import contextlib
import os
import pathlib
import tempfile

__all__ = ["atomic_path"]

_UMASK = os.umask(0o022)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
  """Yields a temporary path beside `path` (same suffix) to write; renames it on success.

  The file gets the permissions a plain open() would give (0666 less the umask).
  """
  path = pathlib.Path(path)
  path.parent.mkdir(parents=True, exist_ok=True)
  fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
  os.close(fd)
  tmp = pathlib.Path(tmp)
  try:
    yield tmp
    os.chmod(tmp, 0o666 & ~_UMASK)
    os.replace(tmp, path)
  finally:
    tmp.unlink(missing_ok=True)
