"""The tasks as Gymnasium environments: the wrapper (`wrapper.DmControlEnv`) and the ids
(`ids`), registered with Gymnasium when this package is imported:

  import gymnasium
  import fqi_mujoco.gymnasium_envs  # noqa: F401  # Registers the ids.
  env = gymnasium.make("fqi_mujoco/CartpoleBalance-v0")

or, with no import of ours, `gymnasium.make("fqi_mujoco:fqi_mujoco/CartpoleBalance-v0")`.
Needs the gym extra (`pip install -e '.[gym]'`).
"""

try:
  import gymnasium  # noqa: F401  # The extra, refused here with its install line.
except ImportError as e:
  raise ImportError(
    f"fqi_mujoco.gymnasium_envs needs Gymnasium, which is not installed ({e}): "
    f"pip install -e '.[gym]'"
  ) from None

from fqi_mujoco.gymnasium_envs import ids

ids.register()
