"""Debian's chromium for the tests that open a page: its path and the flags it runs with."""

import os
import shutil

import pytest

__all__ = ["FLAGS", "chromium"]

FLAGS = [  # As root in a closed network: no sandbox, no background connections.
  "--headless",
  "--no-sandbox",
  "--disable-gpu",
  "--disable-quic",
  "--no-first-run",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
  "--allow-file-access-from-files",
]


def chromium() -> str:
  """chromium's path; fails on a CI machine without it (the README's test command installs
  it), skips elsewhere, saying how to install it."""
  path = shutil.which("chromium")
  if path is None:
    if os.environ.get("CI"):
      pytest.fail("Debian's chromium is not installed on this CI machine (.ci/run installs it)")
    pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
  return path
