"""The error a caller can fix: raised for every rejected argument, file or setting.

`ValidationError` subclasses ValueError, so callers that catch ValueError keep working. The
command line reports a ValidationError in one line with exit status 2; any other exception
is a bug and keeps its traceback (exit status 1).
"""

__all__ = ["ValidationError"]


class ValidationError(ValueError):
  """A bad argument, option, file or environment, with a message that says what to change."""
