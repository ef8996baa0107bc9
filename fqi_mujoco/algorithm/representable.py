"""Refusing the tasks whose state is more than (qpos, qvel), before a model is built.

Fuzzy Q-iteration's model maps a partitioned x = (qpos, qvel) to the next one. A task that
keeps state elsewhere gives a wrong model with no message, so these are errors:
- actuators with activation state (na > 0), which a transition from a core would start
  at 0 whatever the real activation;
- mocap bodies, which a task moves outside the state;
- episode set-ups that change the model (a target redrawn in the model each episode, as in
  reacher): the model of one episode is not the next one's.
"""

from dm_control.rl import control
import mujoco

from fqi_mujoco.algorithm import model_fields, state
from fqi_mujoco.errors import ValidationError

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.


def check_state_is_qpos_qvel(env: control.Environment) -> None:
  """Raises ValidationError, naming what is missing from the state, unless it is (qpos, qvel)."""
  model = state.raw_model(env.physics.model)
  state.state_size(model)
  if model.na:
    names = [
      model.actuator(i).name or str(i)
      for i in range(model.nu)
      if int(model.actuator_dyntype[i]) != int(mujoco.mjtDyn.mjDYN_NONE)
    ]
    raise ValidationError(
      f"the model has activation state (na = {model.na}, actuators {names}), which is not "
      f"part of (qpos, qvel); fuzzy Q-iteration cannot represent it"
    )
  if model.nmocap:
    names = [model.body(b).name or str(b) for b in range(model.nbody) if model.body_mocapid[b] >= 0]
    raise ValidationError(
      f"the model has mocap bodies {names}, whose poses are not part of (qpos, qvel); "
      f"fuzzy Q-iteration cannot represent them"
    )


def reset_for_building(env: control.Environment) -> None:
  """Resets env twice, so a model is built from the dynamics its episodes really have.

  An episode's set-up may change the model (finger's sets the hinge damping); building
  before any reset would use the XML's values. Comparing the two resets finds set-ups that
  change it differently each episode.

  Raises:
    ValidationError: the two episodes have different dynamics (naming the fields).
  """
  env.reset()
  first = model_fields.dynamics_fields(env.physics.model)
  env.reset()
  changed = model_fields.changed_fields(first, model_fields.dynamics_fields(env.physics.model))
  if changed:
    raise ValidationError(
      f"the task changes the model from one episode to the next ({', '.join(changed)}): "
      f"state that (qpos, qvel) does not hold, such as a target drawn at each reset; "
      f"fuzzy Q-iteration cannot represent it"
    )
