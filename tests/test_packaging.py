"""A regular (non-editable) install, run from another directory, finds the MJCF."""

import pathlib
import shutil
import subprocess
import sys

import fqi_mujoco

_REPO = pathlib.Path(__file__).resolve().parents[1]


def test_regular_install_ships_the_model(tmp_path):
  # From a copy: setuptools leaves a build/ folder in the tree it builds from.
  source = tmp_path / "source"
  shutil.copytree(
    _REPO,
    source,
    ignore=shutil.ignore_patterns(".git", ".venv", "build", "*.egg-info", "__pycache__", "results"),
  )
  target = tmp_path / "site"
  subprocess.run(
    [
      sys.executable,
      "-m",
      "pip",
      "install",
      "--quiet",
      "--no-deps",
      "--target",
      str(target),
      str(source),
    ],
    check=True,
  )
  script = (
    "import fqi_mujoco, fqi_mujoco.models as m, fqi_mujoco.tasks as t;"
    "env = t.load('two_link_arm', 'stabilize'); env.reset();"
    "print(fqi_mujoco.__file__); print(m.path('two_link_arm.xml'))"
  )
  result = subprocess.run(
    [sys.executable, "-c", script],
    cwd=tmp_path,
    check=True,
    capture_output=True,
    text=True,
    env={"PYTHONPATH": str(target), "PATH": ""},
  )
  package_file, model_file = result.stdout.split()
  assert pathlib.Path(package_file).is_relative_to(target)
  assert pathlib.Path(model_file).is_relative_to(target)
  assert pathlib.Path(model_file).is_file()


def test_installed_package_is_this_checkout():
  # The editable install the tests run under points at this tree.
  assert pathlib.Path(fqi_mujoco.__file__).resolve().is_relative_to(_REPO)
