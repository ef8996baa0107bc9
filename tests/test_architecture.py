"""The package's layers: every import points down, and the solver never imports a domain.

The README's Layout section shows the same ranks. Read from the source with `ast`, so an
import inside a function counts as much as one at the top.
"""

import ast
import pathlib
import subprocess
import sys

import pytest

_ROOT = pathlib.Path(__file__).resolve().parents[1]
# Rank of each part; a module may import its own part or a part of strictly lower rank.
_RANKS = {
  "errors": 0,
  "models": 0,
  "algorithm": 1,
  "tasks": 1,  # The domains: ordinary dm_control code, apart from the solver.
  "storage": 2,
  "rendering": 3,
  "experiments": 4,
  "app": 5,
}
_SOURCES = {
  "algorithm": _ROOT / "fqi_mujoco" / "algorithm",
  "storage": _ROOT / "fqi_mujoco" / "storage",
  "rendering": _ROOT / "fqi_mujoco" / "rendering",
  "experiments": _ROOT / "fqi_mujoco" / "experiments",
  "app": _ROOT / "fqi_mujoco" / "app",
  "tasks": _ROOT / "tasks",
  "models": _ROOT / "models",
}


def _part_of(module: str) -> str | None:
  """The part a dotted module name of ours belongs to, or None for third-party code."""
  names = module.split(".")
  if names[0] != "fqi_mujoco":
    return None
  if len(names) == 1:
    return "errors"  # The package's __init__ only holds the version.
  return names[1] if names[1] in _RANKS else None


def _imports(path: pathlib.Path) -> list[str]:
  tree = ast.parse(path.read_text())
  found = []
  for node in ast.walk(tree):
    if isinstance(node, ast.Import):
      found += [alias.name for alias in node.names]
    elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
      found += [f"{node.module}.{alias.name}" for alias in node.names]
  return found


def _edges() -> list[tuple[str, str, str]]:
  edges = []
  for part, folder in _SOURCES.items():
    for path in sorted(folder.glob("*.py")):
      for module in _imports(path):
        target = _part_of(module)
        if target is not None and target != part:
          shown = path.relative_to(_ROOT) if path.is_relative_to(_ROOT) else path
          edges.append((part, target, f"{shown} imports {module}"))
  return edges


def test_every_source_folder_is_ranked():
  parts = {
    p.name for p in (_ROOT / "fqi_mujoco").iterdir() if p.is_dir() and p.name != "__pycache__"
  }
  assert parts == set(_SOURCES) - {"tasks", "models"}


def test_imports_point_down_only():
  upward = [why for part, target, why in _edges() if _RANKS[target] >= _RANKS[part]]
  assert upward == []


def test_the_check_catches_an_upward_import(tmp_path, monkeypatch):
  # The rule can fail: a storage module that imported the application would be reported.
  bad = tmp_path / "storage"
  bad.mkdir()
  (bad / "oops.py").write_text("from fqi_mujoco.app import cli\n")
  monkeypatch.setitem(_SOURCES, "storage", bad)
  upward = [why for part, target, why in _edges() if _RANKS[target] >= _RANKS[part]]
  assert upward and "oops.py imports fqi_mujoco.app.cli" in upward[0]


@pytest.mark.parametrize("module", ["algorithm", "storage"])
def test_solver_and_files_know_no_domain(module):
  # The solver works on any dm_control task: it must not import ours.
  edges = [why for part, target, why in _edges() if part == module and target == "tasks"]
  assert edges == []


def test_lazy_imports_are_lazy():
  # The command line's start-up imports no renderer, plotting, scipy or suite domain: each
  # is imported where it is used (filming, figures, the bench, a suite task).
  code = (
    "import sys, fqi_mujoco.app.commands, fqi_mujoco.tasks\n"
    "heavy = ['mediapy', 'matplotlib', 'scipy', 'dm_control.suite', 'ray']\n"
    "print(sorted(m for m in heavy if m in sys.modules))\n"
  )
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
  assert result.stdout.strip() == "[]"
