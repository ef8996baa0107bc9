"""An entry as the command line writes it: "mpc[noise=0.1,budget=1000]", and lists of them.

The text is parsed here once, at the edge; `entries.entry` turns it into an `Entry`, and
the studies pass that object on.
"""

import ast
import re
from typing import Any

from fqi_mujoco.errors import ValidationError

__all__ = ["file_name", "join_settings", "split_names", "split_settings"]


def file_name(name: str) -> str:
  """The entry's name as a file name: runs of other than [A-Za-z0-9_.-] become one "_"
  (a user's `package.module:factory` has a colon)."""
  return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


_SETTINGS = re.compile(r"^(?P<base>[^\[\]]+)\[(?P<settings>[^\[\]]*)\]$")


def split_settings(name: str) -> tuple[str, tuple[tuple[str, Any], ...]]:
  """("mpc", (("horizon_s", 2), ("noise", 0.25))) of "mpc[horizon_s=2,noise=0.25]"; a
  name without brackets has no settings.

  Raises:
    ValidationError: brackets that are not one trailing [key=value,...], a key that is
      not a Python name, or a key given twice.
  """
  if "[" not in name and "]" not in name:
    return name, ()
  found = _SETTINGS.match(name)
  if found is None:
    raise ValidationError(
      f"controllers: {name!r} is not NAME[key=value,...] (one pair of brackets, at the end)"
    )
  pairs: dict[str, Any] = {}
  for item in _top_level(found["settings"], _VALUE_BRACKETS):
    key, equals, text = (part.strip() for part in item.partition("="))
    if not equals or not key.isidentifier():
      raise ValidationError(f"controllers: {name!r} has {item!r}, which is not key=value")
    if key in pairs:
      raise ValidationError(f"controllers: {name!r} gives {key!r} twice")
    try:
      pairs[key] = ast.literal_eval(text)
    except (ValueError, SyntaxError):
      pairs[key] = text  # A bare word: a string (cost=reward).
  return found["base"], tuple(pairs.items())


def _value_text(value: Any) -> str:
  """A value as the command line writes it: bare, for a string that reads back as itself
  ("fqi"), else its literal (0.5, (1, 2), and '0.5' for the string "0.5")."""
  if isinstance(value, str):
    try:
      if split_settings(f"x[k={value}]")[1] == (("k", value),):
        return value
    except ValidationError:
      pass  # Brackets or commas of its own: quoted.
  return repr(value)


def join_settings(base: str, settings: tuple[tuple[str, Any], ...]) -> str:
  """The name split_settings reads back as (base, settings): "mpc[terminal=fqi,noise=0.1]"
  of ("mpc", (("terminal", "fqi"), ("noise", 0.1))); the base alone without settings."""
  if not settings:
    return base
  return f"{base}[{','.join(f'{k}={_value_text(v)}' for k, v in settings)}]"


def _top_level(text: str, pairs: dict[str, int]) -> list[str]:
  """The comma-separated items of text; a comma inside a pair of `pairs`' brackets
  (opening +1, closing -1) does not split one."""
  items, depth, current = [], 0, ""
  for char in text:
    depth += pairs.get(char, 0)
    if char == "," and depth == 0:
      items.append(current)
      current = ""
    else:
      current += char
  return [*items, current]


_VALUE_BRACKETS = {"(": 1, ")": -1, "{": 1, "}": -1}  # A tuple's or a dict's commas.


def split_names(text: str) -> list[str]:
  """The entries of a comma-separated list whose settings hold commas of their own:
  "lqr,mpc[horizon_s=2,noise=0.25]" -> ["lqr", "mpc[horizon_s=2,noise=0.25]"]."""
  return [name for name in _top_level(text, {"[": 1, "]": -1}) if name]
