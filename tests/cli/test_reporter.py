"""Progress on stderr: a tqdm bar with an ETA on a terminal, plain lines in a log."""

import io

from fqi_mujoco.cli.reporter import Reporter


class _Terminal(io.StringIO):
  def isatty(self):
    return True


def test_a_counted_stage_is_a_bar_with_an_eta_on_a_terminal(monkeypatch):
  terminal = _Terminal()
  monkeypatch.setattr("sys.stderr", terminal)
  reporter = Reporter(quiet=False)
  for done in range(4):
    reporter.progress("cells", done, 3)
  reporter.log("after the bar")
  text = terminal.getvalue()
  assert "cells: 100%" in text and "3/3" in text and "<00:00" in text  # tqdm's ETA field.
  assert text.rstrip().endswith("after the bar")


def test_a_log_gets_plain_lines_with_an_eta(monkeypatch):
  log = io.StringIO()
  monkeypatch.setattr("sys.stderr", log)
  reporter = Reporter(quiet=False)
  reporter.progress("cells", 0, 2)
  reporter.progress("cells", 2, 2)  # The last count is always shown.
  lines = log.getvalue().splitlines()
  assert lines[0] == "cells: 0/2" and lines[-1].startswith("cells: 2/2, about 0 s left")
  assert "\r" not in log.getvalue()


def test_quiet_shows_no_progress(monkeypatch):
  terminal = _Terminal()
  monkeypatch.setattr("sys.stderr", terminal)
  Reporter(quiet=True).progress("cells", 1, 3)
  assert terminal.getvalue() == ""
