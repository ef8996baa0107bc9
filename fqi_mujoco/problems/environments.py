"""One loader for every environment a problem can name: ours, then dm_control's suite."""

from typing import Any

from dm_control.rl import control

from fqi_mujoco import tasks
from fqi_mujoco.errors import ValidationError

__all__ = ["load", "exists"]


def exists(domain: str, task: str) -> bool:
  """Whether (domain, task) is one of ours or one of dm_control's suite."""
  from dm_control import suite  # noqa: PLC0415  # Imports all suite domains: only here.

  if domain in tasks.DOMAINS:
    return task in tasks.task_names(domain)
  return (domain, task) in suite.ALL_TASKS


def load(
  domain: str,
  task: str,
  task_kwargs: dict[str, Any] | None = None,
  environment_kwargs: dict[str, Any] | None = None,
) -> control.Environment:
  """`fqi_mujoco.tasks.load` for our domains, `dm_control.suite.load` for the suite's.

  Raises:
    ValidationError: an unknown domain or task (the message lists the known ones).
  """
  if domain in tasks.DOMAINS:
    return tasks.load(domain, task, task_kwargs=task_kwargs, environment_kwargs=environment_kwargs)
  from dm_control import suite  # noqa: PLC0415

  if (domain, task) not in suite.ALL_TASKS:
    known = sorted({d for d, _ in suite.ALL_TASKS} | set(tasks.DOMAINS))
    if domain in {d for d, _ in suite.ALL_TASKS}:
      names = sorted(t for d, t in suite.ALL_TASKS if d == domain)
      raise ValidationError(f"task of domain {domain!r} must be one of {names}, got {task!r}")
    raise ValidationError(f"domain must be one of {known}, got {domain!r}")
  return suite.load(domain, task, task_kwargs=task_kwargs, environment_kwargs=environment_kwargs)
