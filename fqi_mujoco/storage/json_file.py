"""JSON files, written atomically."""

import json
import os
import pathlib
from typing import Any

from fqi_mujoco.storage.atomic import write_text

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


def write_json(path: str | os.PathLike[str], payload: Any) -> pathlib.Path:
  """Writes payload as indented JSON atomically (temporary file, then rename).

  Raises:
    ValueError: payload holds a NaN or an infinity, which JSON cannot represent.
  """
  return write_text(path, json.dumps(payload, indent=1, allow_nan=False) + "\n")
