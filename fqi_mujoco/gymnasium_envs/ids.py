"""Gymnasium ids of the registered problems (each problem's `gym_id`).

`register()` registers them with Gymnasium, and a problem registered later
(`problems.register`, or an installed package's) gets its id then. Importing
`fqi_mujoco.gymnasium_envs` calls it, and so does `import fqi_mujoco` where Gymnasium is
loaded already. Gymnasium 1.x reads no plug-in entry points (its `gymnasium.envs` group
was removed), so `import gymnasium` alone cannot register them;
`gymnasium.make("fqi_mujoco:fqi_mujoco/CartpoleBalance-v0")` (the module, a colon, then the
id) imports this package first, which does.
"""

from typing import Any

__all__ = ["ids", "register"]

_LISTENING = False  # Whether problems registered from now on get their id.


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


def register() -> None:
  """Registers every registered problem's id with Gymnasium, and each one registered from
  now on as it is registered."""
  global _LISTENING
  import gymnasium  # noqa: PLC0415  # The gym extra: only here.

  from fqi_mujoco import problems  # noqa: PLC0415

  for env_id, (domain, task) in ids().items():
    _register_one(gymnasium, env_id, domain, task)
  if not _LISTENING:
    _LISTENING = True
    problems.on_register(
      lambda p: _register_one(gymnasium, p.gym_id, p.domain, p.task) if p.gym_id else None
    )
