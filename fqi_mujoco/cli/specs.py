"""`fqi-mujoco specs`: its options, its run and what it writes."""

import argparse
from typing import Any

import numpy as np

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import durations
from fqi_mujoco.cli import options
from fqi_mujoco.cli.reporter import Reporter
from fqi_mujoco.cli.subcommands import HELP
from fqi_mujoco.problems import paper_setup
from fqi_mujoco.tasks import two_link_arm

MANIFEST = None


def add(sub: Any) -> None:
  """The `specs` subcommand's options."""
  p = sub.add_parser("specs", help=HELP["specs"])
  options.quiet(p)


def run(args: argparse.Namespace, reporter: Reporter) -> int:
  del args, reporter
  env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK)
  a = env.action_spec()
  rows = [
    ("domain / task", f"{paper_setup.DOMAIN} / {paper_setup.TASK}"),
    ("action", f"shape {a.shape}, min {a.minimum.tolist()}, max {a.maximum.tolist()} N m"),
  ]
  rows += [
    (f"observation {k}", f"shape {v.shape}, {v.dtype}") for k, v in env.observation_spec().items()
  ]
  rows += [
    ("control timestep", f"{env.control_timestep()} s"),
    (
      "physics timestep",
      f"{env.physics.timestep()} s ({durations.n_substeps(env)} substeps per control step)",
    ),
    ("time limit", f"{two_link_arm.DEFAULT_TIME_LIMIT} s (default)"),
    (
      "reward",
      f"0 in the goal box |a| <= {np.rad2deg(two_link_arm.ANGLE_TOLERANCE):g} "
      f"deg, |a'| <= {two_link_arm.VELOCITY_TOLERANCE:g} rad/s, else -1",
    ),
  ]
  print(options.table(rows))
  return 0
