"""The command line's start-up against another installation, measured in one run.

`fqi-mujoco bench --against PYTHON` times the same commands with this installation's
Python and with PYTHON (an environment where another release is installed, e.g. the
previous one), alternately, so that both see the same machine at the same moments: a
start-up regression shows as a ratio, whatever the machine's speed. The commands are
`--help` (start-up alone) and `reproduce --no-video` (the README's main job, whose target
is `TARGETS["reproduce_wall_s_max"]`).
"""

from collections.abc import Callable
import os
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

from fqi_mujoco.errors import ValidationError

__all__ = ["COMMANDS", "check_python", "startup_section"]

Log = Callable[[str], object]

# name -> the arguments after `python -m fqi_mujoco` ({out}: a fresh folder per run).
COMMANDS = {
  "help": ["--help"],
  "reproduce": ["reproduce", "--no-video", "--quiet", "--out", "{out}"],
}


# Left out of both Pythons' environment: PYTHONPATH (the command line puts its current
# folder there, which would make the other Python import this checkout), so that each
# imports its own installation; and PYTHONDONTWRITEBYTECODE, so that both run from
# bytecode. pip compiles an installed release's bytecode when it installs it, but a
# checkout (an editable install) gets its own only when Python may write it: without it
# every run compiles again the checkout's modules it imports (63 for `reproduce`, about
# 65 ms here), and the ratio would time the compiler, not the start-up. The untimed
# first run writes it.
_LEFT_OUT = ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE")


def _clean_environment() -> dict[str, str]:
  """The environment both Pythons run in: this one's, less `_LEFT_OUT`."""
  return {k: v for k, v in os.environ.items() if k not in _LEFT_OUT}


def check_python(python: str) -> str:
  """The fqi-mujoco version `python` imports.

  Raises:
    ValidationError: `python` does not run, or has no fqi-mujoco installed.
  """
  code = "import importlib.metadata as m; print(m.version('fqi-mujoco'))"
  try:
    found = subprocess.run(
      [python, "-c", code],
      capture_output=True,
      text=True,
      timeout=60,
      env=_clean_environment(),
      cwd=tempfile.gettempdir(),
    )
  except OSError as e:
    raise ValidationError(f"against: {python!r} does not run: {e}") from None
  if found.returncode != 0:
    raise ValidationError(
      f"against: {python!r} has no fqi-mujoco installed "
      f"({(found.stderr.strip().splitlines() or [''])[-1][:200]})"
    )
  return found.stdout.strip()


def _timed(python: str, args: list[str]) -> float:
  """Wall seconds of `python -m fqi_mujoco ARGS` run to completion in a fresh folder."""
  with tempfile.TemporaryDirectory() as folder:
    filled = [a.replace("{out}", os.path.join(folder, "out")) for a in args]
    start = time.perf_counter()
    done = subprocess.run(
      [python, "-m", "fqi_mujoco", *filled],
      capture_output=True,
      text=True,
      env=_clean_environment(),
      cwd=folder,
    )
    wall = time.perf_counter() - start
  if done.returncode != 0:
    raise RuntimeError(f"{python} -m fqi_mujoco {filled} failed: {done.stderr[-2000:]}")
  return wall


def startup_section(against: str, repeats: int, log: Log) -> dict[str, Any]:
  """Each command's median wall time with this Python and with `against`, measured
  alternately (ours, theirs, ours, ...) after one untimed run of each (numba's cache),
  and their ratio (ours / theirs; below 1: ours starts faster).

  Raises:
    ValidationError: `against` is no Python with fqi-mujoco installed.
  """
  pythons = {"ours": sys.executable, "theirs": against}
  versions = {who: check_python(python) for who, python in pythons.items()}
  log(f"start-up: {versions['ours']} against {versions['theirs']} ({against}), alternately")
  out: dict[str, Any] = {"against": against, "versions": versions, "runs": repeats}
  for name, args in COMMANDS.items():
    walls: dict[str, list[float]] = {"ours": [], "theirs": []}
    for python in pythons.values():
      _timed(python, args)
    for _ in range(repeats):
      for who, python in pythons.items():
        walls[who].append(_timed(python, args))
    medians = {who: float(np.median(w)) for who, w in walls.items()}
    out[name] = {
      "command": "fqi-mujoco " + " ".join(args).replace("{out}", "DIR"),
      "ours_s": medians["ours"],
      "theirs_s": medians["theirs"],
      "ours_over_theirs": medians["ours"] / medians["theirs"],
    }
  return out
