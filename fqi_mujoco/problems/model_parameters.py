"""The plant's independent physical parameters, and which MjModel fields each one scales.

The robustness criterion `model` scales one parameter of the plant at a time while every
controller keeps its nominal model. A parameter is a name and the fields it multiplies;
after scaling, `mj_setConst` re-derives what MuJoCo computes from them at compile time
(subtree masses, the inverse weights, actuator_acc0, the reference positions' quantities),
so the scaled plant is what compiling the scaled MJCF would give for those fields.

- The paper's arm (Table I), per link (upper_arm, forearm):
  - `mass`: body_mass;
  - `inertia`: body_inertia (the moment about the centre of mass; all three entries);
  - `length`: the link's length with its centre of mass: body_ipos of the link, the
    child's body_pos (the elbow sits at the upper arm's end), the link's capsule
    (geom_pos, and geom_size[1], its half-length) and the sites on the link;
  - `damping`: the joint's dof_damping (Table I's b).
- dm_control's suite tasks:
  - `mass` of each body with mass: body_mass and body_inertia together (a denser body; a
    lone mass change with the inertia fixed is not a body that exists);
  - `damping` of each joint with nonzero damping: its dofs' dof_damping (a zero damping
    scaled is still zero: that parameter is left out).
"""

from collections.abc import Callable
import dataclasses

import mujoco
import numpy as np

from fqi_mujoco.algorithm import state
from fqi_mujoco.errors import ValidationError

__all__ = ["Parameter", "parameters_of", "scaled", "ARM_MODEL"]

ARM_MODEL = "two_link_arm"
_ARM_LINKS = ("upper_arm", "forearm")


@dataclasses.dataclass(frozen=True)
class Parameter:
  """One independent physical parameter of a model.

  Attributes:
    name: e.g. "upper_arm.mass", "hinge.damping".
    fields: the MjModel fields it scales, for the report.
    scale: scale(model, factor) multiplies those fields of the (raw) model in place.
  """

  name: str
  fields: str
  scale: Callable[[mujoco.MjModel, float], None] = dataclasses.field(repr=False, compare=False)


def _arm_parameters(model: mujoco.MjModel) -> list[Parameter]:
  out = []
  for link in _ARM_LINKS:
    body = model.body(link).id
    joint = model.jnt_dofadr[model.body_jntadr[body]]
    children = [b for b in range(model.nbody) if model.body_parentid[b] == body and b != body]
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
    capsules = [g for g in geoms if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE]
    sites = [s for s in range(model.nsite) if model.site_bodyid[s] == body]

    def mass(m: mujoco.MjModel, f: float, b: int = body) -> None:
      m.body_mass[b] *= f

    def inertia(m: mujoco.MjModel, f: float, b: int = body) -> None:
      m.body_inertia[b] *= f

    def length(
      m: mujoco.MjModel,
      f: float,
      b: int = body,
      children: list[int] = children,
      capsules: list[int] = capsules,
      sites: list[int] = sites,
    ) -> None:
      m.body_ipos[b] *= f
      for c in children:
        m.body_pos[c] *= f
      for g in capsules:
        m.geom_pos[g] *= f
        m.geom_size[g, 1] *= f
      for s in sites:
        m.site_pos[s] *= f

    def damping(m: mujoco.MjModel, f: float, dof: int = joint) -> None:
      m.dof_damping[dof] *= f

    out += [
      Parameter(f"{link}.mass", "body_mass", mass),
      Parameter(f"{link}.inertia", "body_inertia", inertia),
      Parameter(
        f"{link}.length",
        "body_ipos, the child's body_pos, the capsule's geom_pos and geom_size[1], site_pos",
        length,
      ),
      Parameter(f"{link}.damping", "dof_damping", damping),
    ]
  return out


def _suite_parameters(model: mujoco.MjModel) -> list[Parameter]:
  out = []
  for body in range(1, model.nbody):
    if model.body_mass[body] <= 0:
      continue

    def mass(m: mujoco.MjModel, f: float, b: int = body) -> None:
      m.body_mass[b] *= f
      m.body_inertia[b] *= f

    out.append(Parameter(f"{model.body(body).name}.mass", "body_mass, body_inertia", mass))
  for joint in range(model.njnt):
    start = model.jnt_dofadr[joint]
    width = {0: 6, 1: 3}.get(int(model.jnt_type[joint]), 1)  # free, ball, slide/hinge
    dofs = list(range(start, start + width))
    if not np.any(model.dof_damping[dofs] > 0):
      continue

    def damping(m: mujoco.MjModel, f: float, dofs: list[int] = dofs) -> None:
      m.dof_damping[dofs] *= f

    out.append(Parameter(f"{model.joint(joint).name}.damping", "dof_damping", damping))
  return out


def parameters_of(model: object) -> list[Parameter]:
  """The model's independent parameters (the arm's Table I ones, or the suite rule)."""
  raw = state.raw_model(model)
  name = bytes(raw.names).split(b"\0", 1)[0].decode()
  return _arm_parameters(raw) if name == ARM_MODEL else _suite_parameters(raw)


def scaled(physics: object, parameter: str, factor: float) -> Parameter:
  """Scales `parameter` of physics's model by `factor` in place and re-derives constants.

  Raises:
    ValidationError: an unknown parameter, or a factor that is not positive and finite.
  """
  if not (np.isfinite(factor) and factor > 0):
    raise ValidationError(f"a model parameter's factor must be positive, got {factor}")
  found = {p.name: p for p in parameters_of(physics.model)}  # type: ignore[attr-defined]
  if parameter not in found:
    raise ValidationError(f"unknown model parameter {parameter!r}; this model has {sorted(found)}")
  model = state.raw_model(physics.model)  # type: ignore[attr-defined]
  data = physics.data.ptr if hasattr(physics.data, "ptr") else physics.data  # type: ignore[attr-defined]
  found[parameter].scale(model, factor)
  mujoco.mj_setConst(model, data)
  physics.forward()  # type: ignore[attr-defined]
  return found[parameter]
