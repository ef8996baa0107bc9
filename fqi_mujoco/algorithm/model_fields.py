"""The fields of a compiled MuJoCo model that decide its dynamics, and how two models differ.

Used to fingerprint a saved solution, and to find tasks that change the model from one
episode to the next (a state the partition of (qpos, qvel) cannot see).
"""

from typing import Any

import numpy as np

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

# MjModel fields that only change what a picture looks like, never the dynamics.
_RENDERING_ONLY_PREFIXES = (
  "cam_",
  "light_",
  "mat_",
  "tex_",
  "skin_",
  "name_",
  "names",
  "key_",
  "text_",
  "paths",
  "vis",
  "stat",
  "signature",
)
_RENDERING_ONLY_SUFFIXES = (
  "_rgba",
  "_group",
  "_matid",
  "_texid",
  "_castshadow",
  "_pathadr",
  "texcoord",
  "texcoordadr",
  "texcoordnum",
)
_RENDERING_ONLY = ("tendon_width",)


def dynamics_fields(model: Any) -> list[tuple[str, Any]]:
  """(name, value) of every MjModel field and option that can change the dynamics, sorted.

  Everything but what only changes pictures: cameras, lights, materials, textures, skins,
  colours, groups, names, keyframes, text and visual settings.
  """
  fields = []
  for name in sorted(dir(model)):
    if (
      name.startswith("_")
      or name.startswith(_RENDERING_ONLY_PREFIXES)
      or name.endswith(_RENDERING_ONLY_SUFFIXES)
      or name in _RENDERING_ONLY
      or name == "opt"
    ):
      continue
    value = getattr(model, name)
    if isinstance(value, (np.ndarray, int, float)) and not isinstance(value, bool):
      fields.append((name, np.array(value)))  # A copy: a snapshot, not a view.
  for name in sorted(dir(model.opt)):
    value = getattr(model.opt, name)
    if not name.startswith("_") and isinstance(value, (np.ndarray, int, float)):
      fields.append((f"opt.{name}", np.array(value)))
  return fields


def changed_fields(before: list[tuple[str, Any]], after: list[tuple[str, Any]]) -> list[str]:
  """Names of the fields whose values differ between two `dynamics_fields` snapshots."""
  b, a = dict(before), dict(after)
  return sorted(
    name
    for name in b.keys() | a.keys()
    if name not in a
    or name not in b
    or not np.array_equal(np.asarray(b[name]), np.asarray(a[name]))
  )
