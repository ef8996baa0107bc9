"""The cell store: a kept result is reused only while everything that decides it holds,
the CPU kernels the numeric libraries choose among them."""

import dataclasses

import pytest

from fqi_mujoco.runner import cells
from fqi_mujoco.storage import provenance


@dataclasses.dataclass
class _Cell:
  """A cell that counts its runs."""

  key: str = "one"
  runs: int = 0

  def settings(self):
    return {"n": 1}

  def run(self, log):
    self.runs += 1
    return {"value": 42}


@pytest.fixture
def kernels_as(monkeypatch):
  """Sets what `provenance.kernels()` reports; code(), read once a process, reads it anew."""
  real = provenance.kernels()

  def set_kernels(**changes):
    monkeypatch.setattr(provenance, "kernels", lambda: {**real, **changes})
    provenance._code.cache_clear()

  yield set_kernels
  provenance._code.cache_clear()  # Before monkeypatch restores kernels: read afresh then.


def _why(notes):
  return [note.split("changed since ")[1] for note in notes if "changed since" in note]


def test_a_cell_computed_on_other_cpu_kernels_is_computed_again(tmp_path, kernels_as):
  cell, notes = _Cell(), []
  store = tmp_path / "cells"
  kernels_as()
  for _ in range(2):
    assert cells.run_cells([cell], store=store, log=notes.append)[0]["value"] == 42
  assert cell.runs == 1 and "one already done with the same settings" in notes[-1]
  # The same code on a CPU where numpy dispatches to other kernels (none of AVX-512's).
  kernels_as(numpy_dispatch="X86_V3")
  cells.run_cells([cell], store=store, log=notes.append)
  assert cell.runs == 2 and _why(notes) == ["(numpy_dispatch)"]
  # OpenBLAS told to use another core.
  kernels_as(numpy_dispatch="X86_V3", openblas_env="OPENBLAS_CORETYPE=Zen")
  cells.run_cells([cell], store=store, log=notes.append)
  assert cell.runs == 3 and _why(notes)[-1] == "(openblas_env)"
  cells.run_cells([cell], store=store, log=notes.append)
  assert cell.runs == 3  # Unchanged since: reused.
