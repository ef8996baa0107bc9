"""The evaluation protocol: which runs a problem is scored on, and how each run starts.

Two kinds, each a problem's own (`Problem.protocol`):
- episodes (no fixed starts, the suite's): run k in a fresh environment seeded
  `random = seed + k`, from the task's own start, at its own control rate, for its whole
  episode; its score is the undiscounted sum of the rewards;
- fixed starts (the paper's arm): run k from the k-th start state, for `seconds`, scored by
  the discounted return sum_k gamma^k r_{k+1}; the environment is the task's with its time
  limit set to `seconds`.

Every study that runs episodes (the benchmark's scoring, robustness, the tuning sweeps)
takes its runs from `runs`, starts each with `begin` and scores it with `score`, so the
protocol is written once.
"""

from collections.abc import Callable, Sequence
import dataclasses
from typing import Any

import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm import closed_loop, state
from fqi_mujoco.algorithm.batch_task import BatchTask
from fqi_mujoco.errors import ValidationError

__all__ = ["Protocol", "Run", "begin", "play"]

Starts = tuple[tuple[float, ...], ...]


def as_starts(states: Sequence[Sequence[float]] | np.ndarray) -> Starts:
  """States as the protocol keeps them: a tuple of tuples of floats (hashable, JSON-able)."""
  return tuple(tuple(float(v) for v in x) for x in np.asarray(states, dtype=float))


@dataclasses.dataclass(frozen=True)
class Protocol:
  """How a problem's runs are chosen, started and scored (see the module docstring).

  Attributes:
    starts: the fixed start states (qpos then qvel), in order; () for the task's own
      seeded starts.
    seconds: a fixed-start run's duration, s (a multiple of the control timestep).
    gamma: the discount of a fixed-start run's return.
    tuning_starts: the fixed starts the tuning sweeps run from instead, none of them
      among `starts`.
  """

  starts: Starts = ()
  seconds: float | None = None
  gamma: float = 1.0
  tuning_starts: Starts = ()

  def __post_init__(self) -> None:
    if self.starts and (self.seconds is None or self.seconds <= 0):
      raise ValidationError(
        f"a protocol of fixed starts needs positive seconds, got {self.seconds}"
      )
    if not 0.0 < self.gamma <= 1.0:
      raise ValidationError(f"gamma must lie in (0, 1], got {self.gamma}")

  @property
  def fixed(self) -> bool:
    """Whether the runs start from fixed states (else from the task's own seeded starts)."""
    return bool(self.starts)

  def runs(self, *, count: int, seed: int, tuning: bool = False) -> list["Run"]:
    """The first `count` runs: run k is seeded seed + k and, with fixed starts, starts
    from the k-th start (of the tuning starts, with `tuning`).

    Raises:
      ValidationError: more fixed-start runs than there are starts.
    """
    if not self.fixed:
      return [Run(k, seed + k, None) for k in range(count)]
    starts = self.tuning_starts if tuning else self.starts
    count = validation.integer("starts", count, low=1, high=len(starts))
    return [Run(k, seed + k, starts[k]) for k in range(count)]

  def score(self, trajectory: closed_loop.Trajectory) -> float:
    """A run's score: the discounted return with fixed starts, else the sum of rewards."""
    return trajectory.discounted_return if self.fixed else trajectory.total_reward

  def settings(self) -> dict[str, Any]:
    """The protocol as JSON holds it (for a cell's key)."""
    return {
      "starts": [list(x) for x in self.starts],
      "seconds": self.seconds,
      "gamma": self.gamma,
      "tuning_starts": [list(x) for x in self.tuning_starts],
    }

  def description(self) -> str:
    if not self.fixed:
      return "episodes from the task's own seeded starts, scored by the sum of rewards"
    return (
      f"{len(self.starts)} fixed starts, {self.seconds:g} s each, scored by the return "
      f"discounted by {self.gamma:g}"
    )


@dataclasses.dataclass(frozen=True)
class Run:
  """One run of the protocol: its number, its seed and, with fixed starts, its start."""

  index: int
  random: int
  start: tuple[float, ...] | None

  def label(self) -> str:
    """How messages name it: "start 3", or "episode 3 (seed 103)"."""
    if self.start is not None:
      return f"start {self.index}"
    return f"episode {self.index} (seed {self.random})"


def begin(env: Any, protocol: Protocol, run: Run) -> tuple[Any, int | None]:
  """Resets env for the run: (its first TimeStep, or None once a fixed start is set; the
  control steps to run, or None for the whole episode).

  Raises:
    ValidationError: a start that is not a finite state of env's shape.
  """
  time_step = env.reset()
  if run.start is None:
    return time_step, None
  dim = state.state_size(env.physics.model)
  x0 = np.asarray(run.start, dtype=float)
  if x0.shape != (dim,) or not np.isfinite(x0).all():
    raise ValidationError(f"start states must be finite arrays of shape ({dim},), got {x0}")
  if isinstance(env.task, BatchTask):
    x0 = env.task.normalize_states(x0[None])[0]
  state.set_physics_state(env.physics, x0)
  assert protocol.seconds is not None
  return None, closed_loop.check_trajectory_fits(env, protocol.seconds)


def play(
  env: Any,
  protocol: Protocol,
  run: Run,
  act: Callable[[Any], np.ndarray],
  *,
  real_time: Any = None,
) -> closed_loop.Trajectory:
  """One run of the protocol on env, the one way every study plays one: reset and start it
  (`begin`), then the control loop (`closed_loop.run_steps`) for the run's steps, its
  return discounted by the protocol's gamma; `protocol.score` scores the trajectory.

  Args:
    act: the controller, called with the current TimeStep (None before a fixed start's
      first step).
    real_time: None, or the real-time mode's clock (`algorithm.real_time.RealTime`).

  Raises:
    ValidationError: a start that is not a finite state of env's shape.
    BadAction: an action the control loop refuses, with its control step.
  """
  time_step, steps = begin(env, protocol, run)
  return closed_loop.run_steps(
    env, act, time_step=time_step, steps=steps, gamma=protocol.gamma, real_time=real_time
  )
