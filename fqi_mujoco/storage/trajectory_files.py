"""A closed-loop trajectory as a file (.npz): what the benchmarks keep to film it later."""

import dataclasses
import pathlib

import numpy as np

from fqi_mujoco.algorithm import closed_loop
from fqi_mujoco.storage.atomic import atomic_path

__all__ = ["save", "load"]


def save(path: pathlib.Path, trajectory: closed_loop.Trajectory) -> pathlib.Path:
  """Writes the trajectory's arrays to path (.npz), atomically, making its folder."""
  arrays = {f.name: getattr(trajectory, f.name) for f in dataclasses.fields(trajectory)}
  for optional in ("in_goal", "clipped"):
    if arrays[optional] is None:
      del arrays[optional]
  path.parent.mkdir(parents=True, exist_ok=True)
  with atomic_path(path) as tmp:
    np.savez(tmp, **arrays)
  return path


def load(path: pathlib.Path) -> closed_loop.Trajectory:
  """The trajectory `save` wrote."""
  with np.load(path) as f:
    return closed_loop.Trajectory(
      times=f["times"],
      states=f["states"],
      actions=f["actions"],
      rewards=f["rewards"],
      in_goal=f.get("in_goal"),
      gamma=float(f["gamma"]),
      clipped=f.get("clipped"),
    )
