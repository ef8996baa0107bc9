"""The errors a caller can fix: raised for every rejected argument, file, setting or entry.

`ValidationError` subclasses ValueError, so callers that catch ValueError keep working. The
command line reports a ValidationError in one line with exit status 2; any other exception
is a bug and keeps its traceback (exit status 1). `EntryError` is a ValidationError about a
benchmark entry that is not ours (a user's or a third party's): one line naming the entry,
and, when the entry's own code raised, that code's frames only (`details`), which is the
traceback its author needs.
"""

__all__ = ["EntryError", "ValidationError"]


class ValidationError(ValueError):
  """A bad argument, option, file or environment, with a message that says what to change."""


class EntryError(ValidationError):
  """An entry that broke its contract, or whose own code raised.

  Attributes:
    details: the entry's own traceback frames, formatted ("" for a broken contract).
  """

  def __init__(self, message: str, details: str = ""):
    super().__init__(message)
    self.details = details

  def __reduce__(self) -> tuple[type, tuple[str, str]]:  # Whole across processes (Ray).
    return (type(self), (str(self), self.details))
