"""The settings of the paper's experiment (Section VI), and partitions of the same shape."""

from collections.abc import Sequence

import numpy as np

from fqi_mujoco.algorithm.partition import ProductPartition, TriangularPartition
from fqi_mujoco.errors import ValidationError

__all__ = [
  "ANGLE_CORES_DEG",
  "VELOCITY_CORES_DEG",
  "GAMMA",
  "X0",
  "STARTS",
  "TUNING_STARTS",
  "arm_partition",
]

# Table / Section VI: 12 angle cores on the circle (180 = -180), 7 velocity cores.
ANGLE_CORES_DEG = (-180, -130, -80, -30, -15, -5, 0, 5, 15, 30, 80, 130)
VELOCITY_CORES_DEG = (-360, -180, -30, 0, 30, 180, 360)  # deg/s
GAMMA = 0.98
X0 = (-np.pi, -np.pi, 0.0, 0.0)  # Fig. 3's initial state [a1, a2, a1', a2'].
DOMAIN, TASK = "two_link_arm", "stabilize"
SECONDS = 10.0  # A closed-loop run of the arm, s (Fig. 3's duration).
# The arm's scored starts: Fig. 3's x0, then 30 rest states (q1 in -150..150 by 60 deg,
# q2 in -144..144 by 72 deg), the consistency study's and the benchmark's.
_REST_DEGREES = [(a1, a2) for a1 in (-150, -90, -30, 30, 90, 150) for a2 in (-144, -72, 0, 72, 144)]
STARTS = (
  X0,
  *((float(np.deg2rad(a1)), float(np.deg2rad(a2)), 0.0, 0.0) for a1, a2 in _REST_DEGREES),
)
# The arm's tuning starts, at rest, halfway between the scored rest starts' grid, so that
# no setting is chosen on a start it is scored on.
_TUNING_DEGREES = [(-120, -108), (-60, 36), (0, 180), (60, -36), (120, 108)]
TUNING_STARTS = tuple(
  (float(np.deg2rad(a1)), float(np.deg2rad(a2)), 0.0, 0.0) for a1, a2 in _TUNING_DEGREES
)
N_ACTIONS = 9  # {-tau_max, 0, tau_max} per joint.
FIG4_TOLERANCE = 1e-5  # Fig. 4's plotted tolerance on ||theta_l - theta*||_inf.


def arm_cores(
  angle_cores_deg: Sequence[float] | np.ndarray = ANGLE_CORES_DEG,
  velocity_cores_deg: Sequence[float] | np.ndarray = VELOCITY_CORES_DEG,
) -> tuple[tuple[str, tuple[float, ...]], ...]:
  """The arm's cores, checked and in radians, per joint dimension (qpos then qvel).

  The one place the arm's cores in degrees become radians: `arm_partition`, the
  registered problem and `solve --angle-cores` all go through it.

  Args:
    angle_cores_deg: strictly increasing angle cores, deg, within one turn.
    velocity_cores_deg: strictly increasing velocity cores, deg/s, within the arm's
      velocity bound +-360 deg/s (the saturation), which the outer cores may reach.

  Returns:
    ((joint, cores), ...) for shoulder, elbow, shoulder', elbow' (rad, rad/s).

  Raises:
    ValidationError: bad cores, naming the option and in its units.
  """
  angles = np.asarray(angle_cores_deg, dtype=float)
  velocities = np.asarray(velocity_cores_deg, dtype=float)
  _check_cores(angles, "angle_cores_deg", "deg", period=360.0)
  _check_cores(velocities, "velocity_cores_deg", "deg/s", bound=_MAX_VELOCITY_DEG_S)
  a = tuple(float(v) for v in np.deg2rad(angles))
  w = tuple(float(v) for v in np.deg2rad(velocities))
  return (("shoulder", a), ("elbow", a), ("shoulder'", w), ("elbow'", w))


def arm_partition(
  angle_cores_deg: Sequence[float] | np.ndarray = ANGLE_CORES_DEG,
  velocity_cores_deg: Sequence[float] | np.ndarray = VELOCITY_CORES_DEG,
) -> ProductPartition:
  """The 4-D partition over [a1, a2, a1', a2']: cyclic angles, bounded velocities.

  Args and raises: as `arm_cores`.
  """
  cores = arm_cores(angle_cores_deg, velocity_cores_deg)
  names = ("a1", "a2", "a1'", "a2'")
  return ProductPartition(
    [
      TriangularPartition(np.array(c), 2 * np.pi if d < 2 else None, name)
      for d, ((_, c), name) in enumerate(zip(cores, names))
    ]
  )


_MAX_VELOCITY_DEG_S = 360.0  # The arm's velocities saturate at 2 pi rad/s.


def _check_cores(
  cores: np.ndarray,
  option: str,
  unit: str,
  *,
  period: float | None = None,
  bound: float | None = None,
) -> None:
  """The partition's own checks, worded in the option's units rather than radians."""
  shown = ",".join(f"{c:g}" for c in cores)
  if cores.ndim != 1 or cores.size < 2:
    raise ValidationError(f"{option} must hold at least two values ({unit}), got {shown!r}")
  if not np.isfinite(cores).all():
    raise ValidationError(f"{option} must be finite ({unit}), got {shown!r}")
  if np.any(np.diff(cores) <= 0):
    raise ValidationError(f"{option} must be strictly increasing ({unit}), got {shown!r}")
  if period is not None and not cores[-1] < cores[0] + period:
    raise ValidationError(
      f"{option} must fit in one turn, last < first + {period:g} {unit}, got {shown!r}"
    )
  if bound is not None and (cores[0] < -bound or cores[-1] > bound):
    raise ValidationError(
      f"{option} must lie within the velocity bound +-{bound:g} {unit} "
      f"(velocities saturate there), got {shown!r}"
    )


def scaled_arm_partition(n_angle: int, n_velocity: int) -> ProductPartition:
  """A partition like the paper's with n_angle and n_velocity cores per dimension.

  Cores are spread evenly: angles over the circle from -180 deg, velocities over
  [-360, 360] deg/s. An even n_angle and an odd n_velocity put cores at the goal, 0; unlike
  the paper's hand-placed cores, these do not crowd around it.
  """
  if n_angle < 2 or n_velocity < 2:
    raise ValidationError(f"n_angle and n_velocity must be >= 2, got {n_angle}, {n_velocity}")
  return arm_partition(
    np.linspace(-180, 180, n_angle, endpoint=False), np.linspace(-360, 360, n_velocity)
  )
