"""The subcommands: each one a module of this package, found by its command's name."""

import importlib
from types import ModuleType

__all__ = ["SUBCOMMANDS", "subcommand"]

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


def subcommand(command: str) -> ModuleType:
  """The module of a subcommand (imports mujoco: after the start-up step)."""
  return importlib.import_module(f"fqi_mujoco.cli.{SUBCOMMANDS[command]}")
