"""Module paths that moved: the old path keeps working for one release, with a warning
that names the new one (the changelog lists them)."""

import importlib
import sys
import warnings

__all__ = ["moved"]


def moved(old: str, new: str, *, since: str = "0.7.0") -> None:
  """Makes module `old` (the caller's `__name__`, while it is imported) the module `new`,
  warning once that `old` goes in the release after `since`."""
  warnings.warn(
    f"{old} moved to {new} in {since}; the old path goes in the next release",
    DeprecationWarning,
    stacklevel=3,
  )
  sys.modules[old] = importlib.import_module(new)
