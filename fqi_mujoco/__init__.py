"""fqi-mujoco: fuzzy Q-iteration (Busoniu et al., FUZZ-IEEE 2007) on MuJoCo and dm_control."""

import importlib.metadata

try:
  __version__ = importlib.metadata.version("fqi-mujoco")  # The one home: pyproject.toml.
except importlib.metadata.PackageNotFoundError:  # Imported from a tree that is not installed.
  __version__ = "0+unknown"
