"""Any registered problem's dm_control task as a Gymnasium environment (a thin wrapper).

A wrapper of our own rather than shimmy's: it is 80 lines, keeps the dm_control task's
seeding (`task_kwargs={"random": seed}`, the evaluation protocol's), and brings in no
further pins. Each action is checked as the benchmark checks it
(`algorithm.action_check`: an array of numbers of the actuators' shape, finite) and, as
the arm's own task does, refused outside the action space (up to float32's rounding of
its bounds); `step` after the episode ended is refused until `reset`. Observations are
the task's own, flattened in their key order (the arm's: angles, then velocities);
actions are the task's bounded action spec; an episode ends at the task's time limit
(`truncated`; the suite's tasks never terminate early, a task whose last step has
discount 0 does: `terminated`). `render_mode="rgb_array"` renders off-screen (EGL) from
the task's camera.
"""

from typing import Any

from dm_control.rl import control
import gymnasium
import numpy as np

from fqi_mujoco.algorithm.action_check import checked_action
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import environments

__all__ = ["DmControlEnv"]


class DmControlEnv(gymnasium.Env):
  """A dm_control task (ours or the suite's) as a Gymnasium environment.

  Args:
    domain, task: the task, as `fqi_mujoco.problems.environments.load` takes it.
    task_kwargs: passed to the task (not `random`: `reset(seed=...)` seeds it).
    render_mode: None or "rgb_array".
    width, height, camera_id: the rendered frames.
  """

  metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

  def __init__(
    self,
    domain: str,
    task: str,
    task_kwargs: dict[str, Any] | None = None,
    render_mode: str | None = None,
    width: int = 320,
    height: int = 240,
    camera_id: int = 0,
  ):
    if render_mode not in (None, "rgb_array"):
      raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
    self.domain, self.task, self.render_mode = domain, task, render_mode
    self._task_kwargs = dict(task_kwargs or {})
    self._size, self._camera = (height, width), camera_id
    self._env = self._load(None)
    self._ended = True  # Until the first reset.
    spec = self._env.action_spec()
    self.action_space = gymnasium.spaces.Box(
      spec.minimum.astype(np.float32), spec.maximum.astype(np.float32), dtype=np.float32
    )
    size = sum(int(np.prod(s.shape)) for s in self._env.observation_spec().values())
    self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (size,), dtype=np.float64)
    self.metadata = {**self.metadata, "render_fps": round(1.0 / self._env.control_timestep())}

  def _load(self, seed: int | None) -> control.Environment:
    kwargs = {**self._task_kwargs, **({} if seed is None else {"random": seed})}
    return environments.load(self.domain, self.task, task_kwargs=kwargs)

  @staticmethod
  def _flat(observation: dict[str, Any]) -> np.ndarray:
    return np.concatenate([np.asarray(v, dtype=np.float64).ravel() for v in observation.values()])

  def reset(
    self, *, seed: int | None = None, options: dict[str, Any] | None = None
  ) -> tuple[np.ndarray, dict[str, Any]]:
    super().reset(seed=seed)
    if seed is not None:  # The task's own seeding: the same start as the protocol's seed.
      self._env = self._load(seed)
    time_step = self._env.reset()
    self._ended = False
    return self._flat(time_step.observation), {}

  def _checked(self, action: Any) -> np.ndarray:
    spec = self._env.action_spec()
    value, clipped = checked_action(action, spec)  # Raises BadAction, a ValueError.
    # The float32 action space's bounds are the task's rounded; past that is out of range.
    slack = 1e-6 * (spec.maximum - spec.minimum)
    raw = np.asarray(action, dtype=float)
    if clipped and (np.any(raw < spec.minimum - slack) or np.any(raw > spec.maximum + slack)):
      raise ValidationError(
        f"action must lie in the action space [{spec.minimum}, {spec.maximum}], got {raw}"
      )
    return value

  def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
    if self._ended:
      raise ValidationError(
        "step() after the episode ended (terminated or truncated): call reset() first"
      )
    time_step = self._env.step(self._checked(action))
    terminated = bool(time_step.last() and time_step.discount == 0.0)
    truncated = bool(time_step.last() and not terminated)
    self._ended = terminated or truncated
    return self._flat(time_step.observation), float(time_step.reward), terminated, truncated, {}

  def render(self) -> np.ndarray | None:
    if self.render_mode is None:
      return None
    height, width = self._size
    return self._env.physics.render(height=height, width=width, camera_id=self._camera)

  @property
  def state(self) -> np.ndarray:
    """(D,) the plant's (qpos, qvel): what the benchmark's controllers observe."""
    physics = self._env.physics
    return np.concatenate([physics.data.qpos, physics.data.qvel])
