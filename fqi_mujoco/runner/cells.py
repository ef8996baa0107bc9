"""A runner of independent solve-and-evaluate cells, locally or on a Ray cluster.

The leaderboard, the consistency study, the benchmark and robustness are grids of cells.
A cell has a stable key, the settings that decide its result, and a `run()` that returns
a JSON-able dict. A result may name files the cell wrote (`outputs`: paths relative to
the run's root, such as its saved models). The runner keeps each result as it finishes
(`STORE/KEY.json`, written atomically, with the settings, the code that computed it
(`provenance.code`: the libraries' versions and this project's source) and the SHA-256 of
each output), and skips a cell whose stored settings and code are the same and whose
outputs are still the files it computed, so an interrupted grid resumes where it stopped
and a file overwritten since (by a run with other settings) makes its cell run again.

Locally the cells run one after the other in this process (each one already uses both
cores); no Ray module is imported. With `engine="ray"`, each cell is a Ray task
(`ray.remote`), scheduled by Ray on a local instance or an existing cluster; the results
are kept in the driver as they arrive. Results must not depend on where a cell ran: the
tests compare the two engines' cells, timings aside.
"""

from collections.abc import Callable, Sequence
import dataclasses
import json
import os
import pathlib
import time
from typing import Any, Protocol

from fqi_mujoco.errors import ValidationError
from fqi_mujoco.storage import json_file, provenance
from fqi_mujoco.storage.results_dir import sha256

__all__: list[str] = []  # Internal to the package: its public face is fqi_mujoco.__all__.

OUTPUTS = "outputs"  # A result's list of the files it wrote, relative to the run's root.

# Keys whose values are measurements of the machine, not results: left out of comparisons.
TIMING_KEYS = ("build_seconds", "solve_seconds", "seconds", "peak_mb", "evaluate_seconds", "worker")


class Cell(Protocol):
  """One independent unit of work."""

  @property
  def key(self) -> str:
    """A stable, file-name-safe identifier."""
    ...

  def settings(self) -> dict[str, Any]:
    """What decides the result (JSON-able): a stored result with other settings is redone."""
    ...

  def run(self, log: Callable[[str], object]) -> dict[str, Any]:
    """Computes the cell's result (JSON-able), reporting its stages to log."""
    ...


def without_timings(result: Any) -> Any:
  """The result with every timing key removed, at any depth (for comparisons)."""
  if isinstance(result, dict):
    return {k: without_timings(v) for k, v in result.items() if k not in TIMING_KEYS}
  if isinstance(result, list):
    return [without_timings(v) for v in result]
  return result


def ray_available() -> bool:
  """Whether the optional Ray extra is installed (`pip install -e '.[ray]'`)."""
  import importlib.util  # noqa: PLC0415

  return importlib.util.find_spec("ray") is not None


def check_engine(engine: str, ray_address: str | None = None) -> None:
  """Refuses an engine that cannot run here, in seconds, before a grid starts.

  Raises:
    ValidationError: an unknown engine, Ray asked for but not installed, or a Ray address
      nothing answers at.
  """
  if engine not in ("local", "ray"):
    raise ValidationError(f"engine must be 'local' or 'ray', got {engine!r}")
  if engine == "ray" and not ray_available():
    raise ValidationError("engine 'ray' needs Ray, which is not installed: pip install -e '.[ray]'")
  if engine == "ray" and ray_address not in (None, "auto"):
    _check_reachable(ray_address)


def _hashes(root: pathlib.Path, result: dict[str, Any]) -> dict[str, str | None]:
  """path -> SHA-256 of each output file the result names (None where it is missing)."""
  out: dict[str, str | None] = {}
  for name in result.get(OUTPUTS, []):
    path = root / name
    out[name] = sha256(path) if path.is_file() else None
  return out


def changed(old: Any, new: dict[str, Any]) -> str:
  """Why stored settings no longer decide the cell, in a few words: the entry whose code
  changed ("myctl:make changed"), or the settings that differ."""
  if not isinstance(old, dict):
    return "its stored record is unreadable"
  keys = [k for k in dict.fromkeys([*new, *old]) if old.get(k) != new.get(k)]
  entry, before = new.get("entry"), old.get("entry")
  if keys == ["entry"] and isinstance(entry, dict) and "name" in entry:
    now = entry.get("source")
    then = before.get("source") if isinstance(before, dict) else None
    modules: list[str] = []
    if isinstance(now, dict) and isinstance(then, dict):
      modules = sorted(m for m in {*now, *then} if now.get(m) != then.get(m))
    which = f" ({', '.join(modules)})" if modules else ""
    return f"{entry['name']}{which} changed since the cell was computed"
  return f"{', '.join(keys)} changed since the cell was computed"


def _stored(
  store: pathlib.Path, root: pathlib.Path, cell: Cell
) -> tuple[dict[str, Any] | None, str | None]:
  """(the stored result if it is still what the cell computes, else None; why not, or None
  where nothing was stored)."""
  path = store / f"{cell.key}.json"
  try:
    record = json.loads(path.read_text())
  except OSError:
    return None, None
  except ValueError:
    return None, "its stored record is unreadable"
  settings = cell.settings()
  if not isinstance(record, dict) or record.get("settings") != settings:
    old = record.get("settings") if isinstance(record, dict) else None
    return None, changed(old, settings)
  code = provenance.code()
  if record.get("code") != code:
    stored = record.get("code")
    before = stored if isinstance(stored, dict) else {}
    what = [k for k in code if before.get(k) != code[k]]
    return None, f"the code that computed it changed since ({', '.join(what)})"
  result = record.get("result")
  if not isinstance(result, dict) or record.get("files") != _hashes(root, result):
    # Its outputs are gone or were overwritten since: not what it computed.
    return None, "its output files changed since the cell was computed"
  return result, None


def _keep(store: pathlib.Path, root: pathlib.Path, cell: Cell, result: dict[str, Any]) -> None:
  hashes = _hashes(root, result)
  missing = [name for name, digest in hashes.items() if digest is None]
  if missing:
    raise RuntimeError(f"cell {cell.key} names outputs it did not write: {missing}")
  record = {
    "settings": cell.settings(),
    "code": provenance.code(),
    "result": result,
    "files": hashes,
  }
  json_file.write_json(store / f"{cell.key}.json", record)


def _prefixed(log: Callable[[str], object], where: str) -> Callable[[str], object]:
  return lambda stage: log(f"{where}: {stage}")


def _run_one(cell: Cell, log: Callable[[str], object] = lambda _: None) -> dict[str, Any]:
  result = cell.run(log)
  result["worker"] = f"{os.uname().nodename}:{os.getpid()}"
  return result


def run_cells(
  cells: Sequence[Cell],
  *,
  store: pathlib.Path,
  root: pathlib.Path | None = None,
  engine: str = "local",
  ray_address: str | None = None,
  log: Callable[[str], object] = lambda _: None,
  progress: Callable[[str, int, int | None], object] = lambda *_: None,
) -> list[dict[str, Any]]:
  """Runs the cells not already done; returns every cell's result, in the cells' order.

  Args:
    cells: the grid; keys must be unique.
    store: where results are kept as they finish.
    root: the folder the results' `outputs` are relative to (default store's parent).
    engine: "local" (this process) or "ray" (Ray tasks).
    ray_address: with engine="ray": None starts a local Ray instance, else an address
      to join (e.g. "ray://head:10001" or "auto").
    log: progress notes: "cell k/n: key ..." as each one starts, finishes or is reused.
    progress: called as progress("cells", done, total) as cells finish (a bar with its
      ETA on a terminal: `app.reporter`).

  Raises:
    ValidationError: duplicate keys, an unknown engine, or Ray asked for but not installed.
  """
  keys = [c.key for c in cells]
  if len(set(keys)) != len(keys):
    raise ValidationError(f"cell keys must be unique, got {keys}")
  check_engine(engine, ray_address)
  store.mkdir(parents=True, exist_ok=True)
  root = store.parent if root is None else root
  results: dict[str, dict[str, Any]] = {}
  todo = []
  for cell in cells:
    done, why = _stored(store, root, cell)
    if done is not None:
      results[cell.key] = done
      log(f"cell {len(results)}/{len(cells)}: {cell.key} already done with the same settings")
    else:
      if why is not None:
        log(f"cell {cell.key} is computed again: {why}")
      todo.append(cell)
  progress("cells", len(results), len(cells))
  if engine == "local":
    started = time.monotonic()
    for cell in todo:
      where = f"cell {len(results) + 1}/{len(cells)}: {cell.key}"
      log(f"{where} running")
      results[cell.key] = _run_one(cell, _prefixed(log, where))
      _keep(store, root, cell, results[cell.key])
      # The ETA is progress's to give (a bar's, or its plain lines in a log): once.
      elapsed = time.monotonic() - started
      log(f"cell {len(results)}/{len(cells)}: {cell.key} done; {elapsed:.0f} s so far")
      progress("cells", len(results), len(cells))
  elif todo:
    _run_on_ray(todo, results, store, root, len(cells), ray_address, log, progress)
  return [results[k] for k in keys]


_CONNECT_TIMEOUT_S = 5.0  # Ray itself retries an unreachable address for minutes.


def _check_reachable(address: str) -> None:
  """Refuses, within a few seconds, a Ray address nothing answers at (host:port, ray://)."""
  import socket  # noqa: PLC0415
  from urllib.parse import urlsplit  # noqa: PLC0415

  parts = urlsplit(address if "://" in address else f"ray://{address}")
  try:
    host, port = parts.hostname, parts.port
  except ValueError:
    host, port = None, None
  if not host or port is None:
    raise ValidationError(
      f"ray_address must be HOST:PORT, ray://HOST:PORT or auto, got {address!r}"
    )
  try:
    socket.create_connection((host, port), timeout=_CONNECT_TIMEOUT_S).close()
  except OSError as e:
    raise ValidationError(
      f"ray_address {address}: no Ray cluster answers there within {_CONNECT_TIMEOUT_S:g} s "
      f"({e.strerror or e})"
    ) from None


def _run_on_ray(
  todo: list[Cell],
  results: dict[str, dict[str, Any]],
  store: pathlib.Path,
  root: pathlib.Path,
  total: int,
  address: str | None,
  log: Callable[[str], object],
  progress: Callable[[str, int, int | None], object],
) -> None:
  import ray  # noqa: PLC0415  # The optional extra: imported only when asked for.

  started_here = not ray.is_initialized()
  if started_here:
    try:
      ray.init(
        address=address, include_dashboard=False, log_to_driver=False, configure_logging=False
      )
    except (ConnectionError, RuntimeError, ValueError) as e:
      first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
      raise ValidationError(
        f"ray_address {address or ''}: cannot start or join Ray: {first}"
      ) from None
  try:
    remote = ray.remote(_run_one)
    pending = {remote.remote(cell): cell for cell in todo}
    log(f"ray: {len(pending)} cells submitted to {ray.cluster_resources().get('CPU', 0):g} CPUs")
    while pending:
      ready, _ = ray.wait(list(pending), num_returns=1)
      cell = pending.pop(ready[0])
      try:
        results[cell.key] = ray.get(ready[0])
      except ray.exceptions.RayTaskError as e:
        if isinstance(e.cause, ValidationError):  # A mistake to fix, not a crash: as locally.
          raise e.cause from None
        raise
      _keep(store, root, cell, results[cell.key])
      log(f"cell {len(results)}/{total}: {cell.key} done on {results[cell.key]['worker']}")
      progress("cells", len(results), total)
  finally:
    if started_here:
      ray.shutdown()


@dataclasses.dataclass(frozen=True)
class Runner:
  """How a grid's cells run: the engine, Ray's address, and where progress goes.

  The one set of options the leaderboard, the study, the benchmark and robustness share.
  """

  engine: str = "local"
  ray_address: str | None = None
  log: Callable[[str], object] = lambda _: None
  progress: Callable[[str, int, int | None], object] = lambda *_: None

  def check(self) -> None:
    """Refuses an engine that cannot run, before the grid starts (see `check_engine`)."""
    check_engine(self.engine, self.ray_address)

  def run(
    self, grid: Sequence[Cell], *, store: pathlib.Path, root: pathlib.Path
  ) -> list[dict[str, Any]]:
    """`run_cells` with these options."""
    return run_cells(
      grid,
      store=store,
      root=root,
      engine=self.engine,
      ray_address=self.ray_address,
      log=self.log,
      progress=self.progress,
    )
