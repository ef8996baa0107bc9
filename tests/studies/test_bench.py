"""`fqi-mujoco bench --quick` runs and reports every documented figure (no timing asserts)."""

import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from fqi_mujoco.studies.speed import table
from support.cli import require_gl


@pytest.mark.slow
def test_quick_bench_reports_every_key(tmp_path):
  require_gl()  # It measures off-screen rendering too.
  out = tmp_path / "bench.json"
  result = subprocess.run(
    [
      sys.executable,
      "-m",
      "fqi_mujoco",
      "bench",
      "--quick",
      "--json",
      str(out),
      "--growth",
      "6:3,8:3",
    ],
    capture_output=True,
    text=True,
    timeout=600,
  )
  assert result.returncode == 0, result.stderr
  assert "build / floor" in result.stdout and "serial / scipy" in result.stdout
  assert "s wall on" in result.stdout  # The end-to-end run's CPU time and its floor.
  report = json.loads(out.read_text())
  assert set(report["machine"]) >= {"cpu", "cores", "python", "mujoco", "numpy", "numba"}
  assert report["run"]["command"].startswith("fqi-mujoco bench --quick")  # How it was made.
  build = report["build"]
  for key in (
    "build_s",
    "floor_s",
    "python_loop_s",
    "mj_step_us",
    "build_over_floor",
    "loop_over_build",
  ):
    assert build[key] > 0
  np.testing.assert_allclose(build["build_over_floor"], build["build_s"] / build["floor_s"])
  sweep = report["sweep"]
  for key in ("scipy_ms", "serial_ms", "parallel_ms", "serial_over_scipy", "parallel_over_scipy"):
    assert sweep[key] > 0
  end = report["end_to_end"]
  assert end["wall_s"] > 0 and end["peak_mb"] > 0 and end["cpu_s"] > 0
  assert end["cores"] == len(os.sched_getaffinity(0))
  np.testing.assert_allclose(end["wall_floor_s"], end["cpu_s"] / end["cores"])
  growth = report["growth"]
  assert [g["sets"] for g in growth] == [6 * 6 * 3 * 3, 8 * 8 * 3 * 3]
  for g in growth:
    assert g["transitions"] == 9 * g["sets"] and g["converged"]
    assert g["iterations_to_eps"] > 0 and g["peak_mb"] > 0 and g["us_per_transition"] > 0
  assert report["render"]["fps"] > 0
  suite = report["suite_build"]
  assert suite["problem"] == "cartpole/swingup" and suite["transitions"] == 5**4 * 3
  np.testing.assert_allclose(
    suite["batch_over_rollout"], suite["batch_build_s"] / suite["rollout_s"]
  )
  # The printed table shows the report's own figures.
  assert f"build / floor = {build['build_over_floor']:.2f}" in result.stdout
  assert f"serial / scipy = {sweep['serial_over_scipy']:.2f}" in result.stdout
  for g in growth:
    np.testing.assert_allclose(g["us_per_transition"], g["build_s"] / g["transitions"] * 1e6)
    # Both layouts side by side: the factored one at 8 + 12 D bytes a transition.
    assert g["factored_bytes_per_transition"] == 56.0 < g["csr_bytes_per_transition"]
    assert g["csr_serial_sweep_ms"] > 0 and g["factored_serial_sweep_ms"] > 0
    assert g["factored_parallel_sweep_ms"] > 0
    assert f"| {g['sets']:,} | {g['csr_bytes_per_transition']:.1f} | 56.0 |" in result.stdout
    # The parallel sweep's two orders side by side, with their ratio as printed.
    assert g["parallel_sweep_tiled_ms"] > 0 and g["factored_parallel_sweep_tiled_ms"] > 0
    ratio = g["factored_parallel_sweep_tiled_ms"] / g["factored_parallel_sweep_ms"]
    assert f" | {g['factored_parallel_sweep_tiled_ms']:.2f} | {ratio:.2f} | " in result.stdout
    # The factored sweep with its prefetches and without, alternately, as printed.
    with_ms, without_ms = (g[f"factored_parallel_sweep_{k}_ms"] for k in ("hinted", "unhinted"))
    assert with_ms > 0 and without_ms > 0
    assert f" | {without_ms:.2f} | {with_ms:.2f} | {with_ms / without_ms:.2f} | " in result.stdout


def test_the_table_gives_the_cpu_floor_where_the_report_measured_it():
  # A report made before the bench measured CPU time (the committed ad67b74 run) prints
  # without the line; with the keys, the line gives the run's CPU time and its floor.
  data = pathlib.Path(__file__).parents[2] / "docs" / "results" / "data" / "bench"
  old = json.loads((data / "bench-ad67b74.json").read_text())
  assert "cpu_s" not in old["end_to_end"] and "s wall on" not in table.format_table(old)
  old["end_to_end"].update(cpu_s=5.5, cores=2, wall_floor_s=2.75)
  assert "  CPU 5.50 s (median), so at least 2.75 s wall on 2 cores\n" in table.format_table(old)


def test_bad_sizes_are_a_one_line_error():
  result = subprocess.run(
    [sys.executable, "-m", "fqi_mujoco", "bench", "--quick", "--growth", "12x7"],
    capture_output=True,
    text=True,
    timeout=120,
  )
  assert result.returncode == 2
  assert len(result.stderr.strip().splitlines()) == 1 and "--growth" in result.stderr


def test_an_against_python_without_fqi_mujoco_is_a_one_line_error(tmp_path):
  # Refused before anything is timed: a Python that runs but has no fqi-mujoco installed.
  bare = tmp_path / "bare"
  subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(bare)], check=True)
  result = subprocess.run(
    [sys.executable, "-m", "fqi_mujoco", "bench", "--quick", "--against", str(bare / "bin/python")],
    capture_output=True,
    text=True,
    timeout=120,
  )
  assert result.returncode == 2, result.stderr
  (line,) = result.stderr.strip().splitlines()
  assert "--against" in line and "has no fqi-mujoco installed" in line


@pytest.mark.slow  # Two commands, each run twice by two Pythons: about 20 s.
def test_the_startup_section_times_both_installations_alternately():
  from fqi_mujoco.studies.speed import startup, table

  section = startup.startup_section(sys.executable, 1, lambda _: None)
  ours = section["versions"]["ours"]
  assert section["versions"] == {"ours": ours, "theirs": ours} and section["runs"] == 1
  for name in startup.COMMANDS:
    row = section[name]
    assert row["ours_s"] > 0 and row["theirs_s"] > 0
    np.testing.assert_allclose(row["ours_over_theirs"], row["ours_s"] / row["theirs_s"])
  text = table.startup_table(section)
  assert f"| fqi-mujoco --help | {section['help']['ours_s']:.2f} |" in text
  assert "| fqi-mujoco reproduce --no-video --quiet --out DIR |" in text


def test_the_startup_section_lets_both_installations_run_from_bytecode(monkeypatch):
  # A checkout run with PYTHONDONTWRITEBYTECODE compiles its modules at every start, which
  # an installed release (compiled by pip) never does: the ratio would time the compiler.
  from fqi_mujoco.studies.speed import startup

  monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
  monkeypatch.setenv("PYTHONPATH", "/somewhere/else")
  monkeypatch.setenv("FQI_MUJOCO_PROBE", "kept")
  found = startup._clean_environment()
  assert "PYTHONDONTWRITEBYTECODE" not in found and "PYTHONPATH" not in found
  assert found["FQI_MUJOCO_PROBE"] == "kept"
