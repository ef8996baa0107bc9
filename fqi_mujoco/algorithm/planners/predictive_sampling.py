"""Predictive sampling (Howell et al., "Predictive Sampling: Real-time Behaviour Synthesis
with MuJoCo", 2022), MuJoCo MPC's simplest planner, on a model the caller owns.

The planner keeps a whole plan of H control steps. At each control step, from the current
state: draw K - 1 variants of the plan, Gaussian noise on a few knots interpolated to every
step (`control_spline`) and added to the plan; roll the plan and the variants out with
`mujoco.rollout` (`rollouts.Rollouts`); score each by its summed running cost; the cheapest
becomes the plan (or, with a temperature, MPPI's cost-weighted average of them all:
Williams et al., "Information Theoretic MPC for Model-Based Reinforcement Learning",
ICRA 2017). Apply its first control, and shift it one control step on: the next replan
starts from the whole plan, so the plan grows finer than the knot spacing over the
replans. The noise's standard deviation is a fraction of each actuator's range, drawn
from the planner's own seeded generator, so the same seed plans the same controls.
"""

import dataclasses

import mujoco
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm.planners import control_spline, planning
from fqi_mujoco.algorithm.planners.planning import Cost
from fqi_mujoco.algorithm.planners.rollouts import Rollouts
from fqi_mujoco.errors import ValidationError

__all__ = ["PredictiveSampler", "SamplingSettings"]


@dataclasses.dataclass(frozen=True)
class SamplingSettings:
  """Predictive sampling's settings, taken by the planner as they are.

  Attributes:
    samples: K, roll-outs per plan (the plan itself is one of them with keep_nominal).
    noise: the noise's standard deviation, a fraction of each control's range.
    knots: the noise spline's knots over the horizon (2 to H).
    spline: the knots' interpolation, "zero", "linear" or "cubic".
    keep_nominal: whether the plan itself is a candidate (else K noisy variants).
    temperature: 0 keeps the cheapest candidate; above 0, MPPI's average of the candidates
      weighted by exp(-(cost - least) / (temperature x (largest - least finite cost))).
    seed: the generator's seed (`reset` restarts it).
  """

  samples: int = 32
  noise: float = 0.05
  knots: int = 4
  spline: str = "linear"
  keep_nominal: bool = True
  temperature: float = 0.0
  seed: int = 0


class PredictiveSampler:
  """A receding-horizon sampling planner.

  Args:
    model: the planner's own MjModel (whose state is (qpos, qvel)).
    cost: the running cost (`planning.Cost`).
    low, high: (nu,) the control bounds.
    n_substeps: physics steps per control step.
    horizon: H, control steps per roll-out.
    terminal: a cost of each roll-out's last state (`planning.Terminal`), None for none.
    settings: the rest (`SamplingSettings`).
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
    settings: SamplingSettings = SamplingSettings(),
    terminal: planning.Terminal | None = None,
    threads: int | None = None,
  ):
    samples, noise, knots, spline = (
      settings.samples,
      settings.noise,
      settings.knots,
      settings.spline,
    )
    keep_nominal, temperature, seed = settings.keep_nominal, settings.temperature, settings.seed
    samples = validation.integer("samples", samples, low=1)
    horizon = validation.integer("horizon", horizon, low=1)
    n_substeps = validation.integer("n_substeps", n_substeps, low=1)
    validation.number("noise", noise, low=0)
    validation.number("temperature", temperature, low=0)
    knots = validation.integer("knots", knots, low=2, high=max(2, horizon))
    if spline not in control_spline.ORDERS:
      raise ValidationError(f"spline must be one of {list(control_spline.ORDERS)}, got {spline!r}")
    if keep_nominal and samples < 2:
      raise ValidationError(f"samples must be at least 2 (the plan and a variant), got {samples}")
    self.cost, self.terminal = cost, terminal
    self.low, self.high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    self.samples, self.horizon, self.noise, self.knots = samples, horizon, noise, knots
    self.spline, self.keep_nominal, self.temperature = spline, keep_nominal, temperature
    self.seed = seed
    self.rollouts = Rollouts(model, n_substeps=n_substeps, threads=threads)
    self.reset()

  @property
  def physics_steps_per_plan(self) -> int:
    """The physics steps one `plan` simulates: K x H x substeps."""
    return self.samples * self.horizon * self.rollouts.n_substeps

  def reset(self) -> None:
    """A zero plan (clipped to the bounds) and a restarted generator."""
    self.rng = np.random.default_rng(self.seed)
    self.nominal = np.clip(np.zeros((self.horizon, len(self.low))), self.low, self.high)
    self._chosen = self.nominal

  def candidates(self) -> np.ndarray:
    """(K, H, nu): the plan first (with keep_nominal), then noisy variants, clipped."""
    noisy = self.samples - 1 if self.keep_nominal else self.samples
    scale = self.noise * (self.high - self.low)
    draws = self.rng.standard_normal((noisy, self.knots, len(self.low))) * scale
    variants = self.nominal[None] + control_spline.interpolate(draws, self.horizon, self.spline)
    if self.keep_nominal:
      variants = np.concatenate([self.nominal[None], variants])
    return np.clip(variants, self.low, self.high)

  def costs(self, x: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """(K,) the summed running cost of each candidate's roll-out from (D,) state x."""
    x = np.asarray(x, dtype=float)
    return planning.plan_costs(
      self.cost, x, candidates, self.rollouts.run(x, candidates), self.terminal
    )

  def chosen(self, candidates: np.ndarray, costs: np.ndarray) -> np.ndarray:
    """(H, nu) the new plan: the cheapest candidate, or MPPI's weighted average."""
    best = int(np.argmin(costs))
    finite = np.isfinite(costs)
    if self.temperature == 0 or finite.sum() < 2:
      return candidates[best]
    spread = costs[finite].max() - costs[best]
    if spread <= 0:
      return candidates[best]
    weights = np.where(finite, np.exp(-(costs - costs[best]) / (self.temperature * spread)), 0.0)
    return np.tensordot(weights / weights.sum(), candidates, axes=1)

  def plan(self, x: np.ndarray) -> np.ndarray:
    """The first control of the new plan from state x; the plan moves one step on."""
    made = self.whole_plan(x)
    self.advance(1)
    return made.controls[0].copy()

  def whole_plan(self, x: np.ndarray) -> planning.Plan:
    """The new plan from state x, whole; the next replan starts from it once `advance`d."""
    candidates = self.candidates()
    self._chosen = self.chosen(candidates, self.costs(x, candidates))
    return planning.Plan(self._chosen.copy(), self.low, self.high)

  def advance(self, steps: int) -> None:
    """The last plan `steps` control steps on, as the next replan's warm start."""
    self.nominal = control_spline.shifted(self._chosen, steps)

  def close(self) -> None:
    self.rollouts.close()
