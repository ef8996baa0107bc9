"""The one check of a given count or number: what it lets through, what it refuses, and the
message it builds from its bounds; and that the package has no hand-written copy left."""

import ast
import pathlib

import numpy as np
import pytest

from fqi_mujoco import validation
from fqi_mujoco.errors import ValidationError

_PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "fqi_mujoco"


@pytest.mark.parametrize(
  ("value", "bounds", "message"),
  [
    (0, {"low": 1}, "episodes must be a positive integer, got 0"),
    (True, {"low": 1}, "episodes must be a positive integer, got True"),
    (2.0, {"low": 1}, "episodes must be a positive integer, got 2.0"),
    ("3", {}, "episodes must be an integer, got '3'"),
    (-1, {"low": 0}, "episodes must be an integer >= 0, got -1"),
    (7, {"low": 2, "high": 6}, "episodes must be an integer from 2 to 6, got 7"),
    (9, {"high": 8}, "episodes must be an integer <= 8, got 9"),
    (4, {"low": 3, "odd": True}, "episodes must be an odd integer >= 3, got 4"),
    (0, {"low": 1, "note": "physics steps"}, r"episodes must be a positive integer \(physics"),
  ],
)
def test_integer_refuses_by_name_and_rule(value, bounds, message):
  with pytest.raises(ValidationError, match=f"^{message}"):
    validation.integer("episodes", value, **bounds)


def test_integer_gives_back_a_plain_int():
  got = validation.integer("n", np.int64(5), low=1, high=5, odd=True)
  assert got == 5 and type(got) is int  # JSON can hold it.
  assert validation.integer("n", 0, low=0) == 0


@pytest.mark.parametrize(
  ("value", "bounds", "message"),
  [
    (-1, {"low": 0}, "w must be a number >= 0, got -1"),
    (False, {}, "w must be a number, got False"),
    (np.bool_(True), {}, "w must be a number, got "),
    ("1", {}, "w must be a number, got '1'"),
    (1.5, {"low": 0, "high": 1}, "w must be a number from 0 to 1, got 1.5"),
    (0, {"above": 0, "unit": "seconds"}, "w must be a number of seconds > 0, got 0"),
    (float("inf"), {"low": 0, "finite": True}, "w must be a finite number >= 0, got inf"),
    (float("nan"), {"low": 0}, "w must be a number >= 0, got nan"),
    (2, {"high": 1}, "w must be a number <= 1, got 2"),
  ],
)
def test_number_refuses_by_name_and_rule(value, bounds, message):
  with pytest.raises(ValidationError, match=f"^{message}"):
    validation.number("w", value, **bounds)


def test_number_gives_back_the_value_as_given():
  # An int stays an int, so a settings report (and a result's key) reads as before.
  assert type(validation.number("w", 1, low=0)) is int
  assert validation.number("w", np.float32(0.5), low=0, high=1) == np.float32(0.5)
  assert validation.number("w", float("inf"), low=0) == float("inf")


def _hand_written_count_checks(tree: ast.AST) -> list[int]:
  """Lines of `isinstance(x, bool) or not isinstance(x, int...)`: the copy this module ends."""
  found = []
  for node in ast.walk(tree):
    if isinstance(node, ast.BoolOp) and isinstance(node.op, ast.Or) and len(node.values) >= 2:
      first, second = node.values[0], node.values[1]
      is_bool = (
        isinstance(first, ast.Call)
        and getattr(first.func, "id", None) == "isinstance"
        and ast.unparse(first.args[1]) == "bool"
      )
      not_int = (
        isinstance(second, ast.UnaryOp)
        and isinstance(second.op, ast.Not)
        and isinstance(second.operand, ast.Call)
        and getattr(second.operand.func, "id", None) == "isinstance"
      )
      if is_bool and not_int:
        found.append(node.lineno)
  return found


def test_no_module_writes_the_check_by_hand(tmp_path):
  found = {
    str(p.relative_to(_PACKAGE)): lines
    for p in sorted(_PACKAGE.rglob("*.py"))
    if p.name != "validation.py" and (lines := _hand_written_count_checks(ast.parse(p.read_text())))
  }
  assert found == {}
  # The finder can fail: a copy of the old check is found.
  old = "def f(n):\n  if isinstance(n, bool) or not isinstance(n, int) or n < 1:\n    pass\n"
  assert _hand_written_count_checks(ast.parse(old)) == [2]
