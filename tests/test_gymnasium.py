"""The tasks as Gymnasium environments: registered by `import fqi_mujoco`, checked by Gymnasium."""

import os
import subprocess
import sys

import numpy as np
import pytest

from fqi_mujoco import gymnasium_ids
from fqi_mujoco.experiments import environments
from support.cli import require_gl


def _gymnasium():
  try:
    import gymnasium
  except ImportError:
    if os.environ.get("CI"):
      pytest.fail("gymnasium is not installed on this CI machine: install '.[gym]'")
    pytest.skip("gymnasium is not installed (pip install -e '.[gym]')")
  return gymnasium


def test_import_fqi_mujoco_registers_the_ids_without_importing_gymnasium():
  code = (
    "import sys, fqi_mujoco\n"
    "print('gymnasium' in sys.modules)\n"
    "import gymnasium\n"
    "print(sorted(i for i in gymnasium.envs.registry if i.startswith('fqi_mujoco/')))\n"
    "print(type(gymnasium.__loader__).__name__, type(gymnasium.__spec__.loader).__name__)\n"
  )
  _gymnasium()
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
  lines = result.stdout.strip().splitlines()
  assert lines[0] == "False"  # The command line never pays for Gymnasium.
  assert lines[1] == str(sorted(gymnasium_ids.IDS))
  assert "_RegisteringLoader" not in lines[2]  # Gymnasium keeps its own loader.


@pytest.mark.parametrize("env_id", sorted(gymnasium_ids.IDS))
def test_every_id_passes_gymnasiums_checker(env_id):
  gymnasium = _gymnasium()
  from gymnasium.utils.env_checker import check_env

  import fqi_mujoco  # noqa: F401  # Registers the ids.

  env = gymnasium.make(env_id)
  check_env(env.unwrapped, skip_render_check=True)
  # reset(seed=s) starts where the evaluation protocol's episode seeded s starts.
  domain, task = gymnasium_ids.IDS[env_id]
  observation, _ = env.reset(seed=7)
  expected = environments.load(domain, task, task_kwargs={"random": 7}).reset().observation
  np.testing.assert_array_equal(
    observation, np.concatenate([np.ravel(v) for v in expected.values()])
  )
  _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
  assert np.isfinite(reward) and not terminated and not truncated


def test_rgb_array_renders_off_screen():
  require_gl()
  gymnasium = _gymnasium()
  import fqi_mujoco  # noqa: F401

  env = gymnasium.make("fqi_mujoco/TwoLinkArm-v0", render_mode="rgb_array")
  env.reset(seed=0)
  frame = env.render()
  assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 0
  env.step(np.array([1.5, -1.0], dtype=np.float32))
  assert not np.array_equal(env.render(), frame)  # The arm moved.
