"""`python -m fqi_mujoco`: the command line."""

import sys

from fqi_mujoco.cli.main import console

sys.exit(console())
