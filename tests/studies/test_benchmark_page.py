"""The benchmark's page opens in a real browser: its table has its rows, each video loads."""

import os
import re
import subprocess
import sys

import pytest

from support import browser
from support.cli import require_gl


@pytest.mark.slow
def test_index_page_shows_every_row_and_loads_every_video(tmp_path):
  require_gl()
  chromium = browser.chromium()
  out = tmp_path / "board"
  result = subprocess.run(
    [
      sys.executable, "-m", "fqi_mujoco", "benchmark", "--out", str(out), "--quiet",
      "--controllers", "lqr,support.user_entry:make", "--problems", "two_link_arm/stabilize",
      "--starts", "1",
    ],
    capture_output=True, text=True, timeout=600,
    env={**os.environ, "PYTHONPATH": os.pathsep.join(["tests", *sys.path])},
  )  # fmt: skip
  assert result.returncode == 0, result.stderr
  page = subprocess.run(
    [
      chromium, *browser.FLAGS, f"--user-data-dir={tmp_path / 'profile'}",
      "--virtual-time-budget=10000", "--dump-dom", (out / "index.html").as_uri(),
    ],
    capture_output=True, text=True, timeout=120,
  )  # fmt: skip
  dom = page.stdout
  table = re.search(r'<table id="results">.*?</table>', dom, re.S)
  assert table, dom[:2000]
  rows = re.findall(r"<tr>(.*?)</tr>", table.group(0), re.S)
  assert len(rows) == 3  # The header, then lqr and the user's entry.
  assert "support.user_entry:make" in rows[2] and "two_link_arm/stabilize" in rows[1]
  states = re.findall(r'<video[^>]*data-state="(\w+)"', dom)
  assert states == ["loaded", "loaded"], re.findall(r"<video[^>]*>", dom)
  assert "two_link_arm/stabilize: 1 fixed starts, the first [-3.14" in dom
  # The arm's videos run its whole 10 s episode, its final second (the success) included.
  from support.cli import decode_mp4

  frames, fps = decode_mp4(next((out / "videos").glob("lqr*.mp4")))
  assert len(frames) / fps == pytest.approx(10.0, abs=0.1)


def test_a_page_without_videos_has_no_videos_section():
  from fqi_mujoco.rendering import benchmark_page

  text = benchmark_page.page(["a"], [("1",)], {}, False, "suite tasks: 2 episodes")
  assert "Videos" not in text and "<video" not in text and "Learning curves" not in text
  assert '<p id="protocol">suite tasks: 2 episodes</p>' in text
  assert "<h2>Videos</h2>" in benchmark_page.page(["a"], [("1",)], {"x": "v.mp4"}, False, "")
