"""The released artefacts: an sdist and a wheel that work outside the checkout."""

import importlib.metadata
import pathlib
import re
import shutil
import subprocess
import sys
import sysconfig
import tarfile
import zipfile

import pytest

# End-to-end runs of many seconds each: outside the fast loop, in CI.
pytestmark = pytest.mark.slow

_REPO = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
  """The sdist and wheel `python -m build` makes from a copy of the tree."""
  root = tmp_path_factory.mktemp("build")
  # From a copy: setuptools leaves build/ and egg-info folders in the tree it builds from.
  source = root / "source"
  shutil.copytree(
    _REPO,
    source,
    ignore=shutil.ignore_patterns(
      ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", "results", ".*cache"
    ),
  )
  out = root / "dist"
  subprocess.run(
    [sys.executable, "-m", "build", "--sdist", "--wheel", "--outdir", str(out), str(source)],
    check=True,
    capture_output=True,
    timeout=600,
  )
  (wheel,) = out.glob("*.whl")
  (sdist,) = out.glob("*.tar.gz")
  return wheel, sdist


def test_artefacts_hold_the_model_license_and_no_tests(dist):
  wheel, sdist = dist
  with zipfile.ZipFile(wheel) as archive:
    names = archive.namelist()
  assert "fqi_mujoco/models/two_link_arm.xml" in names
  assert "fqi_mujoco/tasks/two_link_arm.py" in names
  assert "fqi_mujoco/algorithm/sweep_loops.py" in names
  assert not [n for n in names if n.startswith("tests/") or "support/reference" in n]
  assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
  version = importlib.metadata.version("fqi-mujoco")
  assert wheel.name.startswith(f"fqi_mujoco-{version}-")
  with tarfile.open(sdist) as archive:
    members = archive.getnames()
  for name in ("LICENSE", "CITATION.cff", "CHANGELOG.md", "models/two_link_arm.xml"):
    assert any(m.endswith(f"/{name}") for m in members), name


def test_wheel_in_a_fresh_virtual_environment_runs_from_another_directory(dist, tmp_path):
  wheel, _ = dist
  venv = tmp_path / "venv"
  subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
  python = venv / "bin" / "python"
  subprocess.run(
    [
      sys.executable,
      "-m",
      "pip",
      "--python",
      str(python),
      "install",
      "--quiet",
      "--no-deps",
      str(wheel),
    ],
    check=True,
    timeout=300,
  )
  # The dependencies come from this environment's site-packages, added after the fresh
  # one's; its own .pth files (this checkout's editable install) are not read from there.
  site = pathlib.Path(
    subprocess.run(
      [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
      check=True,
      capture_output=True,
      text=True,
    ).stdout.strip()
  )
  (site / "_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
  work = tmp_path / "elsewhere"
  work.mkdir()
  env = {"PATH": str(venv / "bin"), "HOME": str(tmp_path), "MUJOCO_GL": "disable"}
  script = venv / "bin" / "fqi-mujoco"

  def run(*args):
    return subprocess.run(
      [str(script), *args], cwd=work, env=env, capture_output=True, text=True, timeout=300
    )

  found = subprocess.run(
    [
      str(python),
      "-c",
      "import fqi_mujoco.models as m, fqi_mujoco; "
      "print(fqi_mujoco.__file__); print(m.path('two_link_arm.xml'))",
    ],
    cwd=work,
    env=env,
    capture_output=True,
    text=True,
  )
  assert found.returncode == 0, found.stderr
  where = found.stdout.split()
  assert all(pathlib.Path(p).is_relative_to(venv) for p in where), where
  version = run("--version")
  assert version.stdout.strip() == f"fqi-mujoco {importlib.metadata.version('fqi-mujoco')}"
  specs = run("specs")
  assert specs.returncode == 0 and "control timestep" in specs.stdout, specs.stderr
  solved = run(
    "solve",
    "--out",
    "small.npz",
    "--angle-cores=-180,-90,0,5,90",
    "--velocity-cores=-360,0,360",
    "--quiet",
  )
  assert solved.returncode == 0, solved.stderr
  assert re.search(r"serial\s+\d+ iterations, converged", solved.stdout), solved.stdout
  assert (work / "small.npz").is_file()
