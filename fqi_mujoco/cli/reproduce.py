"""`fqi-mujoco reproduce`: its options, its run and what it writes."""

import argparse
import pathlib
import time
from typing import Any

from fqi_mujoco.cli import options
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.studies import reproduce as repro
from fqi_mujoco.tasks import two_link_arm

MANIFEST = "results.json"
OPTION_NAMES = {"angle_cores_deg": "--angle-cores", "velocity_cores_deg": "--velocity-cores"}


def add(sub: Any) -> None:
  """The `reproduce` subcommand's options."""
  d = repro.Settings()
  goal_faces = [g.value for g in two_link_arm.GoalFaces]
  p = sub.add_parser("reproduce", help=HELP["reproduce"])
  p.add_argument(
    "--out",
    type=str,
    default=str(d.out),
    help=f"directory for everything the run writes; a run replaces it whole (default {d.out}/)",
  )
  p.add_argument("--no-video", action="store_true", help="skip rendering the video")
  p.add_argument(
    "--seconds",
    type=options.positive_float,
    default=d.seconds,
    help=f"closed-loop duration, s (default {d.seconds:g})",
  )
  options.solver_options(p, d)
  options.partition_options(p, d, goal_faces)
  options.video_options(p, d)
  options.quiet(p)


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  start = time.perf_counter()
  if not args.out.strip():  # pathlib would read "" as the current directory.
    raise ValidationError(f"--out must name a directory, got {args.out!r}")
  settings = repro.Settings(
    out=pathlib.Path(args.out),
    eps=args.eps,
    gamma=args.gamma,
    max_iterations=args.max_iterations,
    seconds=args.seconds,
    angle_cores_deg=tuple(args.angle_cores),
    velocity_cores_deg=tuple(args.velocity_cores),
    goal_faces=two_link_arm.goal_faces_of(args.goal_faces),
    video=not args.no_video,
    video_settings=options.video_settings(args),
  )
  results = repro.run(
    settings,
    log=reporter.log,
    warn=reporter.warn,
    progress=reporter.progress,
  )
  loop = results["closed_loop"]
  rows = [
    ("sets x actions", f"{results['n_sets']} x {results['n_actions']}"),
    ("model build", f"{results['build_seconds']:.2f} s"),
    ("theta*", f"Bellman residual {results['theta_star_residual']:.1e}"),
  ]
  for name in ("serial", "parallel"):
    r = results[name]
    within = r["iterations_to_tolerance"]
    rows.append(
      (
        name,
        f"{r['iterations']} iterations "
        f"({'converged' if r['converged'] else 'NOT converged'}), "
        f"within {results['tolerance']:g} of theta* at "
        f"{'never' if within is None else f'l = {within}'}, "
        f"{r['solve_seconds']:.2f} s",
      )
    )
  goal = loop["time_to_goal_s"]
  rows += [
    ("goal from x0", "not reached for good" if goal is None else f"{goal:.2f} s"),
    ("discounted return", f"{loop['discounted_return']:.3f}"),
    ("wall time", f"{time.perf_counter() - start:.2f} s"),
    (
      "files",
      f"{args.out}/: results.json, " + ", ".join(f["path"] for f in results["files"].values()),
    ),
  ]
  reporter.end_line()
  print("fqi-mujoco reproduce (Busoniu et al. 2007, Section VI)\n" + options.table(rows))
  return 0
