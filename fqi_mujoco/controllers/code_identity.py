"""What code an entry runs: the part of a cell's key that says which code computed it.

An entry's results are decided by its own code as well as by its settings. Its code is
every module it reaches through its imports that is not part of the installed environment
(the standard library and site-packages): the entry's module, the helpers beside it, a
package of the user's own, an editable install's sources. `user_sources(module)` finds
them by reading the imports of each such module (statically, so that an import inside a
function, run only at the first control step, counts too), and hashes every one; a module
in a package brings every .py file of its top-level package, since a package's modules
import one another in ways a reader of the imports may miss (`importlib` by name).

This project's own code, and the libraries it runs on, key every cell of every command
(`storage.provenance.code`, which the cell runner stores beside each result), so they
are not followed here.

An import by a computed name (`importlib.import_module(name)`) cannot be read; a module
reached only so is not part of the key. The docs say so.
"""

import ast
import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import pathlib
import site
import sys
import sysconfig

from fqi_mujoco.storage import provenance

__all__ = ["user_sources"]

_OWN_PACKAGE = "fqi_mujoco"


@functools.cache
def _installed_roots() -> tuple[pathlib.Path, ...]:
  """The folders of the installed environment: the standard library and site-packages."""
  paths = sysconfig.get_paths()
  roots = {paths[k] for k in ("stdlib", "platstdlib", "purelib", "platlib") if k in paths}
  roots.update(site.getsitepackages() if hasattr(site, "getsitepackages") else ())
  roots.add(site.getusersitepackages())
  for prefix in {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix}:
    roots.add(os.path.join(prefix, "lib"))
  return tuple(pathlib.Path(r).resolve() for r in roots if r)


def _installed(path: pathlib.Path) -> bool:
  return any(path.is_relative_to(root) for root in _installed_roots())


def _is_own(path: pathlib.Path) -> bool:
  return any(path.is_relative_to(folder) for folder in provenance.own_folders())


def _origin(name: str) -> pathlib.Path | None:
  """The source file of module `name` (a package's __init__.py), without importing it;
  None for a built-in, a frozen or a namespace module, or one that cannot be found."""
  module = sys.modules.get(name)
  if module is not None:
    spec = getattr(module, "__spec__", None)
    file = getattr(module, "__file__", None) or (spec.origin if spec is not None else None)
  else:
    parent, _, leaf = name.rpartition(".")
    if parent:
      folders = getattr(sys.modules.get(parent), "__path__", None)
      if folders is None:
        origin = _origin(parent)
        if origin is None or origin.name != "__init__.py":
          return None
        folders = [str(origin.parent)]
      spec = importlib.machinery.PathFinder.find_spec(leaf, list(folders))
    else:
      try:
        spec = importlib.util.find_spec(name)  # A top-level name imports nothing.
      except (ImportError, ValueError):
        return None
    file = None if spec is None else spec.origin
  if not file or not str(file).endswith(".py"):
    return None
  path = pathlib.Path(file).resolve()
  return path if path.is_file() else None


def _imported_names(path: pathlib.Path, module: str) -> set[str]:
  """Every module name `path`'s imports name, anywhere in it ("a.b" gives "a" and "a.b";
  `from a import b` also "a.b", which may be a module)."""
  try:
    tree = ast.parse(path.read_bytes(), filename=str(path))
  except (SyntaxError, ValueError):
    return set()  # Its import already said so; nothing more to read.
  package = module if path.name == "__init__.py" else module.rpartition(".")[0]
  names: set[str] = set()
  for node in ast.walk(tree):
    if isinstance(node, ast.Import):
      found = [alias.name for alias in node.names]
    elif isinstance(node, ast.ImportFrom):
      base = node.module or ""
      if node.level:
        parts = package.split(".") if package else []
        up = parts[: len(parts) - (node.level - 1)] if node.level > 1 else parts
        base = ".".join([*up, *([base] if base else [])])
      found = [base, *(f"{base}.{a.name}" if base else a.name for a in node.names)]
    else:
      continue
    for name in found:
      parts = name.split(".")
      names.update(".".join(parts[: i + 1]) for i in range(len(parts)) if parts[0])
  return names


def _package_files(top: str, init: pathlib.Path) -> dict[str, pathlib.Path]:
  """module name -> file of every .py file under the top-level package `top`."""
  root = init.parent
  out = {}
  for path in sorted(root.rglob("*.py")):
    if "__pycache__" in path.parts:
      continue
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
      parts.pop()
    out[".".join([top, *parts])] = path
  return out


def user_sources(module: str) -> dict[str, str]:
  """module name -> SHA-256 of its source, for `module` and every module of the user's own
  it reaches through its imports (see the module docstring); sorted by name.

  A module that is installed (the standard library, site-packages) or this project's own
  is not followed: it is keyed by its distribution's version, or by `provenance.code`.
  """
  found: dict[str, pathlib.Path] = {}
  queue = [module]
  seen: set[str] = set()
  while queue:
    name = queue.pop()
    if name in seen:
      continue
    seen.add(name)
    top = name.split(".")[0]
    path = None if top == _OWN_PACKAGE else _origin(name)
    if path is None or _installed(path) or _is_own(path):
      continue
    top_path = path if "." not in name else _origin(top)
    modules = {name: path}
    if top_path is not None and top_path.name == "__init__.py":
      modules = _package_files(top, top_path)  # The whole package, the module among them.
    for each, file in modules.items():
      if each not in found:
        found[each] = file
        queue.extend(sorted(_imported_names(file, each) - seen))
      seen.add(each)
  return {name: hashlib.sha256(found[name].read_bytes()).hexdigest() for name in sorted(found)}
