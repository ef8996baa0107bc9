"""The benchmark's entries: the contract, the built-ins, and how an entry is found by name.

- `interface`: the contract (`Controller`, `Preparation`, `EntryOptions`);
- `contract`: its checks at every call, with errors that name the entry;
- `entries`: an entry by name, registered (the `fqi_mujoco.controllers` entry points, the
  built-ins among them) or `package.module:factory`;
- the built-ins, one module each: `fqi`, `lqr`, `mpc`, `sac`, each with its `make` and
  its tuned settings as its class's defaults (per problem where they differ: `sac.PRESETS`);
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
]
