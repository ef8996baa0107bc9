"""JSON files, written atomically."""

import json
import os
import pathlib
from typing import Any

from fqi_mujoco.storage.atomic import atomic_path

__all__ = ["write_json"]


def write_json(path: str | os.PathLike[str], payload: Any) -> pathlib.Path:
  """Writes payload as indented JSON atomically (temporary file, then rename).

  Raises:
    ValueError: payload holds a NaN or an infinity, which JSON cannot represent.
  """
  text = json.dumps(payload, indent=1, allow_nan=False) + "\n"
  with atomic_path(path) as tmp:
    tmp.write_text(text)
  return pathlib.Path(path)
