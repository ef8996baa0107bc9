"""Partitions read from the physics: one dimension per qpos and qvel entry, in joint order.

The rules, so that no partition of a MuJoCo model is typed by hand:
- the state is qpos followed by qvel, each in joint order (`algorithm.state`);
- a hinge without a range is cyclic with period 2 pi;
- a ranged joint (hinge or slide) is bounded by its range;
- a slide without a range needs bounds from the caller;
- velocity bounds are the caller's (part of a problem's spec);
- dimension names are the joint names (velocities get a trailing "'");
- free and ball joints are refused: their quaternions are no product of intervals.
"""

from collections.abc import Mapping, Sequence
import dataclasses
import enum
from typing import Any

import mujoco
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm import state
from fqi_mujoco.algorithm.partition import ProductPartition, TriangularPartition
from fqi_mujoco.errors import ValidationError

__all__ = ["Spacing", "partition_from_physics"]

_PACKED_POWER = 2.0  # Bounded dimensions: u -> sign(u) |u|^2 on [-1, 1].
_PACKED_POWER_CYCLIC = 1.5  # Angles: the same, gentler, so the far side keeps some cores.


class Spacing(enum.Enum):
  """How a dimension's cores are placed between its bounds: evenly, or packed towards the
  centre."""

  EVEN = "even"  # Evenly spaced cores.
  PACKED = "packed"  # Cores bunched towards the centre (the goal of most suite tasks).


@dataclasses.dataclass(frozen=True)
class StateDimension:
  """One coordinate of x = (qpos, qvel).

  Attributes:
    name: the joint's name, with a trailing "'" for a velocity.
    joint: the joint's name.
    velocity: whether this is a qvel entry.
    period: 2 pi for an unlimited hinge's angle, else None.
    bounds: the joint's range for a ranged joint's position, else None.
  """

  name: str
  joint: str
  velocity: bool
  period: float | None
  bounds: tuple[float, float] | None


def state_dimensions(model: Any) -> list[StateDimension]:
  """The D = nq + nv dimensions of a model's state, qpos then qvel, in joint order.

  Raises:
    ValidationError: free or ball joints, or a joint without a name.
  """
  model = state.raw_model(model)
  state.state_size(model)  # Refuses free and ball joints.
  positions, velocities = [], []
  for j in range(model.njnt):
    name = model.joint(j).name
    if not name:
      raise ValidationError(f"joint {j} has no name; a partition names its dimensions by joint")
    hinge = int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)
    limited = bool(model.jnt_limited[j])
    bounds = (float(model.jnt_range[j, 0]), float(model.jnt_range[j, 1])) if limited else None
    period = 2 * np.pi if hinge and not limited else None
    positions.append(StateDimension(name, name, False, period, bounds))
    velocities.append(StateDimension(f"{name}'", name, True, None, None))
  return positions + velocities


def spaced_cores(
  size: int, low: float, high: float, spacing: Spacing, *, cyclic: bool
) -> np.ndarray:
  """`size` cores on [low, high] (cyclic: [low, high), high the same point as low).

  Packed cores are denser towards the centre; a centre core exists when size is odd
  (bounded) or even (cyclic: then -pi and 0 are both cores).
  """
  if cyclic:
    u = np.linspace(-1.0, 1.0, size, endpoint=False)
    if spacing is Spacing.PACKED:
      u = np.sign(u) * np.abs(u) ** _PACKED_POWER_CYCLIC
  else:
    u = np.linspace(-1.0, 1.0, size)
    if spacing is Spacing.PACKED:
      u = np.sign(u) * np.abs(u) ** _PACKED_POWER
  centre, half = (low + high) / 2, (high - low) / 2
  return centre + half * u


def _per_dimension(value: Any, n: int, what: str) -> list[Any]:
  if isinstance(value, (str, Spacing)) or not isinstance(value, Sequence):
    return [value] * n
  if len(value) != n:
    raise ValidationError(f"{what} must have one entry per dimension ({n}), got {len(value)}")
  return list(value)


def _range(
  dim: Any, bound: float | None, position_bounds: Mapping[str, tuple[float, float]]
) -> tuple[float, float, bool]:
  """(low, high, cyclic) of a dimension's spaced cores: +-its velocity bound, the given
  position bounds, the circle for a hinge, or the joint's range.

  Raises:
    ValidationError: a bad bound, or a slide without a range or given bounds.
  """
  if bound is not None:
    if not (np.isfinite(bound) and bound > 0):
      raise ValidationError(f"velocity_bounds: {dim.name} needs a positive bound, got {bound}")
    low, high, cyclic = -bound, bound, False
  elif dim.joint in position_bounds:
    low, high = (float(v) for v in position_bounds[dim.joint])
    cyclic = False
  elif dim.period is not None:
    low, high, cyclic = -np.pi, np.pi, True
  elif dim.bounds is not None:
    (low, high), cyclic = dim.bounds, False
  else:
    raise ValidationError(
      f"joint {dim.joint!r} is a slide without a range: give its bounds in position_bounds"
    )
  if not (np.isfinite(low) and np.isfinite(high) and low < high):
    raise ValidationError(f"{dim.name}: bounds must be finite with low < high, got ({low}, {high})")
  return low, high, cyclic


def partition_from_physics(
  physics: Any,
  *,
  sizes: Sequence[int],
  velocity_bounds: float | Sequence[float],
  spacing: Spacing | str | Sequence[Spacing | str] = Spacing.EVEN,
  position_bounds: Mapping[str, tuple[float, float]] | None = None,
  cores: Mapping[str, Sequence[float]] | None = None,
) -> ProductPartition:
  """The product partition of a model's state, its dimensions read from the joints.

  Args:
    physics: a dm_control Physics (or an MjModel).
    sizes: (D,) cores per dimension, qpos then qvel.
    velocity_bounds: +-bound per velocity dimension (one number for all, or nv numbers).
    spacing: even or packed, for all dimensions or one per dimension.
    position_bounds: (low, high) by joint name, for slides without a range, or to override
      a joint's range.
    cores: explicit cores by dimension name (e.g. the paper's hand-placed ones), instead of
      spaced ones; their dimension's cyclicity still comes from the joint.

  Raises:
    ValidationError: a size below 2, a missing or bad bound, an unknown name.
  """
  dims = state_dimensions(physics.model if hasattr(physics, "model") else physics)
  n = len(dims)
  sizes = list(sizes)
  if len(sizes) != n:
    names = [d.name for d in dims]
    raise ValidationError(
      f"sizes must give one core count per state dimension {names}, got {len(sizes)}"
    )
  spacings = [Spacing(s) for s in _per_dimension(spacing, n, "spacing")]
  n_velocities = sum(d.velocity for d in dims)
  v_bounds = _per_dimension(velocity_bounds, n_velocities, "velocity_bounds")
  position_bounds = dict(position_bounds or {})
  cores = dict(cores or {})
  known = {d.joint for d in dims}
  for name in position_bounds:
    if name not in known:
      raise ValidationError(f"position_bounds names no joint: {name!r} (joints: {sorted(known)})")
  for name in cores:
    if name not in {d.name for d in dims}:
      raise ValidationError(
        f"cores names no dimension: {name!r} (dimensions: {[d.name for d in dims]})"
      )
  out, k = [], 0
  for dim, size, spacing_d in zip(dims, sizes, spacings):
    if dim.name in cores:
      out.append(
        TriangularPartition(np.asarray(cores[dim.name], dtype=float), dim.period, dim.name)
      )
      k += dim.velocity
      continue
    size = validation.integer(f"sizes: {dim.name}", size, low=2, note="cores")
    bound = float(v_bounds[k]) if dim.velocity else None
    k += dim.velocity
    low, high, cyclic = _range(dim, bound, position_bounds)
    period = dim.period if cyclic else None
    out.append(
      TriangularPartition(
        spaced_cores(int(size), low, high, spacing_d, cyclic=cyclic), period, dim.name
      )
    )
  return ProductPartition(out)
