"""The robustness criteria: what each perturbs, over which values, and one perturbed run.

| criterion | what varies | values |
|---|---|---|
| `model` | one parameter at a time (`model_parameters`), times a factor | 0.5 to 1.5 |
| `measurement_noise` | sigma of the noise on the seen velocities, rad/s or m/s | 0 to 0.5 |
| `torque_noise` | sigma of the noise on the applied torque, a fraction of the range | 0 to 0.2 |
| `torque_response` | k of tau = tau_prev + k (tau_desired - tau_prev) | 0.1 to 1.9 |
| `delay` | the age of the seen state, physics steps | 0 to 20 |

`measurement_noise` is also run behind a low-pass filter on the seen velocities (alpha =
0.3, Real AI Gym's choice). A run prepares nothing: it takes a prepared controller, makes
a fresh plant (the problem's environment, its model scaled for `model`), puts the
criterion's wrappers (`perturbations`) between the two, and runs one run of the problem's
protocol (`problems.protocol`): on the arm 10 s from a given state, discounted by gamma =
0.98; on a suite task its whole episode from its own seeded start.
"""

from collections.abc import Sequence
import dataclasses
from typing import Any

import numpy as np

from fqi_mujoco.algorithm import closed_loop
from fqi_mujoco.controllers.contract import Checked
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem, model_parameters
from fqi_mujoco.problems.protocol import Run, play
from fqi_mujoco.studies.robustness import perturbations

__all__ = ["CRITERIA", "values", "Perturbation", "run_one"]

CRITERIA = ("model", "measurement_noise", "torque_noise", "torque_response", "delay")
MODEL_RANGE = (0.5, 1.5)
MEASUREMENT_SIGMA_MAX = 0.5  # rad/s (m/s on a slide): 5 times the arm's goal box's 0.1.
FILTER_ALPHA = 0.3
TORQUE_SIGMA_MAX = 0.2  # Of each actuator's range (max - min).
RESPONSE_RANGE = (0.1, 1.9)
DELAY_MAX_PHYSICS_STEPS = 20  # On the arm 0.2 s, 4 control periods.


def values(criterion: str, steps: int) -> list[float]:
  """The criterion's `steps` values, evenly spaced, the unperturbed one among them (steps
  is odd). Rounded to 12 decimals, so that they are the decimals they stand for: linspace
  puts torque_response's middle at 0.9999999999999999, not at the perfect motor's 1."""
  if criterion == "model":
    grid = np.linspace(*MODEL_RANGE, steps)
  elif criterion == "measurement_noise":
    grid = np.linspace(0.0, MEASUREMENT_SIGMA_MAX, steps)
  elif criterion == "torque_noise":
    grid = np.linspace(0.0, TORQUE_SIGMA_MAX, steps)
  elif criterion == "torque_response":
    grid = np.linspace(*RESPONSE_RANGE, steps)
  elif criterion == "delay":
    grid = np.unique(np.round(np.linspace(0, DELAY_MAX_PHYSICS_STEPS, steps)))
  else:
    raise ValidationError(f"criteria must be among {', '.join(CRITERIA)}, got {criterion!r}")
  return [float(v) for v in np.round(grid, 12)]


@dataclasses.dataclass(frozen=True)
class Perturbation:
  """One run's perturbation: a criterion at a value (and a model parameter, for `model`)."""

  criterion: str
  value: float
  parameter: str | None = None
  filtered: bool = False

  def label(self) -> str:
    """The run's perturbation in words, for messages: "model body_mass_upper x 0.5"."""
    if self.criterion == "model":
      return f"model {self.parameter} x {self.value:g}"
    return f"{self.criterion}{' filtered' if self.filtered else ''} {self.value:g}"

  def plant(self, problem: Problem, run: Run) -> Any:
    """A fresh plant: the problem's environment for the run, its model scaled for `model`."""
    env = problem.run_environment(run)
    if self.criterion == "model":
      assert self.parameter is not None
      model_parameters.scaled(env.physics, self.parameter, self.value)
    return env

  def wrap(self, env: Any, seed: Sequence[int]) -> perturbations.Wrapper:
    """The loop between the controller and the plant: sensors and motor, perturbed."""
    wrapped: perturbations.Wrapper = perturbations.Measured(env)
    c, v = self.criterion, self.value
    if c == "delay":
      wrapped = perturbations.Delay(wrapped, physics_steps=int(v))
    if c == "torque_noise":
      spec = env.action_spec()
      sigma = v * (spec.maximum - spec.minimum)
      wrapped = perturbations.TorqueNoise(wrapped, sigma=sigma, seed=list(seed))
    if c == "torque_response":
      wrapped = perturbations.TorqueResponse(wrapped, k=v)
    if c == "measurement_noise":
      wrapped = perturbations.MeasurementNoise(wrapped, sigma=v, seed=list(seed))
      if self.filtered:
        wrapped = perturbations.LowPass(wrapped, alpha=FILTER_ALPHA)
    return wrapped


def run_one(
  controller: Checked,
  problem: Problem,
  perturbation: Perturbation,
  run: Run,
  *,
  noise_seed: Sequence[int],
) -> tuple[closed_loop.Trajectory, Any]:
  """One run of the problem's protocol, of a prepared controller on the perturbed plant:
  (trajectory, plant env).

  The trajectory's states are the plant's, and its actions the ones the plant applied
  (after the motor's response, noise and clipping), so that its video re-simulates it.
  """
  plant = perturbation.plant(problem, run)
  env = perturbation.wrap(plant, noise_seed)
  controller.reset()
  trajectory = play(env, problem.protocol, run, lambda _: controller(env.observed_state()))
  applied = np.array(env.applied).reshape(trajectory.actions.shape)  # Measured's record.
  return dataclasses.replace(trajectory, actions=applied), plant
