"""Two-link planar arm domain: stabilise both links at a = a' = 0 (Busoniu et al., 2007)."""

import collections
from collections.abc import Sequence
import enum
from typing import Any

from dm_control import mujoco
from dm_control.rl import control
from dm_control.utils import containers
import numpy as np

from fqi_mujoco import models
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.tasks import base

CONTROL_TIMESTEP = 0.05  # s, the paper's sampling period Ts.
_SUBSTEPS = 5  # RK4 steps a control period, as the MJCF's 0.01 s timestep gives at Ts.
DEFAULT_TIME_LIMIT = 10  # s, enough to stabilise from any state and then hold.
_JOINTS = ("shoulder", "elbow")
ANGLE_TOLERANCE = np.deg2rad(5.0)  # rad, half-width of the goal box on each angle.
VELOCITY_TOLERANCE = 0.1  # rad/s, half-width of the goal box on each velocity.
MAX_VELOCITY = 2 * np.pi  # rad/s, the paper's alpha'_max: velocities saturate here.


class GoalFaces(enum.Enum):
  """Whether a state exactly on a face of the goal box counts as inside it."""

  INSIDE = "inside"  # |a| <= 5 deg, |a'| <= 0.1 rad/s: what the authors' computation did.
  OUTSIDE = "outside"  # |a| < 5 deg, |a'| < 0.1 rad/s: eq. (14) read literally.


GOAL_FACES = tuple(g.value for g in GoalFaces)


def goal_faces_of(value: "GoalFaces | str") -> GoalFaces:
  """The GoalFaces named by value, or ValidationError listing the choices."""
  try:
    return GoalFaces(value)
  except ValueError:
    raise ValidationError(f"goal_faces must be one of {GOAL_FACES}, got {value!r}") from None


SUITE = containers.TaggedTasks()


def get_model_and_assets() -> tuple[str, dict[str, bytes]]:
  """Returns the MJCF text of the arm and its (empty) dict of assets."""
  return models.read("two_link_arm.xml"), {}


def wrap_angles(angles: np.ndarray) -> np.ndarray:
  """Maps angles to [-pi, pi), leaving angles already there bit-identical.

  The authors' `mod(a + pi, 2 pi) - pi` moves 5 deg one ulp below 5 deg, which silently
  decides the goal test at the box's faces; here an angle in range is never rounded.
  """
  angles = np.asarray(angles, dtype=float)
  outside = (angles < -np.pi) | (angles >= np.pi)
  wrapped = np.mod(angles + np.pi, 2 * np.pi) - np.pi
  wrapped = np.where(wrapped >= np.pi, -np.pi, wrapped)  # mod may round up to 2 pi.
  return np.where(outside, wrapped, angles)


def normalize_states(states: np.ndarray) -> np.ndarray:
  """The toolbox's post-step normalisation: angles wrapped, velocities saturated.

  Args:
    states: (..., 4) [a1, a2, a1', a2'], rad and rad/s.

  Returns:
    (..., 4) angles in [-pi, pi), velocities in [-2 pi, 2 pi].
  """
  states = np.asarray(states, dtype=float)
  return np.concatenate(
    [wrap_angles(states[..., :2]), np.clip(states[..., 2:], -MAX_VELOCITY, MAX_VELOCITY)], -1
  )


def in_goal(states: np.ndarray, *, goal_faces: GoalFaces | str = GoalFaces.INSIDE) -> np.ndarray:
  """Whether states lie in the goal box |a_p| < 5 deg, |a'_p| < 0.1 rad/s, p = 1, 2.

  Args:
    states: (..., 4) normalised states [a1, a2, a1', a2'].
    goal_faces: "inside" counts a state exactly on a face as in the goal (<=), as the
      authors' computation effectively did; "outside" is eq. (14) read literally (<).

  Returns:
    (...) bool.
  """
  states = np.asarray(states, dtype=float)
  if states.shape[-1:] != (4,):
    raise ValidationError(f"states must have shape (..., 4), got {states.shape}")
  within = np.less_equal if goal_faces_of(goal_faces) is GoalFaces.INSIDE else np.less
  return within(np.abs(states[..., :2]), ANGLE_TOLERANCE).all(-1) & within(
    np.abs(states[..., 2:]), VELOCITY_TOLERANCE
  ).all(-1)


def reward(
  next_states: np.ndarray, *, goal_faces: GoalFaces | str = GoalFaces.INSIDE
) -> np.ndarray:
  """Eq. (14): 0 for a next state in the goal box, -1 elsewhere. (...) float."""
  return np.where(in_goal(next_states, goal_faces=goal_faces), 0.0, -1.0)


@SUITE.add("benchmarking")
def stabilize(
  time_limit: float = DEFAULT_TIME_LIMIT,
  random: Any = None,
  initial_state: Sequence[float] | None = None,
  goal_faces: GoalFaces | str = GoalFaces.INSIDE,
  control_timestep: float = CONTROL_TIMESTEP,
  environment_kwargs: dict[str, Any] | None = None,
) -> control.Environment:
  """Returns the paper's stabilisation task (see `Stabilize` for its spec).

  Args:
    control_timestep: Ts, s. Another Ts keeps the integration scheme, 5 RK4 steps a period
      (the physics timestep becomes Ts / 5); the consistency study halves it per level.
  """
  if not (np.isfinite(control_timestep) and control_timestep > 0):
    raise ValidationError(f"control_timestep must be positive, got {control_timestep}")
  physics = Physics.from_xml_string(*get_model_and_assets())
  if control_timestep != CONTROL_TIMESTEP:
    physics.model.opt.timestep = control_timestep / _SUBSTEPS
  task = Stabilize(initial_state=initial_state, goal_faces=goal_faces, random=random)
  environment_kwargs = environment_kwargs or {}
  return control.Environment(
    physics, task, time_limit=time_limit, control_timestep=control_timestep, **environment_kwargs
  )


class Physics(mujoco.Physics):
  """Physics of the two-link arm with named accessors."""

  def angles(self) -> np.ndarray:
    """(2,) joint angles [a1, a2] wrapped to [-pi, pi), rad."""
    return wrap_angles(self.named.data.qpos[list(_JOINTS)])

  def velocities(self) -> np.ndarray:
    """(2,) joint velocities [a1', a2'], rad/s."""
    return self.named.data.qvel[list(_JOINTS)].copy()

  def state(self) -> np.ndarray:
    """(4,) the paper's state x = [a1, a2, a1', a2']."""
    return np.concatenate([self.angles(), self.velocities()])

  def tip_position(self) -> np.ndarray:
    """(2,) planar position of the forearm's tip, m."""
    return self.named.data.site_xpos["tip", :2].copy()

  def elbow_position(self) -> np.ndarray:
    """(2,) planar position of the elbow, m."""
    return self.named.data.site_xpos["elbow", :2].copy()


class Stabilize(base.Task):
  """Stabilise the two-link arm at a = a' = 0 (Section VI of the paper).

  | action | unit | bounds |
  |---|---|---|
  | 0: shoulder torque tau1 | N m | [-1.5, 1.5] |
  | 1: elbow torque tau2 | N m | [-1, 1] |

  | observation | shape | unit | meaning |
  |---|---|---|---|
  | angles | (2,) | rad | [a1, a2], wrapped to [-pi, pi) |
  | velocities | (2,) | rad/s | [a1', a2'], saturated to [-2 pi, 2 pi] |

  Dynamics: one control step is Ts = 0.05 s of MuJoCo integration (5 RK4 steps of 0.01 s)
  with the torque held constant, then the authors' normalisation: angles wrapped, velocities
  saturated. The fuzzy Q-iteration model sees the same map through `normalize_states`.

  Reward: eq. (14) on the state after the step, in {-1, 0}: 0 inside the goal box
  |a_p| <= 5 deg and |a'_p| <= 0.1 rad/s (with `goal_faces="outside"`, strict <), -1
  elsewhere. Unlike the suite's [0, 1] rewards, this is the paper's, so that returns and
  Q-values are the published ones.

  Start state: uniform over angles [-pi, pi)^2 and velocities [-2 pi, 2 pi]^2 from
  `random`, or `initial_state` when given (the paper's is [-pi, -pi, 0, 0]).

  Episode end: the time limit (10 s by default); the discount is always 1 (the agent's own
  gamma applies on top, as in the suite).

  Errors: an action of the wrong shape, non-finite, or outside the torque bounds raises
  ValueError before the physics is touched; a non-finite state after a step raises
  `dm_control.rl.control.PhysicsError`.
  """

  def __init__(
    self,
    initial_state: Sequence[float] | None = None,
    goal_faces: GoalFaces | str = GoalFaces.INSIDE,
    random: Any = None,
  ):
    """Initialises the task.

    Args:
      initial_state: (4,) [a1, a2, a1', a2'] to start every episode from, or None for a
        uniformly random start. Angles may be given in any range (they are wrapped);
        velocities must lie in [-2 pi, 2 pi].
      goal_faces: "inside" or "outside", see `in_goal`.
      random: a seed, `np.random.RandomState` or None.

    Raises:
      ValidationError: a bad initial_state or goal_faces.
    """
    goal_faces = goal_faces_of(goal_faces)
    self._initial_state: np.ndarray | None = None
    if initial_state is not None:
      x0 = np.array(initial_state, dtype=float)
      if x0.shape != (4,):
        raise ValidationError(f"initial_state must have shape (4,), got {x0.shape}")
      if not np.isfinite(x0).all():
        raise ValidationError(f"initial_state must be finite, got {x0}")
      if np.any(np.abs(x0[2:]) > MAX_VELOCITY):
        raise ValidationError(
          f"initial_state velocities must lie in [-2 pi, 2 pi] rad/s, got {x0[2:]}"
        )
      self._initial_state = normalize_states(x0)
    self.goal_faces = goal_faces
    super().__init__(random=random)

  def initialize_episode(self, physics: Physics) -> None:
    if self._initial_state is None:
      state = np.concatenate(
        [self.random.uniform(-np.pi, np.pi, 2), self.random.uniform(-MAX_VELOCITY, MAX_VELOCITY, 2)]
      )
      state[:2] = wrap_angles(state[:2])
    else:
      state = self._initial_state
    physics.named.data.qpos[list(_JOINTS)] = state[:2]
    physics.named.data.qvel[list(_JOINTS)] = state[2:]
    super().initialize_episode(physics)

  def before_step(self, action: Any, physics: Physics) -> None:
    action = np.asarray(action, dtype=float)
    spec = self.action_spec(physics)
    if action.shape != spec.shape:
      raise ValidationError(f"action must have shape {spec.shape}, got {action.shape}")
    if not np.isfinite(action).all():
      raise ValidationError(f"action must be finite, got {action}")
    # A convex combination of bound values may exceed the bound by an ulp; more is a bug.
    slack = 1e-9 * (spec.maximum - spec.minimum)
    if np.any(action < spec.minimum - slack) or np.any(action > spec.maximum + slack):
      raise ValidationError(
        f"action must lie in [{spec.minimum}, {spec.maximum}] N m, got {action}"
      )
    super().before_step(action, physics)

  def after_step(self, physics: Physics) -> None:
    qpos = physics.named.data.qpos[list(_JOINTS)]
    qvel = physics.named.data.qvel[list(_JOINTS)]
    if not (np.isfinite(qpos).all() and np.isfinite(qvel).all()):
      raise control.PhysicsError(f"non-finite arm state after a step: qpos={qpos}, qvel={qvel}")
    state = normalize_states(np.concatenate([qpos, qvel]))
    physics.named.data.qpos[list(_JOINTS)] = state[:2]
    physics.named.data.qvel[list(_JOINTS)] = state[2:]
    physics.forward()  # Keep positions of sites and bodies in step with the new state.
    if self.visualize_reward:
      rgba = physics.named.model.mat_rgba["goal"]
      rgba[:] = (0.2, 0.85, 0.3, 0.8) if self.get_reward(physics) == 0 else (0.85, 0.2, 0.2, 0.35)

  def get_observation(self, physics: Physics) -> collections.OrderedDict:
    obs = collections.OrderedDict()
    obs["angles"] = physics.angles()
    obs["velocities"] = physics.velocities()
    return obs

  def get_reward(self, physics: Physics) -> float:
    return float(reward(physics.state(), goal_faces=self.goal_faces))

  # The batch interface the fuzzy Q-iteration model builder uses (fqi_mujoco.BatchTask).

  def normalize_states(self, states: np.ndarray) -> np.ndarray:
    """(n, 4) MuJoCo states (qpos, qvel) after a step -> (n, 4) normalised as after_step."""
    return normalize_states(states)

  def transition_rewards(
    self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray
  ) -> np.ndarray:
    """(n,) rewards of (n, 4) states under (n, 2) actions with (n, 4) normalised next states."""
    del states, actions  # Eq. (14) depends on the next state only.
    return reward(next_states, goal_faces=self.goal_faces)

  def in_goal(self, states: np.ndarray) -> np.ndarray:
    """(...) bool: states inside the goal box, under this task's face rule."""
    return in_goal(states, goal_faces=self.goal_faces)
