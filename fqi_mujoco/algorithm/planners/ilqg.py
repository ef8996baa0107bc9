"""iLQG as a receding-horizon planner, as MuJoCo MPC's gradient-based planner.

Todorov and Li, "A generalized iterative LQG method for locally-optimal feedback control
of constrained nonlinear stochastic systems" (ACC 2005); the regularised backward pass and
the line search as in Tassa, Erez and Todorov, "Synthesis and stabilization of complex
behaviors through online trajectory optimization" (IROS 2012), the planner MuJoCo MPC
calls iLQG. Each replan, from the current state x:

1. the warm start: the previous plan of H controls, shifted one control step on, rolled
   out from x (the nominal trajectory);
2. the transition's Jacobians along it by batched central differences
   (`finite_differences.transition_jacobians`), and the running cost's gradient and
   Hessian likewise;
3. the backward pass (`backward_pass`): a Riccati recursion on the local quadratic model,
   regularised by mu on the value's Hessian (Tassa 2012, eq. 10), raised until every
   Q_uu is positive definite;
4. a line search over step sizes alpha, all rolled out at once, each with its feedback:
   u_t = clip(u_t + alpha k_t + K_t (x_t - xbar_t)); the cheapest that improves on the
   nominal is the new plan (with none, the nominal is kept and mu is raised for the
   replan's next iteration; each replan starts again from the smallest mu).

The running cost's Hessian in (x, u) is projected onto the positive semidefinite matrices
(its negative eigenvalues set to zero; `convex_part`), as a Gauss-Newton Hessian of MuJoCo
MPC's residual costs is by construction: a cost like 1 - cos(angle) is concave past a
quarter turn, and its curvature there drives the value's Hessian negative over the
horizon until no regularisation keeps Q_uu positive (the pendulum hanging down).
A cost of wrapped angle errors is differentiated on its own side of the wrap
(`finite_differences.inside_wrap`), or iLQG never leaves a state whose error is exactly
-pi. The controls are clipped to the bounds in the forward pass (the "clamping" of
Tassa et al. 2014, not their box-constrained QP). Between replans (`replan_every` > 1),
the plan's feedback gains act on the observed state. The running cost is taken at the
state a control is applied in, cost(x_t, u_t, x_t), as DDP writes it, with
cost(x_H, 0, x_H) at the horizon's end.
"""

import dataclasses

import mujoco
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm.planners import control_spline, finite_differences, planning
from fqi_mujoco.algorithm.planners.finite_differences import AngleWrap
from fqi_mujoco.algorithm.planners.planning import Cost
from fqi_mujoco.algorithm.planners.rollouts import Rollouts
from fqi_mujoco.errors import ValidationError

__all__ = ["ILQG", "ILQGSettings", "backward_pass"]

MU_MIN, MU_MAX, MU_FACTOR = 1e-6, 1e10, 10.0


def backward_pass(
  a: np.ndarray,
  b: np.ndarray,
  lx: np.ndarray,
  lu: np.ndarray,
  lxx: np.ndarray,
  luu: np.ndarray,
  lux: np.ndarray,
  vx: np.ndarray,
  vxx: np.ndarray,
  *,
  mu: float = 0.0,
) -> tuple[np.ndarray, np.ndarray] | None:
  """The regularised Riccati recursion of iLQG (Tassa et al. 2012, eqs. 5-11).

  Args:
    a, b: (H, D, D) and (H, D, nu), the transition's Jacobians at each step.
    lx, lu, lxx, luu, lux: the running cost's gradient (H, D), (H, nu) and Hessian
      (H, D, D), (H, nu, nu), (H, nu, D) at each step.
    vx, vxx: (D,), (D, D) the final cost's gradient and Hessian.
    mu: the regularisation added to the value's Hessian in Q_uu and Q_ux.

  Returns:
    (k (H, nu), K (H, nu, D)): the open-loop step and the feedback gains,
    du_t = k_t + K_t dx_t; None when some Q_uu is not positive definite at this mu.
  """
  h, d = lx.shape
  nu = lu.shape[1]
  k_open, k_gain = np.empty((h, nu)), np.empty((h, nu, d))
  regularise = mu * np.eye(d)
  for t in range(h - 1, -1, -1):
    at, bt = a[t], b[t]
    qx = lx[t] + at.T @ vx
    qu = lu[t] + bt.T @ vx
    qxx = lxx[t] + at.T @ vxx @ at
    v_reg = vxx + regularise
    quu = luu[t] + bt.T @ v_reg @ bt
    qux = lux[t] + bt.T @ v_reg @ at
    quu = (quu + quu.T) / 2
    try:
      np.linalg.cholesky(quu)
    except np.linalg.LinAlgError:
      return None
    k_open[t] = -np.linalg.solve(quu, qu)
    k_gain[t] = -np.linalg.solve(quu, qux)
    kt, gt = k_open[t], k_gain[t]
    vx = qx + gt.T @ quu @ kt + gt.T @ qu + qux.T @ kt
    vxx = qxx + gt.T @ quu @ gt + gt.T @ qux + qux.T @ gt
    vxx = (vxx + vxx.T) / 2
  return k_open, k_gain


def convex_part(
  lxx: np.ndarray, luu: np.ndarray, lux: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """The (x, u) Hessians [[lxx, lux^T], [lux, luu]] (H, D + nu, D + nu) with their negative
  eigenvalues set to zero, split back into lxx, luu, lux."""
  d = lxx.shape[1]
  joint = np.block([[lxx, np.swapaxes(lux, 1, 2)], [lux, luu]])
  values, vectors = np.linalg.eigh(joint)
  joint = np.einsum("hij,hj,hkj->hik", vectors, np.maximum(values, 0.0), vectors)
  return joint[:, :d, :d], joint[:, d:, d:], joint[:, d:, :d]


@dataclasses.dataclass(frozen=True)
class ILQGSettings:
  """iLQG's settings, taken by the planner as they are.

  Attributes:
    iterations: iLQG iterations per replan.
    replan_every: control steps between replans; the feedback gains act in between.
    step_sizes: the line search's alphas, all tried at once.
  """

  iterations: int = 1
  replan_every: int = 1
  step_sizes: tuple[float, ...] = (1.0, 0.5, 0.25, 0.1, 0.03, 0.01, 0.001, 0.0)


class ILQG:
  """A receding-horizon iLQG planner.

  Args:
    model: the planner's own MjModel (whose state is (qpos, qvel)).
    cost: the running cost (`planning.Cost`), taken as cost(x, u, x).
    low, high: (nu,) the control bounds.
    n_substeps: physics steps per control step.
    horizon: H, control steps.
    settings: the rest (`ILQGSettings`).
    threads: roll-out threads (default the usable cores).
    wrap: the angles `cost` wraps (`finite_differences.AngleWrap`), None for none.
  """

  def __init__(
    self,
    model: mujoco.MjModel,
    cost: Cost,
    low: np.ndarray,
    high: np.ndarray,
    *,
    n_substeps: int,
    horizon: int,
    settings: ILQGSettings = ILQGSettings(),
    threads: int | None = None,
    wrap: AngleWrap | None = None,
  ):
    iterations, replan_every = settings.iterations, settings.replan_every
    step_sizes = settings.step_sizes
    horizon = validation.integer("horizon", horizon, low=1)
    n_substeps = validation.integer("n_substeps", n_substeps, low=1)
    iterations = validation.integer("iterations", iterations, low=1)
    replan_every = validation.integer("replan_every", replan_every, low=1)
    if not step_sizes:
      raise ValidationError(f"step_sizes must hold at least one number, got {step_sizes!r}")
    for size in step_sizes:
      validation.number("step_sizes: each", size, low=0, high=1)
    self.cost, self.wrap = cost, wrap
    self.low, self.high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    self.horizon, self.iterations, self.replan_every = horizon, iterations, replan_every
    self.step_sizes = np.asarray(step_sizes, dtype=float)
    self.rollouts = Rollouts(model, n_substeps=n_substeps, threads=threads)
    self.dim = int(model.nq + model.nv)
    self.reset()

  @property
  def physics_steps_per_plan(self) -> int:
    """The physics steps one replan simulates at most: the nominal roll-out, then per
    iteration the differences (2 (D + nu) per step) and the line search (one roll-out per
    alpha); fewer when its iterations stop early, converged."""
    per_iteration = 2 * (self.dim + len(self.low)) + len(self.step_sizes)
    return self.horizon * self.rollouts.n_substeps * (1 + self.iterations * per_iteration)

  def reset(self) -> None:
    """A zero plan (clipped to the bounds), no gains, the smallest regularisation."""
    self.controls = np.clip(np.zeros((self.horizon, len(self.low))), self.low, self.high)
    self.states: np.ndarray | None = None
    self.gains = np.zeros((self.horizon, len(self.low), self.dim))
    self.mu = MU_MIN
    self._since_replan = 0

  def state_cost(self, states: np.ndarray, controls: np.ndarray) -> np.ndarray:
    """(n,) the running cost where each control is applied: cost(x, u, x)."""
    return self.cost(states, controls, states)

  def total_costs(self, states: np.ndarray, controls: np.ndarray) -> np.ndarray:
    """(L,) the cost of (L, H + 1, D) trajectories under (L, H, nu) controls, with the
    final state's cost at zero control."""
    n, h, nu = controls.shape
    running = self.state_cost(states[:, :h].reshape(n * h, -1), controls.reshape(n * h, nu))
    final = self.state_cost(states[:, h], np.zeros((n, nu)))
    total = running.reshape(n, h).sum(axis=1) + final
    return np.where(np.isfinite(total), total, np.inf)

  def nominal(self, x: np.ndarray) -> np.ndarray:
    """(H + 1, D) the plan's open-loop trajectory from x."""
    after = self.rollouts.run(x, self.controls[None])[0]
    return np.concatenate([x[None], after])

  def forward(self, x: np.ndarray, k_open: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The line search's trajectories (L, H + 1, D) and controls (L, H, nu), each alpha's
    with the feedback on its own deviation from the nominal, one control step at a time."""
    assert self.states is not None
    n = len(self.step_sizes)
    states = np.empty((n, self.horizon + 1, self.dim))
    controls = np.empty((n, self.horizon, len(self.low)))
    states[:, 0] = x
    for t in range(self.horizon):
      deviation = states[:, t] - self.states[t]
      u = self.controls[t] + self.step_sizes[:, None] * k_open[t] + deviation @ self.gains[t].T
      controls[:, t] = np.clip(u, self.low, self.high)
      states[:, t + 1] = self.rollouts.run(states[:, t], controls[:, t, None])[:, 0]
    return states, controls

  def iterate(self, x: np.ndarray) -> bool:
    """One iLQG iteration from the nominal trajectory; whether it improved the plan."""
    assert self.states is not None
    xs, us = self.states[:-1], self.controls
    a, b = finite_differences.transition_jacobians(self.rollouts, xs, us)
    lx, lu, lxx, luu, lux = finite_differences.cost_derivatives(
      self.state_cost, xs, us, wrap=self.wrap
    )
    lxx, luu, lux = convex_part(lxx, luu, lux)
    zero = np.zeros((1, len(self.low)))
    fx, _, fxx, fuu, fux = finite_differences.cost_derivatives(
      self.state_cost, self.states[-1:], zero, wrap=self.wrap
    )
    fxx = convex_part(fxx, fuu, fux)[0]
    gains = None
    while gains is None and self.mu <= MU_MAX:
      gains = backward_pass(a, b, lx, lu, lxx, luu, lux, fx[0], fxx[0], mu=self.mu)
      if gains is None:
        self.mu = max(self.mu * MU_FACTOR, MU_MIN)
    if gains is None:
      self.mu = MU_MAX
      return False
    k_open, self.gains = gains
    states, controls = self.forward(x, k_open)
    costs = self.total_costs(states, controls)
    best = int(np.argmin(costs))
    before = self.total_costs(self.states[None], self.controls[None])[0]
    if not costs[best] < before:  # No step improves (the plan is locally optimal here).
      self.mu = min(self.mu * MU_FACTOR, MU_MAX)
      return False
    self.mu = max(self.mu / MU_FACTOR, MU_MIN)
    self.states, self.controls = states[best], controls[best]
    return True

  def replan(self, x: np.ndarray) -> None:
    """The warm-started plan's nominal from x, then up to `iterations` iterations, from
    the smallest regularisation (each replan's local model is a new one); they stop at
    the first that does not improve the plan, which has converged there."""
    self.states = self.nominal(x)
    self.mu = MU_MIN
    for _ in range(self.iterations):
      if not self.iterate(x):
        break
    self._since_replan = 0

  def plan(self, x: np.ndarray) -> np.ndarray:
    """The control at state x: a replan every `replan_every` steps (its first control),
    and between them the plan's control with its feedback on the observed state."""
    x = np.asarray(x, dtype=float)
    if self.states is None or self._since_replan >= self.replan_every:
      self.replan(x)
    t = self._since_replan
    assert self.states is not None
    u = np.clip(self.controls[t] + self.gains[t] @ (x - self.states[t]), self.low, self.high)
    self._since_replan += 1
    if self._since_replan >= self.replan_every:  # The next call replans: shift the plan.
      self.controls = control_spline.shifted(self.controls, self._since_replan)
      self.gains = control_spline.shifted(self.gains, self._since_replan)
    return u

  def whole_plan(self, x: np.ndarray) -> planning.Plan:
    """A replan from state x, whole: its controls, the nominal states and the gains."""
    self.replan(np.asarray(x, dtype=float))
    assert self.states is not None
    return planning.Plan(
      self.controls.copy(), self.low, self.high, self.states.copy(), self.gains.copy()
    )

  def advance(self, steps: int) -> None:
    """The plan and its gains `steps` control steps on, as the next replan's warm start."""
    self.controls = control_spline.shifted(self.controls, steps)
    self.gains = control_spline.shifted(self.gains, steps)

  def close(self) -> None:
    self.rollouts.close()
