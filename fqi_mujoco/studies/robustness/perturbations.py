"""Perturbations of the plant: composable wrappers around an ordinary dm_control environment.

Each wrapper changes one thing between the controller and the plant, and nothing else:

- `Measured(env)`: the innermost wrapper; `observed_state()` is the plant's (qpos, qvel),
  what an exact sensor reads, and `applied` the actions that reached the plant.
- `Delay(env, physics_steps=d)`: the controller sees the state d physics steps old. The
  plant's physics records its state after every physics step (its `step` records one step
  at a time; `physics.step(n)` and n single steps give the same bits, tested); a state
  between control steps is read as the task normalises states (the arm wraps its angles).
  Until d steps have passed, the sensor holds the first reading.
- `MeasurementNoise(env, sigma=s, seed=...)`: Gaussian noise of standard deviation s on
  the velocities the controller sees (the positions are read exactly).
- `LowPass(env, alpha=a)`: a first-order low-pass filter on the seen velocities,
  v_f <- a v + (1 - a) v_f, started at the first reading; in front of the controller, after
  the noise, as Real AI Gym filters its measured velocities.
- `TorqueResponse(env, k=k)`: the motor's response, tau = tau_prev + k (tau_desired -
  tau_prev), from tau_prev = 0 at the episode's start; k = 1 is a perfect motor.
- `TorqueNoise(env, sigma=s, seed=...)`: Gaussian noise of standard deviation s (one per
  actuator) on the applied torque.

Every applied action is clipped to the actuators' range last, as the plant would clip it.
A model inaccuracy is not a wrapper of the loop but the plant itself, scaled before its
episode (`model_parameters.scaled`). A perturbation of zero (d = 0, s = 0, k = 1, a = 1)
leaves the run bit-identical to the unwrapped environment's (tested). Each noise wrapper
draws from its own seeded generator, so the same seed gives the same run.
"""

from typing import Any

import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm import state
from fqi_mujoco.algorithm.batch_task import BatchTask
from fqi_mujoco.errors import ValidationError

__all__ = [
  "Wrapper",
  "Measured",
  "Delay",
  "MeasurementNoise",
  "LowPass",
  "TorqueResponse",
  "TorqueNoise",
]


class Wrapper:
  """Delegates everything to the wrapped environment; subclasses change one thing."""

  def __init__(self, env: Any):
    self._env = env

  def __getattr__(self, name: str) -> Any:
    return getattr(self._env, name)

  def reset(self) -> Any:
    return self._env.reset()

  def step(self, action: np.ndarray) -> Any:
    return self._env.step(action)

  def observed_state(self) -> np.ndarray:
    """(D,) the (qpos, qvel) the controller is shown."""
    return self._env.observed_state()


class Measured(Wrapper):
  """The innermost wrapper: an exact sensor of the plant's (qpos, qvel), and a record of
  the actions that reach the plant (`applied`, one per step since the last reset)."""

  def __init__(self, env: Any):
    super().__init__(env)
    self.applied: list[np.ndarray] = []

  def reset(self) -> Any:
    self.applied = []
    return self._env.reset()

  def step(self, action: np.ndarray) -> Any:
    self.applied.append(np.array(action, dtype=float))
    return self._env.step(action)

  def observed_state(self) -> np.ndarray:
    return state.physics_state(self._env.physics)


def _check_nonnegative(value: float, name: str) -> float:
  value = float(value)
  if not (np.isfinite(value) and value >= 0):
    raise ValidationError(f"{name} must be a finite number >= 0, got {value}")
  return value


class Delay(Wrapper):
  """The controller sees the state `physics_steps` physics steps late."""

  def __init__(self, env: Any, *, physics_steps: int):
    super().__init__(env)
    self.physics_steps = validation.integer("physics_steps", physics_steps, low=0)
    self._history: list[np.ndarray] = []
    physics = env.physics
    task = env.task
    step = physics.step
    normalize = task.normalize_states if isinstance(task, BatchTask) else (lambda x: x)

    def recording_step(nstep: int = 1) -> None:
      for _ in range(nstep):  # One at a time, to read the state after each physics step.
        step(1)
        self._history.append(normalize(state.physics_state(physics)[None])[0])

    physics.step = recording_step  # This plant's physics only (an instance attribute).

  def reset(self) -> Any:
    self._history.clear()
    return self._env.reset()

  def step(self, action: np.ndarray) -> Any:
    time_step = self._env.step(action)
    # The control step's last reading is the state as the task left it (after_step).
    self._history[-1] = self._env.observed_state()
    del self._history[: -(self.physics_steps + 1)]  # Only what a later reading can need.
    return time_step

  def observed_state(self) -> np.ndarray:
    if not self._history:  # The episode's first reading (its start may be set after reset).
      self._history.append(self._env.observed_state())
    return self._history[max(0, len(self._history) - 1 - self.physics_steps)].copy()


class MeasurementNoise(Wrapper):
  """Gaussian noise of standard deviation `sigma` on the seen velocities."""

  def __init__(self, env: Any, *, sigma: float, seed: Any):
    super().__init__(env)
    self.sigma = _check_nonnegative(sigma, "sigma")
    self._rng = np.random.default_rng(seed)
    self._nq = env.physics.model.nq

  def observed_state(self) -> np.ndarray:
    x = self._env.observed_state()
    if self.sigma > 0:
      x = x.copy()
      x[self._nq :] += self._rng.normal(0.0, self.sigma, len(x) - self._nq)
    return x


class LowPass(Wrapper):
  """v_f <- alpha v + (1 - alpha) v_f on the seen velocities; alpha = 1 passes them as is."""

  def __init__(self, env: Any, *, alpha: float):
    super().__init__(env)
    self.alpha = float(alpha)
    if not 0 < self.alpha <= 1:
      raise ValidationError(f"alpha must lie in (0, 1], got {alpha}")
    self._nq = env.physics.model.nq
    self._filtered: np.ndarray | None = None

  def reset(self) -> Any:
    self._filtered = None
    return self._env.reset()

  def observed_state(self) -> np.ndarray:
    x = self._env.observed_state()
    if self.alpha == 1.0:
      return x
    v = x[self._nq :]
    self._filtered = (
      v.copy() if self._filtered is None else self.alpha * v + (1 - self.alpha) * self._filtered
    )
    return np.concatenate([x[: self._nq], self._filtered])


def _clipped(env: Any, action: np.ndarray) -> np.ndarray:
  spec = env.action_spec()
  return np.clip(action, spec.minimum, spec.maximum)


class TorqueResponse(Wrapper):
  """tau = tau_prev + k (tau_desired - tau_prev), from tau_prev = 0; then clipped."""

  def __init__(self, env: Any, *, k: float):
    super().__init__(env)
    self.k = _check_nonnegative(k, "k")
    self._previous: np.ndarray | None = None

  def reset(self) -> Any:
    self._previous = None
    return self._env.reset()

  def step(self, action: np.ndarray) -> Any:
    action = np.asarray(action, dtype=float)
    if self.k != 1.0:
      previous = np.zeros_like(action) if self._previous is None else self._previous
      action = _clipped(self._env, previous + self.k * (action - previous))
    self._previous = action
    return self._env.step(action)


class TorqueNoise(Wrapper):
  """Gaussian noise of standard deviation `sigma` (per actuator) on the applied torque."""

  def __init__(self, env: Any, *, sigma: np.ndarray | float, seed: Any):
    super().__init__(env)
    self.sigma = np.broadcast_to(np.asarray(sigma, dtype=float), env.action_spec().shape)
    if not (np.isfinite(self.sigma).all() and (self.sigma >= 0).all()):
      raise ValidationError(f"sigma must be finite numbers >= 0, got {sigma}")
    self._rng = np.random.default_rng(seed)

  def step(self, action: np.ndarray) -> Any:
    action = np.asarray(action, dtype=float)
    if np.any(self.sigma > 0):
      action = _clipped(self._env, action + self._rng.normal(0.0, 1.0, action.shape) * self.sigma)
    return self._env.step(action)
