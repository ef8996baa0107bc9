"""A policy in closed loop with a dm_control environment, from a given state: a Trajectory."""

from collections.abc import Callable
import dataclasses
from typing import Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm import durations, memory, state
from fqi_mujoco.algorithm.action_check import BadAction, checked_action
from fqi_mujoco.algorithm.batch_task import BatchTask
from fqi_mujoco.algorithm.real_time import RealTime, periods_overrun
from fqi_mujoco.errors import ValidationError

__all__ = ["Trajectory", "closed_loop", "episode"]


@dataclasses.dataclass(frozen=True, eq=False)
class Trajectory:
  """A controlled trajectory of T control steps.

  Attributes:
    times: (T + 1,) s, k times the control timestep.
    states: (T + 1, D) (qpos, qvel) at those times.
    actions: (T, n_actuators) applied during [times[k], times[k + 1]).
    rewards: (T,) rewards r_{k+1}.
    in_goal: (T + 1,) bool, or None when the task has no `in_goal`.
    gamma: the discount of `discounted_return`.
    clipped: (T,) bool, whether the controller's action had to be clipped to the
      actuators' range at that step (None: not recorded, as in a file written before).
    held: (T,) bool, whether the step's action was the previous one, held because the
      controller overran its period (the real-time mode); None: not run in real time.
    missed_deadlines: the controller's calls that overran their period (real time).
  """

  times: np.ndarray
  states: np.ndarray
  actions: np.ndarray
  rewards: np.ndarray
  in_goal: np.ndarray | None
  gamma: float
  clipped: np.ndarray | None = None
  held: np.ndarray | None = None
  missed_deadlines: int = 0

  @property
  def held_steps(self) -> int:
    """How many control steps held the previous action (the real-time mode)."""
    return 0 if self.held is None else int(np.count_nonzero(self.held))

  @property
  def clipped_steps(self) -> int:
    """How many control steps' actions were clipped to the actuators' range."""
    return 0 if self.clipped is None else int(np.count_nonzero(self.clipped))

  def head(self, seconds: float) -> "Trajectory":
    """The trajectory's first `seconds` (all of it if shorter)."""
    n = int(np.searchsorted(self.times, seconds + 1e-9, side="right")) - 1
    n = max(1, min(n, len(self.actions)))
    return Trajectory(
      times=self.times[: n + 1],
      states=self.states[: n + 1],
      actions=self.actions[:n],
      rewards=self.rewards[:n],
      in_goal=None if self.in_goal is None else self.in_goal[: n + 1],
      gamma=self.gamma,
      clipped=None if self.clipped is None else self.clipped[:n],
      held=None if self.held is None else self.held[:n],
      missed_deadlines=self.missed_deadlines,
    )

  @property
  def total_reward(self) -> float:
    """sum_k r_{k+1}: the suite's episode return."""
    return float(np.sum(self.rewards))

  @property
  def discounted_return(self) -> float:
    """sum_k gamma^k r_{k+1}."""
    return float(np.sum(self.gamma ** np.arange(len(self.rewards)) * self.rewards))

  @property
  def first_entry_s(self) -> float | None:
    """The first time the state is in the goal, or None."""
    if self.in_goal is None or not self.in_goal.any():
      return None
    return float(self.times[np.argmax(self.in_goal)])

  @property
  def time_to_goal_s(self) -> float | None:
    """The time from which the state stays in the goal to the end, or None."""
    if self.in_goal is None or not self.in_goal[-1]:
      return None
    outside = np.flatnonzero(~self.in_goal)
    return float(self.times[outside[-1] + 1]) if outside.size else 0.0

  @property
  def stays_in_goal(self) -> bool:
    """Whether, once in the goal, the state never left it."""
    entry = self.first_entry_s
    return entry is not None and entry == self.time_to_goal_s


def control_steps(env: control.Environment, seconds: float) -> int:
  """The number of control steps in `seconds`, which must be a positive multiple of Ts."""
  return durations.whole_steps(
    seconds,
    env.control_timestep(),
    message=f"seconds must be a positive multiple of the control "
    f"timestep {env.control_timestep()} s",
  )


def trajectory_bytes(n_steps: int, n_dims: int, n_actuators: int) -> int:
  """Bytes a trajectory of n_steps keeps: states, actions, rewards and times, float64."""
  return 8 * (n_steps + 1) * (n_dims + n_actuators + 3)


def check_trajectory_fits(env: control.Environment, seconds: float) -> int:
  """The number of control steps in `seconds`, refused when its trajectory cannot fit.

  Raises:
    ValidationError: seconds is not a whole number of control steps, or too long.
  """
  n_steps = control_steps(env, seconds)
  dim = state.state_size(env.physics.model)
  memory.check_fits(
    trajectory_bytes(n_steps, dim, env.action_spec().shape[0]),
    what=f"a trajectory of {n_steps:,} control steps (seconds={seconds:g})",
    advice="use fewer seconds",
  )
  return n_steps


def closed_loop(
  env: control.Environment,
  policy: Callable[[np.ndarray], np.ndarray],
  initial_state: np.ndarray,
  *,
  seconds: float,
  gamma: float,
) -> Trajectory:
  """Runs policy(state) -> action in env for `seconds` from initial_state.

  Args:
    env: a dm_control environment whose state is (qpos, qvel); its time limit must be at
      least `seconds`.
    policy: maps a (D,) state to an action.
    initial_state: (D,) the state to start from (the task's normalisation is applied).
    seconds: duration, a positive multiple of the control timestep.
    gamma: discount for the return, 0 <= gamma <= 1.

  Raises:
    ValidationError: a bad argument, or an episode that ends before `seconds`.
  """
  physics, task = env.physics, env.task
  dim = state.state_size(physics.model)
  x0 = np.asarray(initial_state, dtype=float)
  if x0.shape != (dim,) or not np.isfinite(x0).all():
    raise ValidationError(f"initial_state must be a finite array of shape ({dim},), got {x0}")
  n_steps = check_trajectory_fits(env, seconds)
  if not 0.0 <= gamma <= 1.0:
    raise ValidationError(f"gamma must lie in [0, 1], got {gamma}")
  if isinstance(task, BatchTask):
    x0 = task.normalize_states(x0[None])[0]
  env.reset()
  state.set_physics_state(physics, x0)
  trajectory = run_steps(
    env, lambda _: policy(state.physics_state(physics)), steps=n_steps, gamma=gamma
  )
  if len(trajectory.actions) < n_steps:
    raise ValidationError(
      f"the episode ended after {len(trajectory.actions)} steps, before seconds={seconds}; "
      f"make the environment's time limit at least that long"
    )
  return trajectory


def episode(
  env: control.Environment, policy: Callable[[Any], np.ndarray], *, gamma: float = 1.0
) -> Trajectory:
  """One whole episode of env from its own reset, at its own control rate.

  Args:
    env: a dm_control environment; its task draws the start state (seed it through its
      `random` argument).
    policy: called with each TimeStep, e.g. a policy bound to env (`policy.bound_to(env)`).
    gamma: the discount of the trajectory's `discounted_return`.

  Returns:
    The trajectory up to the episode's last step.
  """
  return run_steps(env, policy, time_step=env.reset(), gamma=gamma)


def run_steps(
  env: control.Environment,
  act: Callable[[Any], np.ndarray],
  *,
  time_step: Any = None,
  steps: int | None = None,
  gamma: float = 1.0,
  real_time: RealTime | None = None,
) -> Trajectory:
  """The one control loop: act(time_step) -> action, env.step, until the episode ends.

  Every roll-out of the package goes through here (`closed_loop` from a state, `episode`
  from the task's own start), so a trajectory's states, actions, rewards and times are
  recorded one way, and every action is checked one way (`action_check`): refused if it
  is not a finite array of the actuators' shape, clipped to their range (and counted in
  `clipped`) if it lies outside it. The actions recorded are the ones applied.

  Args:
    env: a dm_control environment, already reset (and set to its start state).
    act: the controller, called with the current TimeStep (None before the first step
      when `time_step` is not given: a controller that reads the physics needs none).
    time_step: the TimeStep that env.reset() returned, if any.
    steps: stop after this many steps, or at the episode's end if sooner (None: its end).
    gamma: the discount of the trajectory's `discounted_return`.
    real_time: None, or the real-time mode's clock (`real_time.RealTime`): a call that
      overruns the control period leaves the previous action applied meanwhile.

  Raises:
    BadAction: an action that is None, not numbers, of the wrong shape or not finite,
      with its control step.
  """
  physics = env.physics
  spec = env.action_spec()
  states = [state.physics_state(physics)]
  actions: list[np.ndarray] = []
  rewards: list[float] = []
  clipped: list[bool] = []
  held: list[bool] = []
  missed = 0
  previous = checked_action(np.zeros(spec.shape), spec)[0]
  period = env.control_timestep()

  def apply(action: np.ndarray, was_clipped: bool, was_held: bool) -> Any:
    step = env.step(action)
    actions.append(action)
    clipped.append(was_clipped)
    held.append(was_held)
    rewards.append(step.reward)
    states.append(state.physics_state(physics))
    return step

  while steps is None or len(actions) < steps:
    began = real_time.clock() if real_time is not None else 0.0
    try:
      action, was_clipped = checked_action(act(time_step), spec)
    except BadAction as e:
      raise BadAction(e.what, step=len(actions)) from None
    if real_time is not None:
      overrun = periods_overrun(real_time.clock() - began, period)
      missed += overrun > 0
      for _ in range(overrun):  # The plant moves on under the previous action.
        time_step = apply(previous, False, True)
        if time_step.last() or (steps is not None and len(actions) >= steps):
          break
      if (
        time_step is not None and time_step.last() or (steps is not None and len(actions) >= steps)
      ):
        break
    time_step = apply(action, was_clipped, False)
    previous = action
    if time_step.last():
      break
  n_steps = len(actions)
  visited = np.array(states)
  goal = getattr(env.task, "in_goal", None)
  # k * Ts rounded to the nanosecond, so that 53 * 0.05 reads 2.65, not 2.6500000000000004.
  times = np.round(np.arange(n_steps + 1) * env.control_timestep(), 9)
  return Trajectory(
    times=times,
    states=visited,
    actions=np.array(actions).reshape(n_steps, -1),
    rewards=np.array(rewards, dtype=float),
    in_goal=None if goal is None else np.asarray(goal(visited), dtype=bool),
    gamma=float(gamma),
    clipped=np.array(clipped, dtype=bool),
    held=None if real_time is None else np.array(held, dtype=bool),
    missed_deadlines=missed,
  )
