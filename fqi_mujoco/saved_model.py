"""Save and load a solved model as one .npz: theta, cores, actions and what they belong to."""

import dataclasses
import hashlib
import json
import os
import pathlib
import zipfile

import numpy as np

from fqi_mujoco.atomic import atomic_path
from fqi_mujoco.partition import ProductPartition, TriangularPartition
from fqi_mujoco.policy import GreedyPolicy, InterpolatedPolicy

__all__ = ["SavedModel", "save", "save_result", "load", "model_fingerprint"]

FORMAT_VERSION = 1
_KEYS = ("format_version", "theta", "cores", "actions", "gamma", "eps", "iterations",
         "converged", "algorithm", "dim_names", "dim_periods", "dim_sizes", "dim_cores",
         "domain", "task", "task_kwargs_json", "model_fingerprint")


def model_fingerprint(physics) -> str:
  """A hash of the compiled model's dynamics: what a theta is only valid for."""
  model = physics.model.ptr if hasattr(physics.model, "ptr") else physics.model
  h = hashlib.sha256()
  for name in ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos",
               "body_quat", "jnt_type", "jnt_axis", "jnt_pos", "dof_damping",
               "dof_armature", "dof_frictionloss", "actuator_gear", "actuator_ctrlrange",
               "actuator_gainprm", "actuator_biasprm", "opt.timestep", "opt.integrator",
               "opt.gravity"):
    value = getattr(model.opt, name[4:]) if name.startswith("opt.") else getattr(model, name)
    h.update(name.encode())
    h.update(np.ascontiguousarray(value, dtype=np.float64).tobytes())
  return h.hexdigest()


@dataclasses.dataclass(frozen=True, eq=False)
class SavedModel:
  """A loaded solution: theta (N x M), its partition and actions, and its provenance."""
  theta: np.ndarray
  partition: ProductPartition
  actions: np.ndarray
  gamma: float
  eps: float
  iterations: int
  converged: bool
  algorithm: str
  domain: str
  task: str
  task_kwargs: dict
  model_fingerprint: str

  def policy(self, kind: str = "interpolated"):
    """The paper's "interpolated" policy or the "greedy" discrete one."""
    kinds = {"interpolated": InterpolatedPolicy, "greedy": GreedyPolicy}
    if kind not in kinds:
      raise ValueError(f"kind must be one of {sorted(kinds)}, got {kind!r}")
    return kinds[kind](self.partition, self.theta, self.actions)

  def check_matches(self, env) -> None:
    """Raises ValueError unless env's model is the one this theta was solved for."""
    found = model_fingerprint(env.physics)
    if found != self.model_fingerprint:
      raise ValueError(f"this model was solved for a MuJoCo model with fingerprint "
                       f"{self.model_fingerprint[:12]}, the environment's is {found[:12]}")


def save(path: str | os.PathLike, *, theta: np.ndarray, partition: ProductPartition,
         actions: np.ndarray, gamma: float, eps: float, iterations: int, converged: bool,
         algorithm: str, domain: str, task: str, task_kwargs: dict, physics) -> pathlib.Path:
  """Writes the .npz atomically (a temporary file renamed into place). Returns the path."""
  path = pathlib.Path(path)
  if path.suffix != ".npz":
    raise ValueError(f"path must end in .npz, got {str(path)!r}")
  arrays = dict(
      format_version=FORMAT_VERSION, theta=np.asarray(theta, dtype=float),
      cores=partition.cores, actions=np.asarray(actions, dtype=float), gamma=gamma, eps=eps,
      iterations=iterations, converged=converged, algorithm=str(algorithm),
      dim_names=np.array([d.name for d in partition.dimensions]),
      dim_periods=np.array([np.nan if d.period is None else d.period
                            for d in partition.dimensions]),
      dim_sizes=np.array(partition.shape),
      dim_cores=np.concatenate([d.cores for d in partition.dimensions]),
      domain=domain, task=task, task_kwargs_json=json.dumps(task_kwargs, sort_keys=True),
      model_fingerprint=model_fingerprint(physics))
  with atomic_path(path) as tmp:
    np.savez(tmp, **arrays)
  return path


def save_result(path: str | os.PathLike, result, model, *, domain: str, task: str,
                task_kwargs: dict, physics) -> pathlib.Path:
  """`save` for a `q_iteration.QIterationResult` solved on a `fuzzy_model.FuzzyModel`."""
  return save(path, theta=result.theta, partition=model.partition, actions=model.actions,
              gamma=result.gamma, eps=result.eps, iterations=result.iterations,
              converged=result.converged, algorithm=result.algorithm.value, domain=domain,
              task=task, task_kwargs=task_kwargs, physics=physics)


def load(path: str | os.PathLike) -> SavedModel:
  """Reads a .npz written by `save`.

  Raises:
    ValueError: the file is truncated, not an npz, of another format, or inconsistent.
  """
  path = pathlib.Path(path)
  try:
    with np.load(path, allow_pickle=False) as f:
      missing = [k for k in _KEYS if k not in f.files]
      if missing:
        raise ValueError(f"{path} is not a saved fqi-mujoco model: missing {missing}")
      data = {k: f[k] for k in _KEYS}
  except (zipfile.BadZipFile, EOFError, OSError) as e:
    if isinstance(e, FileNotFoundError):
      raise
    raise ValueError(f"{path} is truncated or not an .npz file: {e}") from e
  if int(data["format_version"]) != FORMAT_VERSION:
    raise ValueError(f"{path} has format version {int(data['format_version'])}, this "
                     f"version reads {FORMAT_VERSION}")
  sizes = data["dim_sizes"].astype(int)
  if sizes.sum() != data["dim_cores"].size:
    raise ValueError(f"{path} is inconsistent: dim_sizes and dim_cores disagree")
  splits = np.split(data["dim_cores"], np.cumsum(sizes)[:-1])
  partition = ProductPartition([
      TriangularPartition(c, None if np.isnan(p) else float(p), str(n))
      for c, p, n in zip(splits, data["dim_periods"], data["dim_names"])])
  theta, actions = data["theta"], data["actions"]
  if not np.array_equal(partition.cores, data["cores"]):
    raise ValueError(f"{path} is inconsistent: its cores are not its partition's")
  if theta.shape != (partition.n_sets, len(actions)):
    raise ValueError(f"{path} is inconsistent: theta has shape {theta.shape}, expected "
                     f"({partition.n_sets}, {len(actions)})")
  return SavedModel(
      theta=theta, partition=partition, actions=actions, gamma=float(data["gamma"]),
      eps=float(data["eps"]), iterations=int(data["iterations"]),
      converged=bool(data["converged"]), algorithm=str(data["algorithm"]),
      domain=str(data["domain"]), task=str(data["task"]),
      task_kwargs=json.loads(str(data["task_kwargs_json"])),
      model_fingerprint=str(data["model_fingerprint"]))
