"""The cross-entropy method as a receding-horizon planner, as MuJoCo MPC's `cross_entropy`.

Rubinstein, "Optimization of Computer Simulation Models with Rare Events" (1997); as a
planner, Botev et al., "The Cross-Entropy Method for Optimization" (2013), and MuJoCo MPC's
planner of that name. It keeps a mean plan of H control steps and a standard deviation per
knot and actuator. At each control step, from the current state: draw K plans, the mean
plus Gaussian noise of that deviation on the knots, interpolated to every step
(`control_spline`); roll them out; the `elite_fraction` cheapest are the elites. The mean
becomes the elites' mean plan, and the deviation the elites' deviation of their knot noise,
no less than `min_noise`. Apply the mean's first control, and shift the mean one control
step on for the next replan; the deviation is kept, so the search narrows where the plan
is sure and widens again (up to its floor) where it is not.
"""

import dataclasses

import mujoco
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm.planners import control_spline, planning
from fqi_mujoco.algorithm.planners.planning import Cost
from fqi_mujoco.algorithm.planners.rollouts import Rollouts
from fqi_mujoco.errors import ValidationError

__all__ = ["CrossEntropyPlanner", "CrossEntropySettings"]


@dataclasses.dataclass(frozen=True)
class CrossEntropySettings:
  """The cross-entropy planner's settings, taken by the planner as they are.

  Attributes:
    samples: K, roll-outs per iteration (the mean plan itself is the first).
    noise: the deviation a reset starts from, a fraction of each control's range.
    min_noise: the deviation's floor, a fraction of each control's range.
    elite_fraction: the fraction of the K roll-outs that are elites (at least 1).
    knots: the noise spline's knots over the horizon (2 to H).
    spline: the knots' interpolation, "zero", "linear" or "cubic".
    iterations: updates of the mean and deviation per control step.
    seed: the generator's seed (`reset` restarts it).
  """

  samples: int = 32
  noise: float = 0.1
  min_noise: float = 0.01
  elite_fraction: float = 0.1
  knots: int = 4
  spline: str = "linear"
  iterations: int = 1
  seed: int = 0


class CrossEntropyPlanner:
  """A receding-horizon cross-entropy planner.

  Args:
    model: the planner's own MjModel (whose state is (qpos, qvel)).
    cost: the running cost (`planning.Cost`).
    low, high: (nu,) the control bounds.
    n_substeps: physics steps per control step.
    horizon: H, control steps per roll-out.
    terminal: a cost of each roll-out's last state (`planning.Terminal`), None for none.
    settings: the rest (`CrossEntropySettings`).
    threads: roll-out threads (default the usable cores).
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
    settings: CrossEntropySettings = CrossEntropySettings(),
    terminal: planning.Terminal | None = None,
    threads: int | None = None,
  ):
    samples, noise, min_noise = settings.samples, settings.noise, settings.min_noise
    elite_fraction, knots, spline = settings.elite_fraction, settings.knots, settings.spline
    iterations, seed = settings.iterations, settings.seed
    samples = validation.integer("samples", samples, low=1)
    horizon = validation.integer("horizon", horizon, low=1)
    n_substeps = validation.integer("n_substeps", n_substeps, low=1)
    iterations = validation.integer("iterations", iterations, low=1)
    validation.number("noise", noise, low=0)
    validation.number("min_noise", min_noise, low=0)
    validation.number("elite_fraction", elite_fraction, low=1e-9, high=1.0)
    if samples < 2:
      raise ValidationError(f"samples must be at least 2 (the mean and a variant), got {samples}")
    knots = validation.integer("knots", knots, low=2, high=max(2, horizon))
    if spline not in control_spline.ORDERS:
      raise ValidationError(f"spline must be one of {list(control_spline.ORDERS)}, got {spline!r}")
    self.cost, self.terminal = cost, terminal
    self.low, self.high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    self.samples, self.horizon, self.knots, self.spline = samples, horizon, knots, spline
    self.noise, self.min_noise, self.iterations, self.seed = noise, min_noise, iterations, seed
    self.elites = max(1, int(round(elite_fraction * samples)))
    self.rollouts = Rollouts(model, n_substeps=n_substeps, threads=threads)
    self.reset()

  @property
  def physics_steps_per_plan(self) -> int:
    """The physics steps one `plan` simulates: iterations x K x H x substeps."""
    return self.iterations * self.samples * self.horizon * self.rollouts.n_substeps

  def reset(self) -> None:
    """A zero mean plan (clipped), the starting deviation and a restarted generator."""
    self.rng = np.random.default_rng(self.seed)
    self.mean = np.clip(np.zeros((self.horizon, len(self.low))), self.low, self.high)
    self.deviation = np.full((self.knots, len(self.low)), self.noise) * (self.high - self.low)

  def iterate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One update from state x: (candidates (K, H, nu), their costs (K,), the elites'
    indices), with the mean and deviation updated."""
    draws = self.rng.standard_normal((self.samples, self.knots, len(self.low))) * self.deviation
    draws[0] = 0.0  # The mean itself is a candidate.
    candidates = np.clip(
      self.mean[None] + control_spline.interpolate(draws, self.horizon, self.spline),
      self.low,
      self.high,
    )
    x = np.asarray(x, dtype=float)
    costs = planning.plan_costs(
      self.cost, x, candidates, self.rollouts.run(x, candidates), self.terminal
    )
    elites = np.argsort(costs, kind="stable")[: self.elites]
    self.mean = candidates[elites].mean(axis=0)
    floor = self.min_noise * (self.high - self.low)
    self.deviation = np.maximum(draws[elites].std(axis=0), floor)
    return candidates, costs, elites

  def plan(self, x: np.ndarray) -> np.ndarray:
    """The mean plan's first control after the iterations from state x; the mean moves
    one control step on."""
    first = self.whole_plan(x).controls[0].copy()
    self.advance(1)
    return first

  def whole_plan(self, x: np.ndarray) -> planning.Plan:
    """The mean plan after the iterations from state x, whole."""
    for _ in range(self.iterations):
      self.iterate(x)
    return planning.Plan(self.mean.copy(), self.low, self.high)

  def advance(self, steps: int) -> None:
    """The mean plan `steps` control steps on, as the next replan's warm start."""
    self.mean = control_spline.shifted(self.mean, steps)

  def close(self) -> None:
    self.rollouts.close()
