"""The tasks as Gymnasium environments: registered by `import fqi_mujoco`, checked by Gymnasium."""

import os
import subprocess
import sys

import numpy as np
import pytest

from fqi_mujoco.gymnasium_envs import ids as gymnasium_ids
from fqi_mujoco.problems import environments
from support.cli import require_gl


def _gymnasium():
  try:
    import gymnasium
  except ImportError:
    if os.environ.get("CI"):
      pytest.fail("gymnasium is not installed on this CI machine: install '.[gym]'")
    pytest.skip("gymnasium is not installed (pip install -e '.[gym]')")
  return gymnasium


def test_import_fqi_mujoco_changes_nothing_outside_the_package():
  # No environment variable, no import hook, no Gymnasium; the ids once asked for.
  code = (
    "import os, sys\n"
    "environ, hooks = dict(os.environ), list(sys.meta_path)\n"
    "import fqi_mujoco\n"
    "print(dict(os.environ) == environ, sys.meta_path == hooks, 'gymnasium' in sys.modules)\n"
    "import gymnasium, fqi_mujoco.gymnasium_envs\n"
    "print(sorted(i for i in gymnasium.envs.registry if i.startswith('fqi_mujoco/')))\n"
  )
  _gymnasium()
  env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
  assert result.returncode == 0, result.stderr
  lines = result.stdout.strip().splitlines()
  assert lines[0] == "True True False"
  assert lines[1] == str(sorted(gymnasium_ids.ids()))


@pytest.mark.parametrize("env_id", sorted(gymnasium_ids.ids()))
def test_every_id_passes_gymnasiums_checker(env_id):
  gymnasium = _gymnasium()
  from gymnasium.utils.env_checker import check_env

  import fqi_mujoco.gymnasium_envs  # noqa: F401  # Registers the ids.

  env = gymnasium.make(env_id)
  check_env(env.unwrapped, skip_render_check=True)
  # reset(seed=s) starts where the evaluation protocol's episode seeded s starts.
  domain, task = gymnasium_ids.ids()[env_id]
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
  import fqi_mujoco.gymnasium_envs  # noqa: F401

  env = gymnasium.make("fqi_mujoco/TwoLinkArm-v0", render_mode="rgb_array")
  env.reset(seed=0)
  frame = env.render()
  assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 0
  env.step(np.array([1.5, -1.0], dtype=np.float32))
  assert not np.array_equal(env.render(), frame)  # The arm moved.


@pytest.mark.parametrize("env_id", ["fqi_mujoco/TwoLinkArm-v0", "fqi_mujoco/CartpoleBalance-v0"])
def test_actions_are_checked_as_the_benchmark_checks_them(env_id):
  gymnasium = _gymnasium()
  import fqi_mujoco.gymnasium_envs  # noqa: F401

  env = gymnasium.make(env_id).unwrapped
  env.reset(seed=0)
  n = env.action_space.shape[0]
  high = env.action_space.high
  for bad, match in (
    (np.zeros(n + 1), "has shape"),
    (np.full(n, np.nan), "is not finite"),
    ("abc", "not an array of numbers"),
    (None, "is None"),
    (2 * high + 1, "must lie in the action space"),
  ):
    with pytest.raises(ValueError, match=match):
      env.step(bad)
  env.step(high)  # Its own bounds, as float32 rounds them, are in range.


def test_step_after_the_episode_ended_is_a_clear_error():
  gymnasium = _gymnasium()
  import fqi_mujoco.gymnasium_envs  # noqa: F401

  env = gymnasium.make("fqi_mujoco/CartpoleBalance-v0").unwrapped
  with pytest.raises(ValueError, match=r"call reset\(\) first"):
    env.step(np.zeros(1))  # Before any reset.
  env.reset(seed=0)
  truncated = False
  while not truncated:
    _, _, _, truncated, _ = env.step(np.zeros(1))
  with pytest.raises(ValueError, match=r"step\(\) after the episode ended"):
    env.step(np.zeros(1))
  env.reset(seed=1)
  env.step(np.zeros(1))  # A reset starts a new one.


def test_making_an_env_headless_as_documented_prints_no_glfw_warning():
  # The environments page: on a machine without a display, MUJOCO_GL=egl, as for dm_control.
  _gymnasium()
  code = "import gymnasium; gymnasium.make('fqi_mujoco:fqi_mujoco/TwoLinkArm-v0').reset(seed=0)"
  env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
  env["MUJOCO_GL"] = "egl"
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
  assert result.returncode == 0, result.stderr
  assert "GLFW" not in result.stderr, result.stderr


def test_the_tutorial_lists_every_id():
  import pathlib
  import re

  root = pathlib.Path(__file__).resolve().parents[2]
  readme = (root / "docs" / "tutorials" / "environments.md").read_text()
  section = readme.split("## As a Gymnasium environment", 1)[1].split("\n## ", 1)[0]
  listed = re.findall(r"^\| `(fqi_mujoco/[\w-]+)` \|", section, flags=re.M)
  assert listed == list(gymnasium_ids.ids())


def test_the_module_colon_id_form_needs_no_import_of_ours():
  # The environments page's form: Gymnasium imports fqi_mujoco, then finds the id.
  _gymnasium()
  code = (
    "import gymnasium\n"
    "env = gymnasium.make('fqi_mujoco:fqi_mujoco/CartpoleBalance-v0')\n"
    "print(env.unwrapped.spec.id)\n"
  )
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
  assert result.returncode == 0, result.stderr
  assert result.stdout.strip() == "fqi_mujoco/CartpoleBalance-v0"


def test_an_out_of_range_action_is_refused_and_clip_action_clips_it():
  # The one documented behaviour: refused by the environment, clipped by ClipAction.
  gymnasium = _gymnasium()
  import fqi_mujoco.gymnasium_envs  # noqa: F401

  env = gymnasium.make("fqi_mujoco/CartpoleBalance-v0")
  env.reset(seed=0)
  too_far = 3 * env.action_space.high
  with pytest.raises(ValueError, match="must lie in the action space"):
    env.step(too_far)
  clipped = gymnasium.wrappers.ClipAction(gymnasium.make("fqi_mujoco/CartpoleBalance-v0"))
  at_bound = gymnasium.make("fqi_mujoco/CartpoleBalance-v0")
  first, _ = clipped.reset(seed=0)
  second, _ = at_bound.reset(seed=0)
  np.testing.assert_array_equal(first, second)
  np.testing.assert_array_equal(clipped.step(too_far)[0], at_bound.step(env.action_space.high)[0])
