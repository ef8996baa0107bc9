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

Two rules any task can use without a kind of its own:
- `reward`: the task's own reward is at least `reward` at every control step of the final
  stretch (the rewards the run received, so the rule is the task's, whatever it rewards);
- `condition`: a function of the (T, D) states and the environment that returns a (T,)
  bool array: `Success("condition", condition=my_rule)`. It must be a module-level
  function, so that it pickles (a Ray worker scores with it) and its name and module say
  which rule a result was scored by.
"""

from collections.abc import Callable
import dataclasses
import hashlib
import inspect
from typing import Any

import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm.angles import wrap_angle
from fqi_mujoco.errors import ValidationError

__all__ = ["Success"]


@dataclasses.dataclass(frozen=True)
class Success:
  """A success rule (see the module docstring).

  Attributes:
    kind: "goal_box", "upright", "pole_and_rails", "reward" or "condition".
    final_s: the final stretch it must hold over, s.
    angle_deg: the angle bound of `upright` and `pole_and_rails`.
    pole, cart: the joints the rule reads (hinge and slider names).
    reward: the least reward of each final control step, for `reward`.
    condition: for `condition`, a module-level function (states (T, D), env) -> (T,) bool.
  """

  kind: str
  final_s: float = 1.0
  angle_deg: float = 0.0
  pole: str = ""
  cart: str = ""
  reward: float | None = None
  condition: Callable[[np.ndarray, Any], np.ndarray] | None = None

  def __post_init__(self) -> None:
    if self.kind not in _KINDS:
      raise ValidationError(f"success kind must be one of {tuple(_KINDS)}, got {self.kind!r}")
    validation.number("success final_s", self.final_s, low=0, finite=True, unit="seconds")
    if (self.kind == "reward") != (self.reward is not None):
      raise ValidationError(
        f"success reward must be given for the kind 'reward', and only for it; got kind "
        f"{self.kind!r} with reward {self.reward!r}"
      )
    if self.reward is not None:
      validation.number("success reward", self.reward, finite=True)
    if (self.kind == "condition") != (self.condition is not None):
      raise ValidationError(
        f"success condition must be given for the kind 'condition', and only for it; got "
        f"kind {self.kind!r} with condition {self.condition!r:.60}"
      )
    if self.condition is not None:
      name = getattr(self.condition, "__qualname__", "")
      if not callable(self.condition) or not name or "<" in name:
        raise ValidationError(
          f"success condition must be a module-level function (states, env) -> bool "
          f"array, got {self.condition!r:.60}"
        )

  def description(self) -> str:
    """The rule in words, as results record it (a condition by its name and source's hash,
    so that a result scored by an edited rule is not taken for one scored by the old)."""
    return _KINDS[self.kind].describe(self, f"for the whole final {self.final_s:g} s")

  def mask(self, states: np.ndarray, env: Any) -> np.ndarray:
    """(T,) bool: the rule's condition at each of the (T, D) states of env's physics (not
    for `reward`, whose condition is on the rewards: `holds`).

    Raises:
      ValidationError: the kind `reward`, or a condition that returns no (T,) bool array.
    """
    return _KINDS[self.kind].mask(self, states, env)

  def holds(self, states: np.ndarray, env: Any, *, rewards: np.ndarray | None = None) -> bool:
    """Whether the condition holds at each of the final `final_s` of the run's (T + 1, D)
    states (the final state and the `final_s / Ts` before it), or, for `reward`, at each
    of the final `final_s / Ts` of its (T,) rewards.

    Raises:
      ValidationError: `reward` without the run's rewards.
    """
    final = int(round(self.final_s / env.control_timestep()))
    if self.kind == "reward":
      if rewards is None:
        raise ValidationError("success kind 'reward' needs the run's rewards")
      tail = np.asarray(rewards, dtype=float)[-final:] if final else np.zeros(0)
      assert self.reward is not None
      return bool(len(rewards) >= final and (tail >= self.reward).all())
    return bool(self.mask(states[-(final + 1) :], env).all())


def _joint_qpos(env: Any, states: np.ndarray, joint: str) -> np.ndarray:
  model = env.physics.model
  return states[:, model.jnt_qposadr[model.joint(joint).id]]


def _goal_box(rule: Success, states: np.ndarray, env: Any) -> np.ndarray:
  del rule
  return np.asarray(env.task.in_goal(states), dtype=bool)


def _upright(rule: Success, states: np.ndarray, env: Any) -> np.ndarray:
  return np.cos(_joint_qpos(env, states, rule.pole)) >= np.cos(np.deg2rad(rule.angle_deg))


def _pole_and_rails(rule: Success, states: np.ndarray, env: Any) -> np.ndarray:
  wrapped = wrap_angle(_joint_qpos(env, states, rule.pole))
  cart = env.physics.model.joint(rule.cart).id
  low, high = env.physics.model.jnt_range[cart]
  x = _joint_qpos(env, states, rule.cart)
  return (np.abs(wrapped) <= np.deg2rad(rule.angle_deg)) & (x >= low) & (x <= high)


def _on_rewards(rule: Success, states: np.ndarray, env: Any) -> np.ndarray:
  del rule, states, env
  raise ValidationError("success kind 'reward' holds on a run's rewards, not its states")


def _condition(rule: Success, states: np.ndarray, env: Any) -> np.ndarray:
  assert rule.condition is not None
  out = np.asarray(rule.condition(states, env))
  if out.shape != (len(states),) or out.dtype != bool:
    raise ValidationError(
      f"success condition {rule.condition.__qualname__} must return a ({len(states)},) "
      f"bool array for {len(states)} states, got {out.dtype} of shape {out.shape}"
    )
  return out


def _condition_words(rule: Success, held: str) -> str:
  assert rule.condition is not None
  where = f"{rule.condition.__module__}.{rule.condition.__qualname__}"
  try:
    source = inspect.getsource(rule.condition)
  except (OSError, TypeError):
    source = ""
  return f"{where}(states) {held} (source {hashlib.sha256(source.encode()).hexdigest()[:16]})"


@dataclasses.dataclass(frozen=True)
class _Kind:
  """What one kind of rule says (given the words of its final stretch) and what it checks
  of a run's states."""

  describe: Callable[[Success, str], str]
  mask: Callable[[Success, np.ndarray, Any], np.ndarray]


# Each kind's words and check, in one place.
_KINDS: dict[str, _Kind] = {
  "goal_box": _Kind(lambda rule, held: f"in the goal box {held}", _goal_box),
  "upright": _Kind(
    lambda rule, held: f"cos({rule.pole}) >= cos({rule.angle_deg:g} deg) {held}", _upright
  ),
  "pole_and_rails": _Kind(
    lambda rule, held: (
      f"|{rule.pole}| <= {rule.angle_deg:g} deg and {rule.cart} within its rails {held}"
    ),
    _pole_and_rails,
  ),
  "reward": _Kind(lambda rule, held: f"the task's reward >= {rule.reward:g} {held}", _on_rewards),
  "condition": _Kind(_condition_words, _condition),
}
