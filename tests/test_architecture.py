"""The package's layers: every import points down, no module imports itself back, and no
module grows past a few hundred lines; the solver never imports a domain.

The site's Development page (docs/development.md) shows the same ranks. Read from the
source with `ast`, recursing into every folder, so an import inside a function, or under
TYPE_CHECKING, counts as much as one at the top.
"""

import ast
import pathlib
import subprocess
import sys

import pytest

_ROOT = pathlib.Path(__file__).resolve().parents[1]
_PACKAGE = _ROOT / "fqi_mujoco"
# Rank of each part; a module may import its own part or a part of strictly lower rank.
_RANKS = {
  "errors": 0,
  "deprecation": 0,  # The old paths of moved modules, for one release.
  "validation": 0,  # The checks of a given count or number, written once.
  "interrupts": 0,  # Signal handlers' exceptions, raised only where Python can take them.
  "models": 0,
  "algorithm": 1,
  "tasks": 1,  # The domains: ordinary dm_control code, apart from the solver.
  "storage": 2,
  "rendering": 3,
  "problems": 4,  # The one home of a task.
  "runner": 4,  # Grids of cells, local or on Ray: knows no task.
  "gymnasium_envs": 5,  # The tasks as Gymnasium environments.
  "controllers": 6,  # The learned entry trains through the Gymnasium environments.
  "scoring": 7,  # A controller scored by a problem's protocol: what every study does.
  "studies": 8,
  "cli": 9,
  "face": 10,  # fqi_mujoco/__init__.py: imports every part (lazily); none imports it.
}
_TOP_MODULES = ("errors", "deprecation", "validation", "interrupts")  # At the package's top.
_SOURCES = {
  **{part: _PACKAGE / part for part in _RANKS if (_PACKAGE / part).is_dir()},
  "tasks": _ROOT / "tasks",
  "models": _ROOT / "models",
}
_MAX_LINES = 400
# The package's face (fqi_mujoco/__init__.py) imports its names lazily, on first use: the
# one arrow allowed to point up.
_FACE = _PACKAGE / "__init__.py"


def _module_of(path: pathlib.Path) -> str:
  """The dotted module name of a source file (tasks/ and models/ install under ours)."""
  for part in ("tasks", "models"):
    if path.is_relative_to(_ROOT / part):
      rest = path.relative_to(_ROOT / part).with_suffix("").parts
      return ".".join(["fqi_mujoco", part, *rest]).removesuffix(".__init__")
  for part, folder in _SOURCES.items():  # A folder of the test's own, standing for a part.
    if path.is_relative_to(folder) and not folder.is_relative_to(_PACKAGE):
      rest = path.relative_to(folder).with_suffix("").parts
      return ".".join(["fqi_mujoco", part, *rest]).removesuffix(".__init__")
  rest = path.relative_to(_ROOT).with_suffix("").parts
  return ".".join(rest).removesuffix(".__init__")


def _part_of(module: str) -> str | None:
  """The part a dotted module name of ours belongs to, or None for third-party code."""
  names = module.split(".")
  if names[0] != "fqi_mujoco":
    return None
  if len(names) == 1:
    return "face"  # `from fqi_mujoco import X` of a name that is not a module of ours.
  if names[1] in _TOP_MODULES:
    return names[1]
  return names[1] if names[1] in _RANKS else None


def _known_modules() -> set[str]:
  top = {f"fqi_mujoco.{p.stem}" for p in _PACKAGE.glob("*.py") if p.stem != "__init__"}
  return top | {_module_of(p) for folder in _SOURCES.values() for p in folder.rglob("*.py")}


def _imports(path: pathlib.Path, known: set[str]) -> list[str]:
  """The modules of ours the file imports: `from a import b` is a.b where b is a module."""
  tree = ast.parse(path.read_text())
  found = []
  for node in ast.walk(tree):
    if isinstance(node, ast.Import):
      found += [alias.name for alias in node.names]
    elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
      for alias in node.names:
        dotted = f"{node.module}.{alias.name}"
        found.append(dotted if dotted in known else node.module)
  return found


def _sources() -> list[tuple[str, pathlib.Path]]:
  return [(part, p) for part, folder in _SOURCES.items() for p in sorted(folder.rglob("*.py"))]


def _edges() -> list[tuple[str, str, str]]:
  known = _known_modules()
  edges = []
  for part, path in _sources():
    for module in _imports(path, known):
      target = _part_of(module)
      if target is not None and target != part:
        shown = path.relative_to(_ROOT) if path.is_relative_to(_ROOT) else path
        edges.append((part, target, f"{shown} imports {module}"))
  return edges


def test_every_source_folder_is_ranked():
  parts = {p.name for p in _PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"}
  assert parts == set(_SOURCES) - {"tasks", "models"}
  assert parts <= set(_RANKS)


def test_no_part_imports_the_face(tmp_path, monkeypatch):
  # The face is above every part: a module that imported a name from it would close a
  # circle through the lazy face (this check can fail: a module of the test's own).
  assert [why for part, target, why in _edges() if target == "face"] == []
  bad = tmp_path / "controllers"
  bad.mkdir()
  (bad / "oops.py").write_text("from fqi_mujoco import __version__\n")
  monkeypatch.setitem(_SOURCES, "controllers", bad)
  assert any("oops.py imports fqi_mujoco" in why for _, t, why in _edges() if t == "face")


def test_imports_point_down_only():
  upward = [why for part, target, why in _edges() if _RANKS[target] >= _RANKS[part]]
  assert upward == []


def test_the_check_catches_an_upward_import(tmp_path, monkeypatch):
  # The rule can fail: a storage module that imported the command line would be reported.
  bad = tmp_path / "storage"
  bad.mkdir()
  (bad / "oops.py").write_text("from fqi_mujoco.cli import main\n")
  monkeypatch.setitem(_SOURCES, "storage", bad)
  upward = [why for part, target, why in _edges() if _RANKS[target] >= _RANKS[part]]
  assert upward and "oops.py imports fqi_mujoco.cli.main" in upward[0]


def _graph() -> dict[str, set[str]]:
  known = _known_modules()
  graph: dict[str, set[str]] = {}
  for _, path in _sources():
    if path == _FACE:
      continue
    mine = _module_of(path)
    graph[mine] = {m for m in _imports(path, known) if m in known and m != mine}
  return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
  """Every strongly connected set of two or more modules (Tarjan's algorithm)."""
  index: dict[str, int] = {}
  low: dict[str, int] = {}
  stack: list[str] = []
  on: set[str] = set()
  found: list[list[str]] = []

  def visit(v: str) -> None:
    index[v] = low[v] = len(index)
    stack.append(v)
    on.add(v)
    for w in graph.get(v, ()):
      if w not in index:
        visit(w)
        low[v] = min(low[v], low[w])
      elif w in on:
        low[v] = min(low[v], index[w])
    if low[v] == index[v]:
      component = []
      while True:
        w = stack.pop()
        on.discard(w)
        component.append(w)
        if w == v:
          break
      if len(component) > 1:
        found.append(sorted(component))

  for v in sorted(graph):
    if v not in index:
      visit(v)
  return found


def test_no_module_imports_itself_back():
  # A package's __init__ that re-exports its modules is an arrow into the package; a module
  # importing its own package's face from inside would close a circle, and is reported.
  graph = _graph()
  for package in [m for m in graph if (_PACKAGE / pathlib.Path(*m.split(".")[1:])).is_dir()]:
    for module, targets in graph.items():
      if module.startswith(f"{package}.") and package in targets:
        graph[module] = targets - {package} | {t for t in graph[package] if t != module}
  assert _circles(graph) == []


def test_the_circle_check_can_fail():
  assert _circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_module_is_longer_than_a_few_hundred_lines():
  long = {
    str(p.relative_to(_ROOT)): n
    for _, p in _sources()
    if (n := len(p.read_text().splitlines())) > _MAX_LINES
  }
  assert long == {}


@pytest.mark.parametrize("module", ["algorithm", "storage"])
def test_solver_and_files_know_no_domain(module):
  # The solver works on any dm_control task: it must not import ours.
  edges = [why for part, target, why in _edges() if part == module and target == "tasks"]
  assert edges == []


def _heavy_loaded(setup: str, heavy: list[str]) -> list[str]:
  """Which of the heavy modules a fresh interpreter holds after running `setup`."""
  code = f"import sys\n{setup}\nprint(sorted(m for m in {heavy!r} if m in sys.modules))\n"
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
  return ast.literal_eval(result.stdout.strip())


def test_lazy_imports_are_lazy():
  # The command line's start-up imports no renderer, plotting, scipy or suite domain: each
  # is imported where it is used (filming, figures, the bench, a suite task).
  setup = (
    "import fqi_mujoco.cli.subcommands as m, fqi_mujoco.tasks\n"
    "[m.subcommand(c) for c in m.SUBCOMMANDS]"
  )
  heavy = ["mediapy", "matplotlib", "scipy", "dm_control.suite", "ray"]
  assert _heavy_loaded(setup, heavy) == []


@pytest.mark.parametrize(
  "argv, never",
  [
    (["--version"], ["fqi_mujoco.studies", "scipy", "matplotlib"]),
    (["--help"], ["fqi_mujoco.studies", "scipy", "matplotlib"]),
    (["solve", "--help"], ["fqi_mujoco.studies.benchmark", "fqi_mujoco.studies.tuning", "scipy"]),
    (
      ["reproduce", "--help"],
      ["fqi_mujoco.studies.benchmark", "fqi_mujoco.studies.tuning", "scipy.stats", "rliable"],
    ),
  ],
  ids=" ".join,
)
def test_a_command_imports_only_what_it_runs(argv, never):
  # The console entry as a user types it: start-up, then the parser of that command only.
  setup = (
    "import contextlib, io\nfrom fqi_mujoco.cli import main\n"
    "with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):\n"
    f"  main.main({argv!r})"
  )
  assert _heavy_loaded(setup, never) == []


def test_the_parser_imports_no_statistics():
  # Building every subcommand's parser (what `reproduce`, `--help` and `--version` do)
  # imports no statistics: scipy.stats alone took about a second of each command's start.
  setup = "from fqi_mujoco.cli import main\nmain.build_parser()"
  assert _heavy_loaded(setup, ["scipy.stats", "rliable", "pandas", "matplotlib"]) == []
