"""The `bench` command's report as the plain-text table it prints."""

from typing import Any

from fqi_mujoco.algorithm.sweep_loops import HINT_FROM_BYTES
from fqi_mujoco.storage import markdown
from fqi_mujoco.studies.speed.bench import TARGETS

__all__ = ["format_table", "ray_table"]


def _cpu_line(end_to_end: dict[str, Any]) -> list[str]:
  """The end-to-end run's CPU time and the wall time it implies; none for a report made
  before the bench measured it (the committed older reports)."""
  if "cpu_s" not in end_to_end:
    return []
  return [
    f"  CPU {end_to_end['cpu_s']:.2f} s (median), so at least "
    f"{end_to_end['wall_floor_s']:.2f} s wall on {end_to_end['cores']} cores"
  ]


def _hints_row(g: dict[str, Any]) -> tuple[str, ...]:
  """A growth point's factored parallel sweep with and without prefetches."""
  with_ms, without_ms = (
    g["factored_parallel_sweep_hinted_ms"],
    g["factored_parallel_sweep_unhinted_ms"],
  )
  return (
    f"{g['sets']:,}",
    f"{g['transitions'] * 8 / 2**20:,.1f}",  # theta: a float64 a transition.
    f"{without_ms:.2f}",
    f"{with_ms:.2f}",
    f"{with_ms / without_ms:.2f}",
    f"{g['transitions'] / with_ms / 1e3:.1f}",
  )


def format_table(report: dict[str, Any]) -> str:
  """The report as the plain-text table the command prints."""
  b, s, e = report["build"], report["sweep"], report["end_to_end"]
  t = TARGETS
  lines = [
    f"machine: {report['machine']['cpu']}, {report['machine']['cores']} cores; "
    f"mujoco {report['machine']['mujoco']}, numba {report['machine']['numba']}",
    "",
    f"model building ({b['transitions']} transitions x {b['substeps']} substeps, "
    f"{b['threads']} threads)",
    f"  ours {b['build_s']:.3f} s | MuJoCo floor {b['floor_s']:.3f} s "
    f"({b['mj_step_us']:.2f} us/step) | Python loop {b['python_loop_s']:.3f} s",
    f"  build / floor = {b['build_over_floor']:.2f} (target <= {t['build_over_floor_max']})"
    f" | loop / build = {b['loop_over_build']:.1f} (target >= {t['loop_over_build_min']})",
    "one sweep",
    f"  serial {s['serial_ms']:.2f} ms | parallel {s['parallel_ms']:.2f} ms | "
    f"scipy {s['scipy_ms']:.2f} ms",
    f"  serial / scipy = {s['serial_over_scipy']:.2f}, parallel / scipy = "
    f"{s['parallel_over_scipy']:.2f} (target <= {t['sweep_over_scipy_max']})",
    f"end to end: {e['command'].strip()}",
    f"  {e['wall_s']:.2f} s wall (median of {e['runs']}; target <= "
    f"{t['reproduce_wall_s_max']}) | {e['peak_mb']:.0f} MB peak (target <= "
    f"{t['reproduce_peak_mb_max']:.0f})",
    *_cpu_line(e),
    "growth",
    markdown.table(
      "sets | transitions | build s | us / transition | serial sweep ms | parallel sweep ms"
      " | serial iterations | wall s | peak MB",
      [
        (
          f"{g['sets']:,}",
          f"{g['transitions']:,}",
          f"{g['build_s']:.2f}",
          f"{g['us_per_transition']:.1f}",
          f"{g['serial_sweep_ms']:.2f}",
          f"{g['parallel_sweep_ms']:.2f}",
          g["iterations_to_eps"],
          f"{g['wall_s']:.1f}",
          f"{g['peak_mb']:,.0f}",
        )
        for g in report["growth"]
      ],
    ).rstrip(),
    # Which theta a report's sweeps started from is not in the report itself (a zeroed one
    # before commit b64a0ae): the Performance page says it of each committed report.
    "growth, the two model layouts side by side (sweeps: median of 3)",
    markdown.table(
      "sets | bytes / transition csr | factored | serial sweep ms csr | factored"
      " | parallel sweep ms csr | factored",
      [
        (
          f"{g['sets']:,}",
          f"{g['csr_bytes_per_transition']:.1f}",
          f"{g['factored_bytes_per_transition']:.1f}",
          f"{g['csr_serial_sweep_ms']:.2f}",
          f"{g['factored_serial_sweep_ms']:.2f}",
          f"{g['parallel_sweep_ms']:.2f}",
          f"{g['factored_parallel_sweep_ms']:.2f}",
        )
        for g in report["growth"]
      ],
    ).rstrip(),
  ]
  lines += [
    "what bounds a sweep (parallel, all cores): backups a second against the memory's floor",
    markdown.table(
      "sets | M backups/s csr | factored | copy GB/s | factored stream floor ms"
      " | all corner rows from memory ms | factored parallel sweep ms",
      [
        (
          f"{g['sets']:,}",
          f"{g['parallel_backups_per_s'] / 1e6:.1f}",
          f"{g['factored_parallel_backups_per_s'] / 1e6:.1f}",
          f"{g['copy_gb_s']:.1f}",
          f"{g['stream_floor_ms']:.2f}",
          f"{g['corner_rows_floor_ms']:.1f}",
          f"{g['factored_parallel_sweep_ms']:.2f}",
        )
        for g in report["growth"]
        if "copy_gb_s" in g
      ],
    ).rstrip(),
  ]
  ordered = [g for g in report["growth"] if "factored_parallel_sweep_tiled_ms" in g]
  if ordered:  # Reports from before the tiled order have no such column.
    lines += [
      "the parallel sweep's order: the partition's own (the solver's) against tile by tile"
      " (alternately, median of 3; the same theta to the last bit)",
      markdown.table(
        "sets | csr in order ms | tiled ms | tiled / in order | factored in order ms"
        " | tiled ms | tiled / in order | factored tiled M backups/s",
        [
          (
            f"{g['sets']:,}",
            f"{g['parallel_sweep_ms']:.2f}",
            f"{g['parallel_sweep_tiled_ms']:.2f}",
            f"{g['parallel_sweep_tiled_ms'] / g['parallel_sweep_ms']:.2f}",
            f"{g['factored_parallel_sweep_ms']:.2f}",
            f"{g['factored_parallel_sweep_tiled_ms']:.2f}",
            f"{g['factored_parallel_sweep_tiled_ms'] / g['factored_parallel_sweep_ms']:.2f}",
            f"{g['factored_tiled_backups_per_s'] / 1e6:.1f}",
          )
          for g in ordered
        ],
      ).rstrip(),
    ]
  hinted = [g for g in report["growth"] if "factored_parallel_sweep_unhinted_ms" in g]
  if hinted:  # Reports from before the prefetches have no such column.
    lines += [
      "the factored parallel sweep prefetching theta's rows at every size and not at all"
      " (alternately, median of 3, the partition's order; the same theta to the last bit;"
      f" the solver's sweeps prefetch past {HINT_FROM_BYTES >> 20} MiB of theta)",
      markdown.table(
        "sets | theta MB | without ms | with ms | with / without | M backups/s with",
        [_hints_row(g) for g in hinted],
      ).rstrip(),
    ]
  u = report["suite_build"]
  lines += [
    f"suite model build: {u['problem']}, {u['transitions']} transitions",
    f"  rollout alone {u['rollout_s']:.2f} s | with batch rewards {u['batch_build_s']:.2f} s "
    f"({u['batch_over_rollout']:.2f}x; target <= {t['suite_build_over_rollout_max']}) | "
    f"with get_reward {u['generic_build_s']:.2f} s ({u['generic_over_rollout']:.1f}x)",
  ]
  p = report["planner"]
  lines += [
    f"planner: mpc on {p['problem']}, K {p['samples']} x {p['horizon_s']} s "
    f"({p['physics_steps']:,} physics steps)",
    f"  one plan {p['plan_ms']:.2f} ms | raw mujoco.rollout {p['rollout_ms']:.2f} ms | "
    f"plan / rollout = {p['plan_over_rollout']:.2f} (target <= {p['target_max']})",
  ]
  r = report["render"]
  lines.append(f"rendering ({r['backend']}): {r['fps']:.1f} frames/s at {r['width']}x{r['height']}")
  if "ray_solve" in report:
    lines.append(ray_table(report["ray_solve"]))
  if "startup" in report:
    lines.append(startup_table(report["startup"]))
  return "\n".join(lines)


def startup_table(section: dict[str, Any]) -> str:
  """The start-up comparison (`startup.startup_section`) as text."""
  v = section["versions"]
  rows = [
    (
      section[name]["command"],
      f"{section[name]['ours_s']:.2f}",
      f"{section[name]['theirs_s']:.2f}",
      f"{section[name]['ours_over_theirs']:.2f}",
    )
    for name in ("help", "reproduce")
  ]
  head = (
    f"start-up: {v['ours']} against {v['theirs']} ({section['against']}), medians of "
    f"{section['runs']} alternate runs; reproduce's target <= {TARGETS['reproduce_wall_s_max']} s"
  )
  table = markdown.table(f"command | {v['ours']} s | {v['theirs']} s | ours / theirs", rows)
  return f"{head}\n{table.rstrip()}"


def ray_table(section: dict[str, Any]) -> str:
  """The Ray solve's section (`ray_speed`) as text: a line and a table per worker count."""
  rows = [
    (
      w["workers"],
      f"{w['iterations_per_s']:.1f}",
      f"{w['bytes_per_iteration'] / 1e6:.2f}",
      ", ".join(f"{b:.1f}" for b in w["block_mb"]),
    )
    for w in section["rows"]
  ]
  head = (
    f"Algorithm 1 on Ray ({section['sets']:,} sets x {section['actions']} actions; theta "
    f"equal to the local solve's bit for bit): local parallel "
    f"{section['local_iterations_per_s']:.1f} iterations/s"
  )
  table = markdown.table("workers | iterations/s | MB moved / iteration | block MB", rows)
  return f"{head}\n{table.rstrip()}"
