"""What counts as a success on a problem, written before any result is seen.

A rule holds when its condition holds at every control step of the run's final second
(the final state and the `final_s / Ts` states before it). The registry (`problems`)
gives each problem its rule:

- `goal_box` (the paper's arm): in the task's goal box (|angle| within 5 degrees, |velocity|
  within 0.1 rad/s per joint, eq. 14's box);
- `upright` (pendulum swingup): the pole within the suite's cosine bound of upright,
  cos(angle) >= cos(30 degrees), the bound inside which the task rewards 1;
- `pole_and_rails` (cartpole): the pole within `angle_deg` (12) degrees of upright and the
  cart within its rails (the slider joint's range).
"""

import dataclasses
from typing import Any

import numpy as np

from fqi_mujoco.errors import ValidationError

__all__ = ["Success"]

_KINDS = ("goal_box", "upright", "pole_and_rails")


@dataclasses.dataclass(frozen=True)
class Success:
  """A success rule (see the module docstring).

  Attributes:
    kind: "goal_box", "upright" or "pole_and_rails".
    final_s: the final stretch it must hold over, s.
    angle_deg: the angle bound of `upright` and `pole_and_rails`.
    pole, cart: the joints the rule reads (hinge and slider names).
  """

  kind: str
  final_s: float = 1.0
  angle_deg: float = 0.0
  pole: str = ""
  cart: str = ""

  def __post_init__(self) -> None:
    if self.kind not in _KINDS:
      raise ValidationError(f"success kind must be one of {_KINDS}, got {self.kind!r}")

  def description(self) -> str:
    held = f"for the whole final {self.final_s:g} s"
    if self.kind == "goal_box":
      return f"in the goal box {held}"
    if self.kind == "upright":
      return f"cos({self.pole}) >= cos({self.angle_deg:g} deg) {held}"
    return f"|{self.pole}| <= {self.angle_deg:g} deg and {self.cart} within its rails {held}"

  def mask(self, states: np.ndarray, env: Any) -> np.ndarray:
    """(T,) bool: the rule's condition at each of the (T, D) states of env's physics."""
    if self.kind == "goal_box":
      return np.asarray(env.task.in_goal(states), dtype=bool)
    model = env.physics.model
    pole = states[:, model.jnt_qposadr[model.joint(self.pole).id]]
    bound = np.deg2rad(self.angle_deg)
    if self.kind == "upright":
      return np.cos(pole) >= np.cos(bound)
    wrapped = (pole + np.pi) % (2 * np.pi) - np.pi
    cart = model.joint(self.cart).id
    low, high = model.jnt_range[cart]
    x = states[:, model.jnt_qposadr[cart]]
    return (np.abs(wrapped) <= bound) & (x >= low) & (x <= high)

  def holds(self, states: np.ndarray, env: Any) -> bool:
    """Whether the condition holds at each of the final `final_s` of the run's states."""
    final = int(round(self.final_s / env.control_timestep()))
    return bool(self.mask(states[-(final + 1) :], env).all())
