"""What a user's entry cannot do to a run: be shown with old scores through a helper module,
end the run with its own exit status, hang it in silence, litter, or shadow a built-in; and
tasks that plug in as entries do, from an installed package."""

import json
import os
import pathlib
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from fqi_mujoco import problems
from fqi_mujoco.controllers import watchdog
from fqi_mujoco.problems import Success
from support.cli import main_in_process, one_line_error, run_here

_CARTPOLE = ["--problems", "cartpole/balance", "--episodes", "1"]

_ENTRY = """
import numpy as np
{imports}

class C:
  def prepare(self, env):
    self.nu = env.action_spec().shape[0]
    self.nq = env.physics.model.nq

  def reset(self):
    pass

  def __call__(self, state):
{body}

def make():
  return C()
"""


def _entry(body: str, imports: str = "") -> str:
  return _ENTRY.format(imports=imports, body=textwrap.indent(textwrap.dedent(body), "    "))


def _write(folder: pathlib.Path, **modules: str) -> None:
  for name, source in modules.items():
    (folder / f"{name}.py").write_text(source)
    sys.modules.pop(name, None)  # As a new process would: the file on disk, afresh.


# The entry of the report: its gains live in a helper module beside it.
_HELPER = "GAINS = ({kp}, 0.1)\n"
_USES_HELPER = _entry(
  "return -GAINS[0] * state[1:2] - GAINS[1] * state[self.nq + 1 : self.nq + 2]",
  imports="from helper_gains import GAINS",
)


def _helper_edit_reruns(tmp_path, monkeypatch, capsys, command, result_of):
  monkeypatch.chdir(tmp_path)
  _write(tmp_path, uses_helper=_USES_HELPER)
  out = []
  for kp in (10.0, 10.0, 0.0):
    _write(tmp_path, helper_gains=_HELPER.format(kp=kp), uses_helper=_USES_HELPER)
    argv = [*command, "--out", "o", "--controllers", "uses_helper:make", "--no-video"]
    assert main_in_process(monkeypatch, [*argv, "--problems", "cartpole/balance"]) == 0
    payload = json.loads((tmp_path / "o" / f"{command[0]}.json").read_text())
    out.append((result_of(payload), capsys.readouterr().err))
  (first, _), (same, reused), (edited, why) = out
  assert "already done with the same settings" in reused and same == first
  assert "uses_helper:make (helper_gains) changed since the cell was computed" in why
  assert edited != first


def test_an_edited_helper_module_is_scored_again_in_the_benchmark(tmp_path, monkeypatch, capsys):
  command = ["benchmark", "--episodes", "2"]
  _helper_edit_reruns(
    tmp_path, monkeypatch, capsys, command, lambda p: [r["returns"] for r in p["rows"]]
  )


@pytest.mark.slow
def test_an_edited_helper_module_is_scored_again_in_robustness(tmp_path, monkeypatch, capsys):
  command = ["robustness", "--criteria", "delay", "--steps", "3"]
  _helper_edit_reruns(
    tmp_path, monkeypatch, capsys, command, lambda p: [r["return"] for r in p["runs"]]
  )


def test_robustness_counts_the_clipped_steps_of_an_entry_that_always_saturates(
  tmp_path, monkeypatch
):
  monkeypatch.chdir(tmp_path)
  _write(tmp_path, saturates=_entry("return np.full(self.nu, 100.0)"))
  argv = ["robustness", "--out", "r", "--controllers", "saturates:make", "--criteria", "delay"]
  argv += ["--steps", "3", "--problems", "two_link_arm/stabilize", "--no-video"]
  assert main_in_process(monkeypatch, argv) == 0
  payload = json.loads((tmp_path / "r" / "robustness.json").read_text())
  assert all(r["clipped_steps"] == r["control_steps"] == 200 for r in payload["runs"])
  (row,) = payload["scores"]
  runs = len(payload["runs"])  # 5 starts, unperturbed and at each of 3 delays.
  assert row["clipped_steps"] == {"nominal": 1000, "delay": 3000, "overall": 200 * runs}
  assert row["control_steps"]["overall"] == 200 * runs == 4000
  table = (tmp_path / "r" / "robustness.md").read_text()
  assert "two_link_arm/stabilize, clipped control steps" in table
  assert "| saturates:make | 1,000 | 3,000 | 4,000 of 4,000 |" in table


def _error_line(result, *needles: str) -> str:
  """Exit status 2 and one error line holding every needle (below it, as for any entry's
  error, only the entry's own traceback frames)."""
  assert result.returncode == 2, result.stderr
  errors = [x for x in result.stderr.splitlines() if ": error: " in x]
  assert len(errors) == 1, result.stderr
  for needle in needles:
    assert needle in errors[0], errors[0]
  rest = result.stderr.split(errors[0], 1)[1]
  assert "fqi_mujoco/" not in rest, rest  # None of this package's frames.
  return errors[0]


def _cells(folder: pathlib.Path) -> list[str]:
  return sorted(p.name for p in (folder / "cells").glob("*.json"))


def test_an_entry_that_exits_is_an_error_and_the_finished_cells_are_kept(
  tmp_path, monkeypatch, capsys
):
  monkeypatch.chdir(tmp_path)
  _write(tmp_path, exits=_entry("import sys\nsys.exit(0)"))
  argv = ["benchmark", "--out", "b", "--controllers", "lqr,exits:make", "--no-video", *_CARTPOLE]
  result = run_here(monkeypatch, capsys, *argv)
  _error_line(
    result, "exits:make on cartpole/balance, episode 0", "control step 0", "SystemExit: 0"
  )
  assert not (tmp_path / "b").exists()
  assert _cells(tmp_path / ".b.partial") == ["lqr--cartpole-balance.json"]  # Kept: resumes.


def test_an_entry_that_exits_at_import_is_one_line(tmp_path, monkeypatch, capsys):
  monkeypatch.chdir(tmp_path)
  _write(tmp_path, exits_early="import sys\nsys.exit(3)\n")
  argv = ["benchmark", "--out", "b", "--controllers", "exits_early:make", *_CARTPOLE]
  result = run_here(monkeypatch, capsys, *argv)
  _error_line(result, "exits_early:make", "importing exits_early raised SystemExit: 3")
  assert sorted(p.name for p in tmp_path.iterdir()) == ["exits_early.py"]  # No litter.


def test_a_run_that_fails_before_finishing_a_cell_leaves_no_folder(tmp_path, monkeypatch, capsys):
  monkeypatch.chdir(tmp_path)
  _write(tmp_path, raises=_entry("raise RuntimeError('broken')"))
  argv = ["benchmark", "--out", "b", "--controllers", "raises:make", "--no-video", *_CARTPOLE]
  result = run_here(monkeypatch, capsys, *argv)
  assert result.returncode == 2 and "RuntimeError: broken" in result.stderr
  assert sorted(p.name for p in tmp_path.iterdir()) == ["raises.py"]


def test_a_stalled_entry_ends_at_its_call_timeout(tmp_path, monkeypatch, capsys):
  monkeypatch.chdir(tmp_path)
  _write(tmp_path, sleeps=_entry("import time\ntime.sleep(10**6)"))
  argv = ["benchmark", "--out", "b", "--controllers", "lqr,sleeps:make", "--no-video"]
  began = time.monotonic()
  result = run_here(monkeypatch, capsys, *argv, *_CARTPOLE, "--call-timeout", "2")
  assert time.monotonic() - began < 60  # Ended at 2 s, not waited on.
  _error_line(
    result,
    "sleeps:make on cartpole/balance, episode 0",
    "__call__(state) at control step 0 did not return within 2 s (--call-timeout)",
  )
  assert _cells(tmp_path / ".b.partial") == ["lqr--cartpole-balance.json"]


def test_a_stalled_step_is_named_once_and_the_run_goes_on(tmp_path, monkeypatch, capsys):
  monkeypatch.chdir(tmp_path)
  monkeypatch.setattr(watchdog, "WARN_AFTER_S", 0.3)
  slow_once = _entry(
    "if not getattr(self, 'waited', False):\n  self.waited = True\n  time.sleep(1.0)\n"
    "return np.zeros(self.nu)",
    imports="import time",
  )
  _write(tmp_path, slow_once=slow_once)
  argv = ["benchmark", "--out", "b", "--controllers", "slow_once:make", "--no-video", *_CARTPOLE]
  result = run_here(monkeypatch, capsys, *argv, "--quiet")
  assert result.returncode == 0, result.stderr
  (line,) = [x for x in result.stderr.splitlines() if "has not returned" in x]
  assert "slow_once:make on cartpole/balance, episode 0" in line and "control step 0" in line


def test_the_call_timeout_must_be_positive(tmp_path, monkeypatch, capsys):
  monkeypatch.chdir(tmp_path)
  argv = ["benchmark", "--out", "b", "--controllers", "lqr", *_CARTPOLE, "--call-timeout", "0"]
  result = run_here(monkeypatch, capsys, *argv)
  assert result.returncode == 2 and "--call-timeout" in result.stderr
  assert "positive" in result.stderr


def test_the_old_import_path_names_the_new_one(tmp_path, monkeypatch, capsys):
  monkeypatch.chdir(tmp_path)
  old = "from fqi_mujoco.experiments.controllers.interface import Preparation\ndef make(): pass\n"
  _write(tmp_path, old_layout=old)
  argv = ["benchmark", "--out", "b", "--controllers", "old_layout:make", *_CARTPOLE]
  result = run_here(monkeypatch, capsys, *argv)
  one_line_error(result, "0.4's layout", "from fqi_mujoco import Controller, EntryOptions")


def test_the_main_commands_folder_is_named_as_another_run(tmp_path, monkeypatch, capsys):
  monkeypatch.chdir(tmp_path)
  (tmp_path / "results").mkdir()
  (tmp_path / "results" / "figure.png").write_bytes(b"png")
  listing = {"figure": {"path": "figure.png", "sha256": "0" * 64}}
  (tmp_path / "results" / "results.json").write_text(json.dumps({"files": listing}))
  argv = ["benchmark", "--out", "results", "--controllers", "lqr", *_CARTPOLE]
  result = run_here(monkeypatch, capsys, *argv)
  one_line_error(result, "another kind of fqi-mujoco run", "results.json", "benchmark.json")


def test_grid_commands_suggest_their_own_options_for_an_unknown_problem(
  tmp_path, monkeypatch, capsys
):
  monkeypatch.chdir(tmp_path)
  for command in ("benchmark", "robustness"):
    result = run_here(monkeypatch, capsys, command, "--out", "o", "--problems", "cartpole/spin")
    line = one_line_error(result, "no problem is registered for cartpole/spin")
    assert "--sizes" not in line and "fqi_mujoco.problems" in line
  argv = ["solve", "--domain", "cartpole", "--task", "spin", "--out", "m.npz"]
  result = run_here(monkeypatch, capsys, *argv)
  one_line_error(result, "--sizes and --velocity-bounds")


def _condition(states, env):
  del env
  return np.abs(states[:, 1]) < 0.2


def test_success_rules_any_task_can_use():
  env = problems.named("cartpole/balance").environment()
  states = np.zeros((51, 4))
  rule = Success("condition", condition=_condition)
  assert rule.holds(states, env)
  states[-1, 1] = 0.5
  assert not rule.holds(states, env)
  assert "test_entry_reliability._condition(states)" in rule.description()
  reward = Success("reward", reward=0.8, final_s=0.5)  # 50 control steps of 0.01 s.
  assert reward.holds(states, env, rewards=np.r_[np.zeros(10), np.full(50, 0.9)])
  assert not reward.holds(states, env, rewards=np.r_[np.zeros(10), np.full(49, 0.9), 0.7])
  assert not reward.holds(states, env, rewards=np.full(49, 0.9))  # Shorter than the stretch.
  for bad, match in (
    ({"kind": "reward"}, "reward must be given"),
    ({"kind": "condition", "condition": lambda s, e: s}, "module-level function"),
    ({"kind": "upright", "reward": 1.0}, "only for it"),
  ):
    with pytest.raises(ValueError, match=match):
      Success(**bad)


def _install(site: pathlib.Path, name: str, group: str, line: str, source: str) -> None:
  """What `pip install` of a package declaring `group` leaves in site-packages."""
  site.mkdir(parents=True, exist_ok=True)
  (site / f"{name}.py").write_text(source)
  info = site / f"{name}-0.1.dist-info"
  info.mkdir(parents=True)
  (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
  (info / "entry_points.txt").write_text(f"[{group}]\n{line}\n")


def _child(site: pathlib.Path, *argv: str, code: str | None = None):
  env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}
  command = ["-c", code] if code is not None else ["-m", "fqi_mujoco", *argv]
  return subprocess.run(
    [sys.executable, *command], env=env, capture_output=True, text=True, timeout=300
  )


_HARD_POINT_MASS = """
from fqi_mujoco.problems import Problem, Success, goals, suite_rewards

def problem():
  # point_mass/hard (its actuators' gains drawn per episode), for 3 s: succeeds when the
  # task's own reward is at least 0.8 for the final 0.5 s; LQR's goal and the batch
  # reward are point_mass's, named by the registration.
  return Problem(
    "point_mass", "hard", sizes=(9, 9, 5, 5), velocity_bounds=0.1, action_repeat=5,
    task_kwargs=(("time_limit", 3.0),), success=Success("reward", reward=0.8, final_s=0.5),
    goal=goals.POINT_MASS, rewards=suite_rewards.point_mass,
    gym_id="fqi_mujoco/PointMassHard-v0",
  )
"""


@pytest.mark.slow
def test_an_installed_packages_problem_is_known_to_every_command(tmp_path):
  site = tmp_path / "site"
  _install(site, "hard_tasks", "fqi_mujoco.problems", "hard = hard_tasks:problem", _HARD_POINT_MASS)
  listed = _child(
    site,
    code="import gymnasium, fqi_mujoco.gymnasium_envs\nfrom fqi_mujoco import problems\n"
    "print(problems.names()[-1], 'fqi_mujoco/PointMassHard-v0' in gymnasium.envs.registry)",
  )
  assert listed.stdout.split() == ["point_mass/hard", "True"], listed.stderr
  out = tmp_path / "r"
  result = _child(
    site, "robustness", "--out", str(out), "--controllers", "lqr", "--problems",
    "point_mass/hard", "--criteria", "delay", "--steps", "3", "--no-video", "--quiet",
  )  # fmt: skip
  assert result.returncode == 0, result.stderr
  (row,) = json.loads((out / "robustness.json").read_text())["scores"]
  assert row["problem"] == "point_mass/hard" and row["nominal_success"] is not None
  # A package that registers a name already taken is refused in one line naming both.
  clash = tmp_path / "clash"
  _install(clash, "clashing", "fqi_mujoco.problems", "again = clashing:problem",
           "from fqi_mujoco import problems\ndef problem():\n"
           "  return problems.named('cartpole/balance')\n")  # fmt: skip
  result = _child(
    clash, "benchmark", "--out", str(tmp_path / "b"), "--problems", "cartpole/balance"
  )
  line = one_line_error(result, "clashing 0.1's entry point again = clashing:problem")
  assert "registered for cartpole/balance already (by fqi-mujoco)" in line


@pytest.mark.slow
def test_an_entry_point_named_like_a_built_in_is_refused(tmp_path):
  site = tmp_path / "site"
  _install(site, "my_lqr", "fqi_mujoco.controllers", "lqr = my_lqr:make", "def make(): pass\n")
  result = _child(site, "benchmark", "--out", str(tmp_path / "b"), "--controllers", "lqr")
  one_line_error(result, "lqr: declared as an entry point", "fqi-mujoco", "my_lqr 0.1")
  assert not (tmp_path / "b").exists()
