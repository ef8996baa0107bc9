"""Parallel (Algorithm 1) and serial (Algorithm 2) fuzzy Q-iteration on a built model."""

from collections.abc import Callable
import dataclasses
import enum
import time

import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm import sweeps
from fqi_mujoco.algorithm.fuzzy_model import FuzzyModel
from fqi_mujoco.errors import ValidationError

__all__ = [
  "Algorithm",
  "Status",
  "QIterationResult",
  "q_iteration",
  "parallel_q_iteration",
  "serial_q_iteration",
  "DEFAULT_EPS",
]

# The one home of the solver's defaults (the command line and the studies read them).
# eps = 1e-7: once ||theta_l+1 - theta_l||_inf <= eps, ||theta_l+1 - theta*||_inf <=
# gamma eps / (1 - gamma), which at the paper's gamma = 0.98 is 4.9e-6, inside Fig. 4's 1e-5.
DEFAULT_EPS = 1e-7
DEFAULT_MAX_ITERATIONS = 10_000

Callback = Callable[[int, np.ndarray], object]


class Algorithm(enum.Enum):
  PARALLEL = "parallel"  # Algorithm 1: theta_{l+1} = PTF(theta_l).
  SERIAL = "serial"  # Algorithm 2: in place, i outer, j inner, sets in the partition's order.


class Status(enum.Enum):
  CONVERGED = "converged"  # ||theta_{l+1} - theta_l||_inf <= eps.
  MAX_ITERATIONS = "max_iterations"  # Stopped at max_iterations without converging.


@dataclasses.dataclass(frozen=True)
class IterationLog:
  """One sweep: its number l (1-based), ||theta_l - theta_{l-1}||_inf, seconds since start."""

  iteration: int
  delta: float
  elapsed_s: float


@dataclasses.dataclass(frozen=True, eq=False)
class QIterationResult:
  """The outcome of fuzzy Q-iteration.

  Attributes:
    theta: (N, M) the last iterate.
    algorithm: parallel or serial.
    status: converged or stopped at max_iterations.
    iterations: sweeps done.
    log: one IterationLog per sweep.
    gamma, eps: the settings used.
  """

  theta: np.ndarray
  algorithm: Algorithm
  status: Status
  iterations: int
  log: tuple[IterationLog, ...]
  gamma: float
  eps: float

  @property
  def converged(self) -> bool:
    return self.status is Status.CONVERGED

  @property
  def deltas(self) -> np.ndarray:
    return np.array([entry.delta for entry in self.log])

  @property
  def solve_seconds(self) -> float:
    return self.log[-1].elapsed_s if self.log else 0.0


def q_iteration(
  model: FuzzyModel,
  *,
  algorithm: Algorithm | str,
  gamma: float,
  eps: float = DEFAULT_EPS,
  max_iterations: int = DEFAULT_MAX_ITERATIONS,
  theta0: np.ndarray | None = None,
  callback: Callback | None = None,
  n_threads: int | None = None,
) -> QIterationResult:
  """Runs fuzzy Q-iteration until ||theta_{l+1} - theta_l||_inf <= eps.

  Args:
    model: the built model (rewards and next-state memberships).
    algorithm: "parallel" (Algorithm 1) or "serial" (Algorithm 2).
    gamma: discount, 0 <= gamma < 1.
    eps: stopping threshold on the inf-norm change, > 0.
    max_iterations: at most this many sweeps, >= 1.
    theta0: (N, M) initial parameters, default zeros.
    callback: called as callback(l, theta_l) after sweep l with a read-only view.
    n_threads: threads of the parallel sweep (default all of numba's); the serial sweep
      is sequential by its nature and always uses one. The setting is numba's, per
      calling thread, and restored on return.

  Returns:
    The result; not converging within max_iterations is its status, not an exception.

  Raises:
    ValidationError: a bad argument, naming it.
  """
  try:
    algorithm = Algorithm(algorithm)
  except ValueError:
    raise ValidationError(
      f"algorithm must be one of {[a.value for a in Algorithm]}, got {algorithm!r}"
    ) from None
  gamma = validation.discount("gamma", gamma)
  eps = float(validation.number("eps", eps, above=0, finite=True))
  max_iterations = validation.integer("max_iterations", max_iterations, low=1)
  shape = (model.n_sets, model.n_actions)
  if theta0 is None:
    theta = np.zeros(shape)
  else:
    theta = np.array(theta0, dtype=np.float64, order="C")
    if theta.shape != shape:
      raise ValidationError(f"theta0 must have shape {shape}, got {theta.shape}")
    if not np.isfinite(theta).all():
      raise ValidationError("theta0 must be finite")
  sweeps.kernels(
    model.n_actions, model.layout, model.partition.ndim
  )  # Compiled or loaded before the clock starts.
  with sweeps.threads(n_threads):
    return _iterate(model, algorithm, theta, gamma, eps, max_iterations, callback)


def _iterate(
  model: FuzzyModel,
  algorithm: Algorithm,
  theta: np.ndarray,
  gamma: float,
  eps: float,
  max_iterations: int,
  callback: Callback | None,
) -> QIterationResult:
  serial_sweep, parallel_sweep = sweeps.kernels(model.n_actions, model.layout, model.partition.ndim)
  spare = np.empty_like(theta)
  args = (model.rewards, gamma, *model.sweep_arrays())
  order = model.sweep_order()
  log = []
  status = Status.MAX_ITERATIONS
  start = time.perf_counter()
  for iteration in range(1, max_iterations + 1):
    if algorithm is Algorithm.SERIAL:
      delta = serial_sweep(theta, *args)
    else:
      delta = parallel_sweep(theta, spare, *args, order)
      theta, spare = spare, theta
    log.append(IterationLog(iteration, float(delta), time.perf_counter() - start))
    if callback is not None:
      view = theta.view()
      view.flags.writeable = False
      callback(iteration, view)
    if delta <= eps:
      status = Status.CONVERGED
      break
  return QIterationResult(
    theta=theta,
    algorithm=algorithm,
    status=status,
    iterations=len(log),
    log=tuple(log),
    gamma=gamma,
    eps=eps,
  )


def parallel_q_iteration(
  model: FuzzyModel,
  *,
  gamma: float,
  eps: float = DEFAULT_EPS,
  max_iterations: int = DEFAULT_MAX_ITERATIONS,
  theta0: np.ndarray | None = None,
  callback: Callback | None = None,
  n_threads: int | None = None,
) -> QIterationResult:
  """Algorithm 1 (parallel, Jacobi): every theta_{l+1} from theta_l alone.

  Args:
    model: the built model (`build_model`).
    gamma: discount, 0 <= gamma < 1.
    eps: stop when ||theta_{l+1} - theta_l||_inf <= eps, > 0.
    max_iterations: at most this many sweeps, >= 1.
    theta0: (N, M) initial parameters, default zeros.
    callback: called as callback(l, theta_l) after sweep l with a read-only view.
    n_threads: threads of the sweep (default all of numba's; restored on return).

  Returns:
    QIterationResult: theta, its iterations and whether it converged (not converging
      within max_iterations is its status, not an exception).

  Raises:
    ValidationError: a bad argument, naming it.
  """
  return q_iteration(
    model,
    algorithm=Algorithm.PARALLEL,
    gamma=gamma,
    eps=eps,
    max_iterations=max_iterations,
    theta0=theta0,
    callback=callback,
    n_threads=n_threads,
  )


def serial_q_iteration(
  model: FuzzyModel,
  *,
  gamma: float,
  eps: float = DEFAULT_EPS,
  max_iterations: int = DEFAULT_MAX_ITERATIONS,
  theta0: np.ndarray | None = None,
  callback: Callback | None = None,
) -> QIterationResult:
  """Algorithm 2 (serial, Gauss-Seidel): each theta_{l+1}[i, j] from the entries already
  updated in this sweep; sequential by its nature, one thread.

  Args:
    model: the built model (`build_model`).
    gamma: discount, 0 <= gamma < 1.
    eps: stop when ||theta_{l+1} - theta_l||_inf <= eps, > 0.
    max_iterations: at most this many sweeps, >= 1.
    theta0: (N, M) initial parameters, default zeros.
    callback: called as callback(l, theta_l) after sweep l with a read-only view.

  Returns:
    QIterationResult: theta, its iterations and whether it converged (not converging
      within max_iterations is its status, not an exception).

  Raises:
    ValidationError: a bad argument, naming it.
  """
  return q_iteration(
    model,
    algorithm=Algorithm.SERIAL,
    gamma=gamma,
    eps=eps,
    max_iterations=max_iterations,
    theta0=theta0,
    callback=callback,
  )
