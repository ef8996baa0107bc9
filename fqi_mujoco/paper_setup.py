"""The settings of the paper's experiment (Section VI), and partitions of the same shape."""

import numpy as np

from fqi_mujoco.partition import ProductPartition, TriangularPartition

__all__ = ["ANGLE_CORES_DEG", "VELOCITY_CORES_DEG", "GAMMA", "X0", "arm_partition",
           "scaled_arm_partition"]

# Table / Section VI: 12 angle cores on the circle (180 = -180), 7 velocity cores.
ANGLE_CORES_DEG = (-180, -130, -80, -30, -15, -5, 0, 5, 15, 30, 80, 130)
VELOCITY_CORES_DEG = (-360, -180, -30, 0, 30, 180, 360)  # deg/s
GAMMA = 0.98
X0 = (-np.pi, -np.pi, 0.0, 0.0)  # Fig. 3's initial state [a1, a2, a1', a2'].
DOMAIN, TASK = "two_link_arm", "stabilize"


def arm_partition(angle_cores_deg=ANGLE_CORES_DEG,
                  velocity_cores_deg=VELOCITY_CORES_DEG) -> ProductPartition:
  """The 4-D partition over [a1, a2, a1', a2']: cyclic angles, bounded velocities."""
  angles = np.deg2rad(np.asarray(angle_cores_deg, dtype=float))
  velocities = np.deg2rad(np.asarray(velocity_cores_deg, dtype=float))
  return ProductPartition([
      TriangularPartition(angles, 2 * np.pi, "a1"), TriangularPartition(angles, 2 * np.pi, "a2"),
      TriangularPartition(velocities, None, "a1'"), TriangularPartition(velocities, None, "a2'")])


def scaled_arm_partition(n_angle: int, n_velocity: int) -> ProductPartition:
  """A partition like the paper's with n_angle and n_velocity cores per dimension.

  Cores are spread evenly: angles over the circle from -180 deg, velocities over
  [-360, 360] deg/s. An even n_angle and an odd n_velocity put cores at the goal, 0; unlike
  the paper's hand-placed cores, these do not crowd around it.
  """
  if n_angle < 2 or n_velocity < 2:
    raise ValueError(f"n_angle and n_velocity must be >= 2, got {n_angle}, {n_velocity}")
  return arm_partition(np.linspace(-180, 180, n_angle, endpoint=False),
                       np.linspace(-360, 360, n_velocity))
