"""The command line's parser type, apart from the options: `--help` and `--version` build
the top parser alone, and importing the options would import every problem."""

import argparse
from typing import Any, NoReturn

__all__ = ["Parser"]


class Parser(argparse.ArgumentParser):
  """No abbreviated options; usage errors in one line (`--help` shows the usage)."""

  def __init__(self, *args: Any, **kwargs: Any) -> None:
    kwargs["allow_abbrev"] = False  # Subcommands' parsers too, not only the top one.
    super().__init__(*args, **kwargs)

  def error(self, message: str) -> NoReturn:
    self.exit(2, f"{self.prog}: error: {message}\n")
