"""fqi-mujoco's dm_control domains, loaded like `dm_control.suite.load`."""

from types import ModuleType

from dm_control.rl import control

from fqi_mujoco.errors import ValidationError
from fqi_mujoco.tasks import two_link_arm

__all__ = ["DOMAINS", "load", "register_with_dm_control_suite"]

DOMAINS: dict[str, ModuleType] = {"two_link_arm": two_link_arm}


def _domain(domain_name: str) -> ModuleType:
  if domain_name not in DOMAINS:
    raise ValidationError(f"domain_name must be one of {sorted(DOMAINS)}, got {domain_name!r}")
  return DOMAINS[domain_name]


def task_names(domain_name: str) -> tuple[str, ...]:
  """The task names of a domain, sorted."""
  return tuple(sorted(_domain(domain_name).SUITE))


def load(
  domain_name: str,
  task_name: str,
  task_kwargs: dict | None = None,
  environment_kwargs: dict | None = None,
  visualize_reward: bool = False,
) -> control.Environment:
  """Returns an environment of one of our domains, exactly as `dm_control.suite.load` would.

  Raises:
    ValidationError: unknown domain_name or task_name (the message lists the known ones).
  """
  domain = _domain(domain_name)
  if task_name not in domain.SUITE:
    raise ValidationError(
      f"task_name of domain {domain_name!r} must be one of "
      f"{task_names(domain_name)}, got {task_name!r}"
    )
  task_kwargs = dict(task_kwargs or {})
  if environment_kwargs is not None:
    task_kwargs["environment_kwargs"] = environment_kwargs
  env = domain.SUITE[task_name](**task_kwargs)
  env.task.visualize_reward = visualize_reward
  return env


def register_with_dm_control_suite() -> None:
  """Makes `dm_control.suite.load("two_link_arm", ...)` work. Opt-in; idempotent.

  The suite has no public registry: this adds our domains to its private `_DOMAINS` dict,
  which `suite.load` reads. A test guards that this still works with the installed suite.
  """
  from dm_control import suite  # noqa: PLC0415  # Imports every suite domain: only on opt-in.

  registry = getattr(suite, "_DOMAINS", None)
  if not isinstance(registry, dict):
    raise RuntimeError(
      "dm_control.suite no longer has the private _DOMAINS dict this "
      "registration relies on; use fqi_mujoco.tasks.load instead"
    )
  for name, module in DOMAINS.items():
    existing = registry.get(name)
    if existing is not None and existing is not module:
      raise RuntimeError(f"dm_control.suite already has a different domain named {name!r}")
    registry[name] = module
