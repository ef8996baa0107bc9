"""Save and load a solved model as one .npz: theta, cores, actions and what they belong to."""

import dataclasses
import hashlib
import json
import os
import pathlib
from typing import Any
import zipfile

from dm_control.rl import control
import numpy as np

from fqi_mujoco.algorithm import model_fields, state
from fqi_mujoco.algorithm.fuzzy_model import FuzzyModel
from fqi_mujoco.algorithm.partition import ProductPartition, TriangularPartition
from fqi_mujoco.algorithm.policy import GreedyPolicy, InterpolatedPolicy, PolicyKind
from fqi_mujoco.algorithm.q_iteration import QIterationResult
from fqi_mujoco.algorithm.state import raw_model
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.storage.atomic import atomic_path

__all__ = ["SavedModel", "save", "save_result", "load"]

FORMAT_VERSION = 2  # 2: the fingerprint covers the whole model and the control period.
_KEYS = (
  "format_version",
  "theta",
  "cores",
  "actions",
  "gamma",
  "eps",
  "iterations",
  "converged",
  "algorithm",
  "dim_names",
  "dim_periods",
  "dim_sizes",
  "dim_cores",
  "domain",
  "task",
  "task_kwargs_json",
  "control_timestep",
  "action_repeat",
  "n_qpos",
  "model_fingerprint",
)


def model_fingerprint(env: control.Environment) -> str:
  """A hash of everything that changes env's dynamics: what a theta is only valid for.

  It covers every field of the compiled MjModel and its options, except those that only
  affect rendering (cameras, lights, materials, textures, colours, names, keyframes), and
  the environment's control period.
  """
  model = raw_model(env.physics.model)
  h = hashlib.sha256()
  for name, value in model_fields.dynamics_fields(model):
    h.update(name.encode())
    array = np.ascontiguousarray(value)
    h.update(str(array.dtype).encode())
    h.update(array.tobytes())
  h.update(b"control_timestep")
  h.update(np.float64(env.control_timestep()).tobytes())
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
  task_kwargs: dict[str, Any]
  control_timestep: float
  action_repeat: int
  n_qpos: int
  model_fingerprint: str

  @property
  def model_control_period(self) -> float:
    """The model's control period, s: action_repeat control steps of the environment."""
    return self.control_timestep * self.action_repeat

  def policy(
    self,
    kind: PolicyKind | str = PolicyKind.INTERPOLATED,
  ) -> InterpolatedPolicy | GreedyPolicy:
    """The paper's "interpolated" policy or the "greedy" discrete one."""
    try:
      kind = PolicyKind(kind)
    except ValueError:
      raise ValidationError(
        f"kind must be one of {[k.value for k in PolicyKind]}, got {kind!r}"
      ) from None
    cls = InterpolatedPolicy if kind is PolicyKind.INTERPOLATED else GreedyPolicy
    return cls(self.partition, self.theta, self.actions)

  def check_matches(self, env: control.Environment) -> None:
    """Raises ValidationError unless env's dynamics are the ones this theta was solved for."""
    found = model_fingerprint(env)
    if found != self.model_fingerprint:
      raise ValidationError(
        f"this model was solved for MuJoCo dynamics with fingerprint "
        f"{self.model_fingerprint[:12]}, the environment's is {found[:12]} (another "
        f"model, model option or control period)"
      )


def save(
  path: str | os.PathLike[str],
  *,
  theta: np.ndarray,
  partition: ProductPartition,
  actions: np.ndarray,
  gamma: float,
  eps: float,
  iterations: int,
  converged: bool,
  algorithm: str,
  domain: str,
  task: str,
  task_kwargs: dict[str, Any],
  env: control.Environment,
  action_repeat: int = 1,
) -> pathlib.Path:
  """Writes the .npz atomically (a temporary file renamed into place). Returns the path.

  The file records what scoring it needs: the domain, task and task_kwargs to make its
  environment, that environment's control period (which the fingerprint covers), the
  model's action repeat, and the state layout: the dimension names and how many of the
  dimensions are qpos (the rest are qvel), so that any interpolation can read theta.

  Raises:
    ValidationError: the path does not end in .npz, or theta is not finite.
  """
  path = pathlib.Path(path)
  if path.suffix != ".npz":
    raise ValidationError(f"path must end in .npz, got {str(path)!r}")
  theta = np.asarray(theta, dtype=float)
  if not np.isfinite(theta).all():
    raise ValidationError("theta must be finite to be saved")
  arrays = dict(
    format_version=FORMAT_VERSION,
    theta=theta,
    cores=partition.cores,
    actions=np.asarray(actions, dtype=float),
    gamma=gamma,
    eps=eps,
    iterations=iterations,
    converged=converged,
    algorithm=str(algorithm),
    dim_names=np.array([d.name for d in partition.dimensions]),
    dim_periods=np.array([np.nan if d.period is None else d.period for d in partition.dimensions]),
    dim_sizes=np.array(partition.shape),
    dim_cores=np.concatenate([d.cores for d in partition.dimensions]),
    domain=domain,
    task=task,
    task_kwargs_json=json.dumps(task_kwargs, sort_keys=True),
    control_timestep=env.control_timestep(),
    action_repeat=action_repeat,
    n_qpos=state.raw_model(env.physics.model).nq,
    model_fingerprint=model_fingerprint(env),
  )
  with atomic_path(path) as tmp:
    np.savez(tmp, **arrays)
  return path


def save_result(
  path: str | os.PathLike[str],
  result: QIterationResult,
  model: FuzzyModel,
  *,
  domain: str,
  task: str,
  task_kwargs: dict[str, Any],
  env: control.Environment,
) -> pathlib.Path:
  """`save` for a solver result on a built model."""
  return save(
    path,
    theta=result.theta,
    partition=model.partition,
    actions=model.actions,
    gamma=result.gamma,
    eps=result.eps,
    iterations=result.iterations,
    converged=result.converged,
    algorithm=result.algorithm.value,
    domain=domain,
    task=task,
    task_kwargs=task_kwargs,
    env=env,
    action_repeat=model.action_repeat,
  )


def _what_it_is(head: bytes) -> str:
  """A name for the kind of file that starts with `head`, for error messages."""
  kinds = (
    (b"\x93NUMPY", "a .npy array file"),
    (b"\x89PNG", "a PNG image"),
    (b"PK\x03\x04", "a truncated or damaged zip archive"),
    (b"{", "JSON text"),
    (b"[", "JSON text"),
  )
  return next(
    (name for magic, name in kinds if head.startswith(magic)),
    "empty" if not head else "unrecognised bytes",
  )


def _read_arrays(path: pathlib.Path) -> dict[str, np.ndarray]:
  if not path.exists():
    raise ValidationError(f"{path} does not exist")
  if not path.is_file():
    raise ValidationError(f"{path} is not a file")
  with open(path, "rb") as f:
    head = f.read(8)
  if not zipfile.is_zipfile(path):
    raise ValidationError(
      f"{path} is not a saved fqi-mujoco model (.npz): it is {_what_it_is(head)}, perhaps truncated"
    )
  try:
    with np.load(path, allow_pickle=False) as f:
      missing = [k for k in _KEYS if k not in f.files]
      if missing:
        raise ValidationError(
          f"{path} is not a saved fqi-mujoco model of format {FORMAT_VERSION}: missing {missing}"
        )
      return {k: f[k] for k in _KEYS}
  except (zipfile.BadZipFile, EOFError, OSError, ValueError) as e:
    if isinstance(e, ValidationError):
      raise
    raise ValidationError(f"{path} is a truncated or damaged .npz file: {e}") from None


def _real_finite(path: pathlib.Path, name: str, value: np.ndarray) -> np.ndarray:
  if not (np.issubdtype(value.dtype, np.floating) or np.issubdtype(value.dtype, np.integer)):
    raise ValidationError(
      f"{path} is damaged: {name} must hold real numbers, got dtype {value.dtype}"
    )
  if not np.isfinite(value).all():
    raise ValidationError(f"{path} is damaged: {name} has non-finite values (NaN or inf)")
  return value.astype(float)


def load(path: str | os.PathLike[str]) -> SavedModel:
  """Reads a .npz written by `save`.

  Raises:
    ValidationError: the file is missing, truncated, not an npz, of another format, holds
      non-finite or complex values, or is inconsistent; the message names the file.
  """
  path = pathlib.Path(path)
  data = _read_arrays(path)
  if int(data["format_version"]) != FORMAT_VERSION:
    raise ValidationError(
      f"{path} has format version {int(data['format_version'])}, this "
      f"version reads {FORMAT_VERSION}"
    )
  theta = _real_finite(path, "theta", data["theta"])
  actions = _real_finite(path, "actions", data["actions"])
  dim_cores = _real_finite(path, "dim_cores", data["dim_cores"])
  sizes = data["dim_sizes"].astype(int)
  if sizes.sum() != dim_cores.size:
    raise ValidationError(f"{path} is inconsistent: dim_sizes and dim_cores disagree")
  splits = np.split(dim_cores, np.cumsum(sizes)[:-1])
  try:
    partition = ProductPartition(
      [
        TriangularPartition(c, None if np.isnan(p) else float(p), str(n))
        for c, p, n in zip(splits, data["dim_periods"], data["dim_names"])
      ]
    )
  except ValidationError as e:
    raise ValidationError(f"{path} is inconsistent: {e}") from None
  if not np.array_equal(partition.cores, data["cores"]):
    raise ValidationError(f"{path} is inconsistent: its cores are not its partition's")
  if theta.ndim != 2 or theta.shape != (partition.n_sets, len(actions)):
    raise ValidationError(
      f"{path} is inconsistent: theta has shape {theta.shape}, expected "
      f"({partition.n_sets}, {len(actions)})"
    )
  try:
    task_kwargs = json.loads(str(data["task_kwargs_json"]))
  except json.JSONDecodeError as e:
    raise ValidationError(f"{path} is damaged: task_kwargs_json is not JSON ({e})") from None
  if not isinstance(task_kwargs, dict):
    raise ValidationError(
      f"{path} is damaged: task_kwargs_json must hold a JSON object, "
      f"got {type(task_kwargs).__name__}"
    )
  return SavedModel(
    theta=theta,
    partition=partition,
    actions=actions,
    gamma=float(data["gamma"]),
    eps=float(data["eps"]),
    iterations=int(data["iterations"]),
    converged=bool(data["converged"]),
    algorithm=str(data["algorithm"]),
    domain=str(data["domain"]),
    task=str(data["task"]),
    task_kwargs=task_kwargs,
    control_timestep=float(data["control_timestep"]),
    action_repeat=int(data["action_repeat"]),
    n_qpos=int(data["n_qpos"]),
    model_fingerprint=str(data["model_fingerprint"]),
  )
