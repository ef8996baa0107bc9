"""The subcommands: each one a module of this package, found by its command's name."""

import argparse
import importlib
from types import ModuleType

__all__ = ["HELP", "RENDERS", "SUBCOMMANDS", "renders", "subcommand"]

# command -> its module, in the order `--help` lists them.
SUBCOMMANDS = {
  "reproduce": "reproduce",
  "solve": "solve",
  "evaluate": "evaluate",
  "leaderboard": "leaderboard",
  "rollout": "rollout",
  "study": "consistency",
  "benchmark": "benchmark",
  "robustness": "robustness",
  "tune": "tune",
  "specs": "specs",
  "bench": "bench",
}

# command -> its one line in `--help`: data, so that a parser of the other subcommands
# lists them without importing what they run (`main.build_parser(command)`).
HELP = {
  "reproduce": "the paper's experiment end to end (Section VI)",
  "solve": "solve a problem (default: the paper's), save .npz",
  "evaluate": "score a saved model: seeded episodes of its own task",
  "leaderboard": "solve and score every registered problem",
  "rollout": "roll a saved model out from a state; optional video",
  "study": "studies of the paper's open questions",
  "benchmark": "score controllers (fqi, lqr, mpc, yours) by one protocol",
  "robustness": "score controllers on perturbed plants (Real AI Gym's five)",
  "tune": "a baseline's tuning sweep, scored on the tuning seeds and starts only",
  "specs": "print the environment's specs and timing",
  "bench": "time every stage beside its baselines, the ratios measured in one run",
}


# command -> when it renders, read before anything imports MuJoCo (which reads MUJOCO_GL
# once): "always", "never", "no-video" (unless --no-video) or "video" (with --video).
RENDERS = {
  "reproduce": "no-video",
  "solve": "never",
  "evaluate": "video",
  "leaderboard": "no-video",
  "rollout": "video",
  "study": "never",
  "benchmark": "no-video",
  "robustness": "no-video",
  "tune": "never",
  "specs": "never",
  "bench": "always",
}


def renders(command: str, argv: list[str]) -> bool:
  """Whether `fqi-mujoco COMMAND ARGV` renders: its RENDERS and its --video/--no-video,
  read by a parser of those two options alone (the full parser's defaults import MuJoCo).
  No option can be abbreviated, so the names are exact."""
  if command not in RENDERS:
    return False
  flags = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
  flags.add_argument("--video", nargs="?", const=True, default=None)
  flags.add_argument("--no-video", action="store_true")
  given, _ = flags.parse_known_args(argv)
  return {
    "always": True,
    "never": False,
    "no-video": not given.no_video,
    "video": given.video is not None,
  }[RENDERS[command]]


def subcommand(command: str) -> ModuleType:
  """The module of a subcommand (imports mujoco: after the start-up step)."""
  return importlib.import_module(f"fqi_mujoco.cli.{SUBCOMMANDS[command]}")
