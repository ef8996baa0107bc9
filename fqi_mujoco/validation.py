"""The checks every layer makes of a count or a number it is given, written once.

A count is an `int` (or a numpy integer) and never a `bool`: Python's `True` is an `int`,
but `episodes=True` is a slip, not one episode. A number is any real that is not a `bool`.
Each check raises `ValidationError` with one message built from its bounds, naming the
argument, the rule and the value given, as `mujoco.rollout` words its own:

    >>> integer("episodes", 0, low=1)
    Traceback (most recent call last):
    ...
    fqi_mujoco.errors.ValidationError: episodes must be a positive integer, got 0
"""

import math
import numbers

import numpy as np

from fqi_mujoco.errors import ValidationError

__all__ = ["discount", "integer", "number"]


def integer(
  name: str,
  value: object,
  *,
  low: int | None = None,
  high: int | None = None,
  odd: bool = False,
  note: str = "",
) -> int:
  """`value` as an `int`, checked to be a whole number in [low, high].

  Args:
    name: the argument's name, as the caller wrote it (the message's first word).
    value: what was given.
    low, high: inclusive bounds; None for none.
    odd: the value must also be odd.
    note: what it counts, or why the rule, shown in brackets after it ("physics steps").

  Returns:
    The value as a plain `int` (a numpy integer converted), so it serialises as JSON.

  Raises:
    ValidationError: not an integer, a bool, out of bounds or even where odd is asked.
  """
  if isinstance(value, np.integer):
    value = int(value)
  kind = "an odd integer" if odd else "an integer"
  if low == 1 and high is None and not odd:
    rule = "a positive integer"
  elif low is not None and high is not None:
    rule = f"{kind} from {low} to {high}"
  elif low is not None:
    rule = f"{kind} >= {low}"
  elif high is not None:
    rule = f"{kind} <= {high}"
  else:
    rule = kind
  shown = f" ({note})" if note else ""
  wrong = ValidationError(f"{name} must be {rule}{shown}, got {value!r}")
  if not isinstance(value, int) or isinstance(value, bool):
    raise wrong
  if (low is not None and value < low) or (high is not None and value > high):
    raise wrong
  if odd and value % 2 == 0:
    raise wrong
  return value


def number(
  name: str,
  value: object,
  *,
  low: float | None = None,
  high: float | None = None,
  above: float | None = None,
  finite: bool = False,
  unit: str = "",
) -> float:
  """`value` checked to be a real number in [low, high] (and > above, and finite if asked).

  Args:
    name: the argument's name, as the caller wrote it.
    value: what was given.
    low, high: inclusive bounds; None for none.
    above: an exclusive lower bound; None for none.
    finite: refuse inf and nan (a bound already refuses nan).
    unit: what it measures ("seconds"), named in the rule.

  Returns:
    The value as given, not converted: an `int` stays an `int`, so a settings report
    (and a result's key made from it) reads the same as before the check.

  Raises:
    ValidationError: not a real number, a bool, out of bounds, or not finite where asked.
  """
  kind = f"a number of {unit}" if unit else "a number"
  if finite:
    kind = kind.replace("a number", "a finite number")
  if low is not None and high is not None:
    rule = f"{kind} from {low:g} to {high:g}"
  elif above is not None and high is not None:
    rule = f"{kind} > {above:g} and <= {high:g}"
  elif above is not None:
    rule = f"{kind} > {above:g}"
  elif low is not None:
    rule = f"{kind} >= {low:g}"
  elif high is not None:
    rule = f"{kind} <= {high:g}"
  else:
    rule = kind
  wrong = ValidationError(f"{name} must be {rule}, got {value!r}")
  if not isinstance(value, numbers.Real) or isinstance(value, (bool, np.bool_)):
    raise wrong
  x = float(value)  # For the comparisons only; `value` goes back as given.
  ok = (
    (low is None or x >= low)
    and (high is None or x <= high)
    and (above is None or x > above)
    and (not finite or math.isfinite(x))
  )
  if not ok:
    raise wrong
  return value  # type: ignore[return-value]  # A Real as given: an int stays an int.


def discount(name: str, value: object) -> float:
  """`value` checked to be a discount in [0, 1), as a float: the open upper bound is what
  makes Algorithm 1's mapping a contraction (Prop. 1) and 1 / (1 - gamma) finite.

  Raises:
    ValidationError: not a real number, negative, or not below 1.
  """
  gamma = float(number(name, value, low=0))
  if not gamma < 1.0:
    raise ValidationError(f"{name} must satisfy 0 <= {name} < 1, got {gamma}")
  return gamma
