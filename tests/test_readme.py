"""The README's first example needs only the public face, and its two commands are the ones
CI runs (every Python block of the README and the site runs: `tests/docs/test_site.py`)."""

import pathlib
import re

import pytest

_ROOT = pathlib.Path(__file__).resolve().parents[1]
_README = (_ROOT / "README.md").read_text()


def test_own_model_example_needs_only_the_public_face():
  # The example a user copies first imports dm_control and the package root, nothing deeper.
  section = _README.split("## Ten lines", 1)[1].split("\n## ", 1)[0]
  (example,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
  imports = re.findall(r"^(?:from \S+ )?import .*$", example, flags=re.M)
  assert imports == ["from dm_control import suite", "import fqi_mujoco as fqi"]


def _between(marker: str) -> list[str]:
  block = re.search(rf"<!-- {marker} -->\n```\n(.*?)\n```\n<!-- /{marker} -->", _README, re.S)
  assert block, marker
  return block.group(1).strip().splitlines()


def test_two_commands_each_one_line_from_a_fresh_clone():
  (main,) = _between("main-command")
  (tests,) = _between("test-command")
  assert main.startswith("python3 -m venv .venv && ") and "fqi-mujoco reproduce" in main
  assert "python3 -m venv .venv && " in tests and "pytest" in tests
  assert "apt-get install -y -qq chromium" in tests  # The browser test's browser.
  assert "bash .ci/checks" in tests  # The static checks run before the tests, in CI too.
  assert "bash .ci/pinned" in tests  # The pins, again with the CPU's dispatch narrowed.


def test_the_public_face_resolves_every_name():
  import fqi_mujoco

  assert sorted(fqi_mujoco.__all__) == sorted(fqi_mujoco._FACE)
  for name in fqi_mujoco.__all__:
    assert getattr(fqi_mujoco, name) is not None
  assert fqi_mujoco.load_task.__module__ == "fqi_mujoco.tasks"
  with pytest.raises(AttributeError, match="no attribute 'build_block'"):
    fqi_mujoco.build_block  # noqa: B018  # Internals stay internal.
