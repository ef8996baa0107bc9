"""The benchmark's entries: the contract, the built-ins, and how an entry is found by name.

- `interface`: the contract (`Controller`, `Preparation`, `EntryOptions`);
- `contract`: its checks at every call, with errors that name the entry;
- `entries`: an entry by name, registered (the `fqi_mujoco.controllers` entry points, the
  built-ins among them) or `package.module:factory`;
- the built-ins, one module each: `fqi`, `lqr`, `mpc` (predictive sampling), `cem` (the
  cross-entropy method), `ilqg` and `sac`, each with its `make`; what an entry takes on a
  problem beyond its class's defaults is the problem's preset (`problems.presets`);
- `planner_entry`: what the three planners share (their cost, horizon and budget);
- the goal states and planning costs the model-based entries read are the problems'
  (`problems.goals`).
"""

from fqi_mujoco.controllers.entries import (
  Entry,
  as_entry,
  check_entries,
  entry,
  file_name,
  registered,
  split_names,
  split_settings,
)
from fqi_mujoco.controllers.interface import (
  DEFAULT_TRAIN_STEPS,
  Controller,
  EntryOptions,
  Preparation,
)

__all__ = [
  "Controller",
  "DEFAULT_TRAIN_STEPS",
  "Entry",
  "EntryOptions",
  "Preparation",
  "as_entry",
  "check_entries",
  "entry",
  "file_name",
  "registered",
  "split_names",
  "split_settings",
]
