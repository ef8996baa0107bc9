"""The factored sweeps' prefetches of theta's rows: hints that change no value."""

import numba
import numpy as np
import pytest

from fqi_mujoco.algorithm import sweeps
from fqi_mujoco.algorithm.fuzzy_model import factored
from fqi_mujoco.algorithm.prefetch import prefetch
from fqi_mujoco.errors import ValidationError
from support.problems import small_model

_GAMMA = 0.98


def test_the_prefetches_change_no_bit_of_any_sweep():
  compact = factored(small_model())
  arrays, order = compact.sweep_arrays(), compact.sweep_order()
  n = compact.partition.ndim
  # hints=True: the prefetches at this small size too (the solver's start past 32 MiB).
  serial, parallel = sweeps.kernels(compact.n_actions, "factored", n, hints=True)
  serial_plain, parallel_plain = sweeps.kernels(compact.n_actions, "factored", n, hints=False)
  _, parallel_auto = sweeps.kernels(compact.n_actions, "factored", n)
  block = sweeps.block_kernel(compact.n_actions, "factored", n)
  theta = np.random.default_rng(3).normal(0, 10, (compact.n_sets, compact.n_actions))
  for _ in range(3):
    a, b = theta.copy(), theta.copy()
    assert serial(a, compact.rewards, _GAMMA, *arrays) == serial_plain(
      b, compact.rewards, _GAMMA, *arrays
    )
    np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64))
    out, out_plain = np.empty_like(theta), np.empty_like(theta)
    delta = parallel(theta, out, compact.rewards, _GAMMA, *arrays, order)
    assert delta == parallel_plain(theta, out_plain, compact.rewards, _GAMMA, *arrays, order)
    np.testing.assert_array_equal(out.view(np.int64), out_plain.view(np.int64))
    parallel_auto(theta, out_plain, compact.rewards, _GAMMA, *arrays, order)
    np.testing.assert_array_equal(out.view(np.int64), out_plain.view(np.int64))
    # The block sweep of the rows from `first` on, from the block's own memberships.
    first = compact.n_sets // 3
    rows = slice(first * compact.n_actions, None)
    part = np.empty_like(theta[first:])
    block_arrays = (arrays[0][rows], arrays[1][rows], arrays[2])
    block(theta, part, compact.rewards[first:], _GAMMA, *block_arrays, first)
    np.testing.assert_array_equal(part.view(np.int64), out[first:].view(np.int64))
    theta = out


def test_a_prefetch_past_the_array_changes_nothing_and_does_not_fault():
  @numba.njit
  def hinted_sum(theta, rows):
    for row in rows:
      prefetch(theta, row, 0)
    return theta.sum()

  theta = np.arange(12.0).reshape(4, 3)
  before = theta.copy()
  assert hinted_sum(theta, np.array([0, 3, 4, 1000, -5])) == before.sum()
  np.testing.assert_array_equal(theta, before)


def test_only_the_hinted_factored_module_prefetches_every_line_of_every_corner_row():
  hinted = sweeps.generated_source(9, "factored", 4)
  assert "\nHINT_FROM_BYTES = 33554432\n" in hinted  # 32 MiB of theta, by default.
  assert "\nHINT_FROM_BYTES = 0\n" in sweeps.generated_source(9, "factored", 4, hints=True)
  # 16 corners, each row of 9 float64 spanning the lines of its columns 0 and 8.
  assert hinted.count("    prefetch(theta, ") == 32
  assert hinted.count(", 0)\n") >= 16 and hinted.count(", 8)\n") == 16
  assert "prefetch(theta, " not in sweeps.generated_source(9, "factored", 4, hints=False)
  assert "prefetch(theta, " not in sweeps.generated_source(9)  # CSR: no hints.
  assert sweeps.generated_source(3, "factored", 2).count("    prefetch(theta, ") == 8  # 0, 2.


def test_the_module_key_covers_the_prefetch_intrinsic(monkeypatch):
  source = sweeps.generated_source(9, "factored", 4)
  key = sweeps._digest(source, numba.__version__)
  monkeypatch.setattr(sweeps, "_PREFETCH_SOURCE", sweeps._PREFETCH_SOURCE + "\n# edited\n")
  assert sweeps._digest(source, numba.__version__) != key


def test_hints_must_be_none_or_a_bool():
  with pytest.raises(ValidationError, match=r"hints must be None, True or False, got 1"):
    sweeps.kernels(9, "factored", 4, hints=1)  # type: ignore[arg-type]
