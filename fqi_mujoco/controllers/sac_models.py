"""SAC's saved models: a trained policy beside its record, found again by its settings.

A model is `PATH.zip` (Stable-Baselines3's format) beside `PATH.json`, its record: the
settings that decide it, the training's wall seconds and its learning curve. A model is
reused only where its record's settings are the entry's (a problem's settings reduced to
its task: the partition does not decide a learned policy), and a folder of models trained
elsewhere (a tuning sweep's, named by their setting) is searched for one.
"""

import dataclasses
import json
import pathlib
import shutil
from typing import Any

import numpy as np

from fqi_mujoco.storage import json_file
from fqi_mujoco.storage.atomic import atomic_path

__all__ = ["Curve", "ModelStore", "task_of"]

_CURVE_POINTS = 200  # The learning curve's stored episodes, at most (evenly thinned).


@dataclasses.dataclass(frozen=True)
class Curve:
  """The learning curve: each training episode's return, against the environment steps."""

  steps: list[int]
  returns: list[float]

  def thinned(self, points: int = _CURVE_POINTS) -> "Curve":
    if len(self.steps) <= points:
      return self
    keep = np.unique(np.linspace(0, len(self.steps) - 1, points).round().astype(int))
    return Curve([self.steps[i] for i in keep], [self.returns[i] for i in keep])


def task_of(problem_settings: dict[str, Any]) -> dict[str, Any]:
  """Of a problem's settings, what its training sees: the task (not the partition)."""
  return {k: problem_settings.get(k) for k in ("domain", "task", "task_kwargs")}


def _decisive(settings: Any) -> Any:
  """A record's settings reduced to what decides the model (a full problem to its task)."""
  if not isinstance(settings, dict) or not isinstance(settings.get("problem"), dict):
    return settings
  return {**settings, "problem": task_of(settings["problem"])}


class ModelStore:
  """Where one entry's model of one task is kept, and the settings it must have been
  trained with.

  Args:
    path: the model's file, `.zip`; its record is the `.json` beside it.
    settings: what decides the model (`SoftActorCritic.settings`).
    suffix: the file-name ending of a model of the same task in another folder.
  """

  def __init__(self, path: pathlib.Path, settings: dict[str, Any], suffix: str):
    self.path, self.settings, self.suffix = path, settings, suffix

  def record(self, path: pathlib.Path | None = None) -> dict[str, Any] | None:
    """The record of the model at path (default this one's), if a model and a record
    with these settings are saved there."""
    path = self.path if path is None else path
    record_path = path.with_suffix(".json")
    if not (record_path.is_file() and path.is_file()):
      return None
    try:
      record = json.loads(record_path.read_text())
    except ValueError:
      return None
    if not isinstance(record, dict) or _decisive(record.get("settings")) != self.settings:
      return None
    return record

  def adopt(self, folder: pathlib.Path) -> bool:
    """Copies here a model of `folder` trained with these settings (any `*SUFFIX` there
    whose record matches); whether one was found."""
    for candidate in sorted(folder.glob(f"*{self.suffix}")):
      if self.record(candidate) is None:
        continue
      self.path.parent.mkdir(parents=True, exist_ok=True)
      # The record last: a model is only reused where its record is.
      for source in (candidate, candidate.with_suffix(".json")):
        with atomic_path(self.path.with_suffix(source.suffix)) as tmp:
          shutil.copyfile(source, tmp)
      return True
    return False

  def load(self) -> tuple[Any, Curve, float] | None:
    """(the policy, its learning curve, its training's seconds), or None where no model
    with these settings is saved."""
    record = self.record()
    if record is None:
      return None
    from stable_baselines3 import SAC  # noqa: PLC0415  # The optional extra.

    policy = SAC.load(self.path, device="cpu")
    curve = Curve(record["curve"]["steps"], record["curve"]["returns"])
    return policy, curve, float(record["train_seconds"])

  def save(self, model: Any, curve: Curve, train_seconds: float | None) -> None:
    """Writes the model, then its record (so a record always has its model)."""
    self.path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(self.path) as tmp:
      model.save(tmp)  # tmp ends in .zip, so Stable-Baselines3 writes to it as named.
    record = {
      "settings": self.settings,
      "train_seconds": train_seconds,
      "curve": dataclasses.asdict(curve.thinned()),
    }
    json_file.write_json(self.path.with_suffix(".json"), record)

  def files(self) -> list[pathlib.Path]:
    """The model and its record."""
    return [self.path, self.path.with_suffix(".json")]
