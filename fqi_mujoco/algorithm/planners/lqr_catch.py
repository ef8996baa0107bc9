"""An LQR that catches the plant near the goal, where a sampling planner lets it fall.

A swing-up planner brings the acrobot up but does not hold it: its roll-outs' noise and
its short horizon make it wander off the upright and swing up again (the planners' page
shows the per-second rewards). A linear regulator about the goal holds it for good once
the state is in the regulator's basin; the classic swing-up controllers hand over so
(Spong, "The swing up control problem for the acrobot", 1995; Real AI Gym's double
pendulum controllers combine a swing-up and an LQR the same way).

The hand-over needs the basin, and a saturating LQR's basin is no level set of its
cost-to-go: on acrobot a state at x' P x = 48 falls while others at 270 are held. So the
catch asks the model instead: at each control step it runs the clipped LQR on its own
copy of the nominal model from the observed state for `horizon` control steps, and takes
over when that run ends inside the LQR's linear region, INSIDE of the largest ellipsoid
{e' P e <= c} on which no control saturates (c = min_i b_i^2 / (k_i P^-1 k_i'), k_i the
gain's rows, b_i the nearer bound): there the regulator is the linear one its Riccati
solution is for, whose cost-to-go falls at every step. Otherwise the planner acts. The
check costs at most `horizon` x n_substeps physics steps a control step: it stops once the
run is inside, since it stays inside from there.
"""

from typing import Any

import mujoco
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm import lqr, state
from fqi_mujoco.algorithm.angles import wrap_angle
from fqi_mujoco.errors import ValidationError

__all__ = ["INSIDE", "LqrCatch", "lqr_catch"]

# Of the unsaturated ellipsoid's level: the margin for the model's nonlinearity, within
# which the linearisation's decrease of the cost-to-go holds on acrobot's model.
INSIDE = 0.5


class LqrCatch:
  """u = clip(-K e, low, high) about the goal, applied where its run on the model ends in
  the linear region (the module docstring).

  Args:
    model: an MjModel the catch owns (the entry's copy of the nominal model).
    goal_state: (D,) the equilibrium; angles: the state's entries wrapped to [-pi, pi).
    gain: (nu, D) K; cost_to_go: (D, D) P (`lqr.discrete_lqr_gain`).
    low, high: (nu,) the control bounds.
    n_substeps: physics steps per control period.
    horizon: control steps of the check's run, >= 1.

  Raises:
    ValidationError: a zero control outside (low, high): the regulator about the goal
      has no linear region.
  """

  def __init__(
    self,
    model: mujoco.MjModel,
    goal_state: np.ndarray,
    angles: tuple[int, ...],
    gain: np.ndarray,
    cost_to_go: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    *,
    n_substeps: int,
    horizon: int,
  ):
    self.horizon = validation.integer("horizon", horizon, low=1, note="control steps")
    self.n_substeps = validation.integer("n_substeps", n_substeps, low=1)
    self.model, self.data = model, mujoco.MjData(model)
    self.goal_state = np.asarray(goal_state, dtype=float)
    self.angles = tuple(angles)
    self.gain, self.cost_to_go = np.asarray(gain), np.asarray(cost_to_go)
    self.low, self.high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    bound = np.minimum(-self.low, self.high)
    if not (bound > 0).all():
      raise ValidationError(
        f"low and high must hold the zero control inside, got {self.low} and {self.high}"
      )
    spread = np.einsum("id,de,ie->i", self.gain, np.linalg.inv(self.cost_to_go), self.gain)
    # The largest level of e' P e on which every |k_i e| <= b_i (the support of an ellipsoid).
    self.linear_level = float((bound**2 / spread).min())

  @property
  def physics_steps_per_check(self) -> int:
    return self.horizon * self.n_substeps

  def error(self, x: np.ndarray) -> np.ndarray:
    """(D,) x - goal, its angles wrapped to [-pi, pi)."""
    e = np.asarray(x, dtype=float) - self.goal_state
    for i in self.angles:
      e[i] = wrap_angle(e[i])
    return e

  def action(self, x: np.ndarray) -> np.ndarray:
    """(nu,) the clipped LQR control at (D,) x."""
    return self._action_of(self.error(x))

  def value(self, x: np.ndarray) -> float:
    """e' P e, the LQR's cost-to-go at (D,) x."""
    return self._value_of(self.error(x))

  def _action_of(self, e: np.ndarray) -> np.ndarray:
    return np.clip(-self.gain @ e, self.low, self.high)

  def _value_of(self, e: np.ndarray) -> float:
    return float(e @ self.cost_to_go @ e)

  def captures(self, x: np.ndarray) -> bool:
    """Whether the clipped LQR, run on the model from (D,) x over the horizon, ends with
    e' P e at most INSIDE x `linear_level`.

    The run stops early once it is there: inside it the regulator lowers e' P e at every
    step (the margin INSIDE is for; the tests check it on acrobot), so the state stays
    inside to the horizon's end. `captures_slowly` runs the whole horizon, the reference.
    """
    level = INSIDE * self.linear_level
    now = np.asarray(x, dtype=float)
    # Each state's control and cost-to-go from one error (`action` and `value` make it
    # twice): the real-time agent pays for this check on its planner's cores every step.
    e = self.error(now)
    if self._value_of(e) <= level:
      return True
    mujoco.mj_resetData(self.model, self.data)
    state.set_state(self.model, self.data, now)
    for _ in range(self.horizon):
      self.data.ctrl[:] = self._action_of(e)
      mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
      e = self.error(state.get_state(self.model, self.data))
      if self._value_of(e) <= level:
        return True
    return False

  def captures_slowly(self, x: np.ndarray) -> bool:
    """`captures` the obvious way: the whole horizon, then the verdict at its end."""
    mujoco.mj_resetData(self.model, self.data)
    state.set_state(self.model, self.data, np.asarray(x, dtype=float))
    now = np.asarray(x, dtype=float)
    for _ in range(self.horizon):
      self.data.ctrl[:] = self.action(now)
      mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
      now = state.get_state(self.model, self.data)
    return bool(self.value(now) <= INSIDE * self.linear_level)


def lqr_catch(
  model: Any,
  goal_state: np.ndarray,
  angles: tuple[int, ...],
  q: np.ndarray,
  r: np.ndarray,
  low: np.ndarray,
  high: np.ndarray,
  *,
  n_substeps: int,
  horizon: int,
) -> LqrCatch:
  """The catch of the LQR with weights (D, D) q and (nu, nu) r, linearised about the goal.

  Raises:
    ValidationError: the linearised system has no stabilising LQR solution.
  """
  raw = state.raw_model(model)
  a, b = lqr.linearize(raw, goal_state, np.zeros(raw.nu), n_substeps=n_substeps)
  gain, cost_to_go = lqr.discrete_lqr_gain(a, b, q, r)
  return LqrCatch(
    raw, goal_state, angles, gain, cost_to_go, low, high, n_substeps=n_substeps, horizon=horizon
  )
