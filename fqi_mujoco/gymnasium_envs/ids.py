"""Gymnasium ids of the registered problems (each problem's `gym_id`), registered when
Gymnasium loads.

`import fqi_mujoco` installs an import hook, not Gymnasium: the ids are registered the
moment Gymnasium is imported (or at once, if it already was), so
`gymnasium.make("fqi_mujoco/TwoLinkArm-v0")` works after `import fqi_mujoco`, while the
command line, which never imports Gymnasium, pays nothing for it. A problem registered
later (`problems.register`) gets its id then. Without Gymnasium installed
(`pip install -e '.[gym]'`), nothing happens.

Gymnasium 1.x reads no plug-in entry points (its `gymnasium.envs` group was removed), so
`import gymnasium` alone cannot register them;
`gymnasium.make("fqi_mujoco:fqi_mujoco/CartpoleBalance-v0")` (the module, a colon, then the
id) imports this package first, which does.
"""

import importlib.abc
import importlib.machinery
import importlib.util
import sys
from types import ModuleType
from typing import Any

__all__ = ["install", "ids"]


def ids() -> dict[str, tuple[str, str]]:
  """id -> (domain, task) of every registered problem that has a Gymnasium id."""
  from fqi_mujoco import problems  # noqa: PLC0415  # Not at `import fqi_mujoco`: heavy.

  return {p.gym_id: (p.domain, p.task) for p in problems.registered() if p.gym_id}


def _register_one(gymnasium: Any, env_id: str, domain: str, task: str) -> None:
  if env_id not in gymnasium.envs.registry:
    gymnasium.register(
      id=env_id,
      entry_point="fqi_mujoco.gymnasium_envs.wrapper:DmControlEnv",
      kwargs={"domain": domain, "task": task},
    )


def _register(gymnasium: Any) -> None:
  from fqi_mujoco import problems  # noqa: PLC0415

  for env_id, (domain, task) in ids().items():
    _register_one(gymnasium, env_id, domain, task)
  problems.on_register(
    lambda p: _register_one(gymnasium, p.gym_id, p.domain, p.task) if p.gym_id else None
  )


class _RegisteringLoader(importlib.abc.Loader):
  def __init__(self, loader: importlib.abc.Loader):
    self._loader = loader

  def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
    return self._loader.create_module(spec)

  def exec_module(self, module: ModuleType) -> None:
    # The real loader from here on, so that resource readers and reloads find it.
    module.__loader__ = self._loader
    if module.__spec__ is not None:
      module.__spec__.loader = self._loader
    self._loader.exec_module(module)
    _register(module)


class _AfterGymnasium(importlib.abc.MetaPathFinder):
  """Finds gymnasium as the other finders do, and registers the ids once it has loaded."""

  def find_spec(self, name: str, path: Any = None, target: Any = None) -> Any:
    if name != "gymnasium":
      return None
    sys.meta_path.remove(self)  # Once: the real finders find it now.
    spec = importlib.util.find_spec(name)
    if spec is not None and spec.loader is not None:
      spec.loader = _RegisteringLoader(spec.loader)
    return spec


def install() -> None:
  """Registers the ids now if Gymnasium is loaded, else when it is first imported."""
  if "gymnasium" in sys.modules:
    _register(sys.modules["gymnasium"])
  elif not any(isinstance(f, _AfterGymnasium) for f in sys.meta_path):
    sys.meta_path.insert(0, _AfterGymnasium())
