"""Predictive sampling (Howell et al., "Predictive Sampling: Real-time Behaviour Synthesis
with MuJoCo", 2022), the simplest planner of MuJoCo MPC, on a model the caller owns.

A control sequence over the horizon of H control steps is a linear spline through a few
knots (each control step's control held for its physics steps). At each control step,
from the current state: roll out the nominal spline and K - 1 variants of it, Gaussian
noise on its knots, with `mujoco.rollout` on a persistent thread pool; score each by its
summed running cost after every control step; keep the cheapest as the new nominal, apply
its first control, and shift the spline one control step forward. Noise on a few knots
explores smooth controls over the whole horizon, where noise on every step would average
out. Its standard deviation is a fraction of each actuator's range, drawn from the
planner's own seeded generator, so the same seed plans the same controls.
"""

from collections.abc import Callable
import os

import mujoco
from mujoco import rollout
import numpy as np

from fqi_mujoco.algorithm import state
from fqi_mujoco.errors import ValidationError

__all__ = ["PredictiveSampler", "Cost"]

# cost(states (n, D) after each control step, controls (n, nu)) -> (n,), lower is better.
Cost = Callable[[np.ndarray, np.ndarray], np.ndarray]


class PredictiveSampler:
  """A receding-horizon sampling planner.

  Args:
    model: the planner's own MjModel (whose state is (qpos, qvel)).
    cost: the running cost of a batch of (state, control) pairs.
    low, high: (nu,) the control bounds.
    n_substeps: physics steps per control step.
    samples: K, candidates per plan (the nominal is one of them).
    horizon: H, control steps per candidate.
    noise: the noise's standard deviation, a fraction of each control's range.
    knots: the spline's knots over the horizon (2 to H).
    seed: the generator's seed (`reset` restarts it).
    threads: rollout threads (default the usable cores).
  """

  def __init__(
    self,
    model: mujoco.MjModel,
    cost: Cost,
    low: np.ndarray,
    high: np.ndarray,
    *,
    n_substeps: int,
    samples: int,
    horizon: int,
    noise: float,
    knots: int = 4,
    seed: int = 0,
    threads: int | None = None,
  ):
    for name, value in (("samples", samples), ("horizon", horizon), ("n_substeps", n_substeps)):
      if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValidationError(f"{name} must be a positive integer, got {value!r}")
    if not (np.isfinite(noise) and noise >= 0):
      raise ValidationError(f"noise must be a non-negative number, got {noise!r}")
    if isinstance(knots, bool) or not isinstance(knots, int) or not 2 <= knots <= max(2, horizon):
      raise ValidationError(f"knots must be an integer from 2 to the horizon, got {knots!r}")
    self.model, self.cost = model, cost
    self.low, self.high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    self.n_substeps, self.samples, self.horizon, self.noise = n_substeps, samples, horizon, noise
    self.seed, self.knots = seed, knots
    # Where the knots sit, in control steps from now: the first at 0, the last at H - 1.
    self._at = np.linspace(0.0, horizon - 1, knots)
    threads = threads or len(os.sched_getaffinity(0))
    self._pool = rollout.Rollout(nthread=threads)
    self._datas = [mujoco.MjData(model) for _ in range(threads)]
    self.reset()

  def reset(self) -> None:
    """A zero nominal (clipped to the bounds) and a restarted generator."""
    self.rng = np.random.default_rng(self.seed)
    self.nominal = np.clip(np.zeros((self.knots, len(self.low))), self.low, self.high)

  def candidates(self) -> np.ndarray:
    """(K, knots, nu): the nominal's knots first, then noisy variants, clipped to the bounds."""
    scale = self.noise * (self.high - self.low)
    draws = self.rng.standard_normal((self.samples - 1, self.knots, len(self.low))) * scale
    return np.clip(
      np.concatenate([self.nominal[None], self.nominal[None] + draws]), self.low, self.high
    )

  def controls(self, knots: np.ndarray) -> np.ndarray:
    """(K, H, nu) each control step's control: the linear splines through (K, knots, nu)."""
    steps = np.arange(self.horizon, dtype=float)
    # Each step lies between two knots: its weight on the right one, then a blend.
    right = np.clip(np.searchsorted(self._at, steps, side="right"), 1, self.knots - 1)
    weight = (steps - self._at[right - 1]) / (self._at[right] - self._at[right - 1])
    return (1 - weight)[None, :, None] * knots[:, right - 1] + weight[None, :, None] * knots[
      :, right
    ]

  def costs(self, x: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """(K,) the summed running cost of each candidate's rollout from (D,) state x."""
    per_step = self.controls(candidates)
    k, h, nu = per_step.shape
    initial = state.full_states(self.model, np.asarray(x, dtype=float)[None])
    controls = np.repeat(per_step, self.n_substeps, axis=1)  # Held for each physics step.
    out, _ = self._pool.rollout(
      self.model, self._datas, initial, controls, nstep=h * self.n_substeps
    )
    after = state.qpos_qvel_of(self.model, out[:, self.n_substeps - 1 :: self.n_substeps])
    running = self.cost(after.reshape(k * h, -1), per_step.reshape(k * h, nu)).reshape(k, h)
    return np.where(np.isfinite(running), running, np.inf).sum(axis=1)

  def plan(self, x: np.ndarray) -> np.ndarray:
    """The first control of the cheapest candidate from state x; the nominal moves on."""
    candidates = self.candidates()
    best = candidates[int(np.argmin(self.costs(x, candidates)))]
    # The spline one control step on: its values there, the last knot held.
    shifted = np.minimum(self._at + 1.0, self._at[-1])
    self.nominal = np.stack(
      [np.interp(shifted, self._at, best[:, j]) for j in range(best.shape[1])], axis=1
    )
    return self.controls(best[None])[0, 0].copy()

  def close(self) -> None:
    self._pool.close()
