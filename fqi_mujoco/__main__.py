"""`python -m fqi_mujoco`: the command line."""

import sys

from fqi_mujoco.app.cli import main

sys.exit(main())
