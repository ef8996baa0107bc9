"""A user's entry through the command line: each broken contract is one line naming the entry,
on the arm and on a suite task; edited entries are never reported with their old scores."""

import json
import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import fqi_mujoco as fqi
from fqi_mujoco import controllers, problems
from fqi_mujoco.errors import EntryError, ValidationError
from support.cli import main_in_process

# The arm from one start, cartpole balance for one episode: the same mistakes on both.
_PROBLEMS = {
  "arm": ["--problems", "two_link_arm/stabilize", "--starts", "1"],
  "suite": ["--problems", "cartpole/balance", "--episodes", "1"],
}

_CONTROLLER = """
import numpy as np
from fqi_mujoco import Preparation

class C:
  def prepare(self, env):
    self.nu = env.action_spec().shape[0]
    return {prepare}

  def reset(self):
    pass

  def __call__(self, state):
    return {action}

def make():
  return C()
"""


def _module(action="np.zeros(self.nu)", prepare="None", whole=None):
  return whole if whole is not None else _CONTROLLER.format(action=action, prepare=prepare)


# (case, module source, needles of the one error line; None: it runs, exit 0).
_CASES = [
  ("nan", _module("np.full(self.nu, np.nan)"), ["control step 0", "is not finite"]),
  ("inf", _module("np.full(self.nu, np.inf)"), ["control step 0", "is not finite"]),
  ("none", _module("None"), ["control step 0", "is None"]),
  ("shape", _module("np.zeros(self.nu + 1)"), ["control step 0", "has shape"]),
  ("string", _module("'abc'"), ["control step 0", "not an array of numbers"]),
  ("factory_none", _module() + "\ndef make():\n  return None\n", ["make() returned None"]),
  ("factory_argument", _module() + "\ndef make(x):\n  return C()\n", ["cannot be called as"]),
  (
    "no_reset",
    _module() + "\nclass D:\n  def prepare(self, env): pass\n  def __call__(self, s): pass\n"
    "\ndef make():\n  return D()\n",
    ["without reset()"],
  ),
  ("syntax", "def make(:\n", ["SyntaxError", "line 1", ".py"]),
  ("bad_settings", _module(prepare="Preparation(settings={'f': object()})"), ["settings['f']"]),
  ("bad_prepare", _module(prepare="42"), ["prepare(env) returned int"]),
]


def _run(tmp_path, monkeypatch, capsys, name, source, problem, *extra):
  module = f"{name}_{problem}"  # A module name of its own: nothing is cached between cases.
  (tmp_path / f"{module}.py").write_text(source)
  monkeypatch.chdir(tmp_path)
  argv = ["benchmark", "--out", "b", "--controllers", f"{module}:make", "--no-video"]
  code = main_in_process(monkeypatch, [*argv, *_PROBLEMS[problem], *extra])
  return code, capsys.readouterr().err, module


@pytest.mark.parametrize("problem", sorted(_PROBLEMS))
@pytest.mark.parametrize(("name", "source", "needles"), _CASES, ids=[c[0] for c in _CASES])
def test_a_broken_contract_is_one_line_naming_the_entry(
  tmp_path, monkeypatch, capsys, name, source, needles, problem
):
  code, err, module = _run(tmp_path, monkeypatch, capsys, name, source, problem, "--quiet")
  assert code == 2, err
  lines = err.strip().splitlines()
  assert len(lines) == 1, err  # One line, even with --quiet, no traceback.
  assert f"{module}:make" in lines[0]
  for needle in needles:
    assert needle in lines[0], lines[0]
  assert not (tmp_path / "b").exists()  # Nothing half-written.


@pytest.mark.parametrize("problem", sorted(_PROBLEMS))
def test_an_action_episode_is_named(tmp_path, monkeypatch, capsys, problem):
  source = _module("np.zeros(self.nu) if self.n < 3 else None").replace(
    "    pass\n", "    self.n = 0\n", 1
  )
  source = source.replace(
    "  def __call__(self, state):\n", "  def __call__(self, state):\n    self.n += 1\n"
  )
  code, err, _ = _run(tmp_path, monkeypatch, capsys, "late", source, problem, "--quiet")
  assert code == 2
  where = "start 0" if problem == "arm" else "episode 0 (seed 100)"
  assert f"{where}, control step 2" in err, err


@pytest.mark.parametrize("problem", sorted(_PROBLEMS))
def test_out_of_range_is_clipped_and_counted_and_none_is_no_offline_work(
  tmp_path, monkeypatch, capsys, problem
):
  source = _module("np.full(self.nu, 100.0)", prepare="None")
  code, err, _ = _run(tmp_path, monkeypatch, capsys, "big", source, problem)
  assert code == 0, err
  (row,) = json.loads((tmp_path / "b" / "benchmark.json").read_text())["rows"]
  assert row["clipped_steps"] == row["control_steps"] > 0
  assert row["offline_transitions"] == 0 and row["settings"] == {}


@pytest.mark.parametrize("problem", sorted(_PROBLEMS))
def test_numpy_settings_become_json(tmp_path, monkeypatch, capsys, problem):
  prepare = "Preparation(settings={'gain': np.float32(1.5), 'k': np.arange(2), 't': (1, 2)})"
  code, err, _ = _run(tmp_path, monkeypatch, capsys, "np", _module(prepare=prepare), problem)
  assert code == 0, err
  (row,) = json.loads((tmp_path / "b" / "benchmark.json").read_text())["rows"]
  assert row["settings"] == {"gain": 1.5, "k": [0, 1], "t": [1, 2]}


@pytest.mark.parametrize("problem", sorted(_PROBLEMS))
def test_the_entrys_own_exception_shows_its_own_frames(tmp_path, monkeypatch, capsys, problem):
  source = _module().replace("  def reset(self):\n    pass", "  def reset(self):\n    1 / 0")
  code, err, module = _run(tmp_path, monkeypatch, capsys, "oops", source, problem)
  assert code == 2
  lines = err.strip().splitlines()
  first = next(line for line in lines if "error:" in line)
  assert f"{module}:make on " in first and "reset() raised ZeroDivisionError" in first
  frames = "\n".join(lines[lines.index(first) + 1 :])
  assert f"{module}.py" in frames and "1 / 0" in frames
  assert "fqi_mujoco" not in frames  # Ours are not the user's frames.


@pytest.mark.slow
def test_the_console_script_imports_from_the_current_directory(tmp_path):
  (tmp_path / "zero.py").write_text(_module())
  script = pathlib.Path(sys.executable).with_name("fqi-mujoco")
  result = subprocess.run(
    [str(script), "benchmark", "--out", "b", "--controllers", "zero:make", "--no-video",
     *_PROBLEMS["suite"]],
    cwd=tmp_path, capture_output=True, text=True, timeout=300,
    env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
  )  # fmt: skip
  assert result.returncode == 0, result.stderr
  assert "zero:make" in result.stdout


def _pd(gain):
  return textwrap.dedent(f"""
    import numpy as np
    class PD:
      def prepare(self, env):
        self.nq = env.physics.model.nq
      def reset(self):
        pass
      def __call__(self, state):
        return -{gain} * state[:1] - 0.1 * state[self.nq :][:1]
    def make():
      return PD()
    """)


def _edit_and_rerun(tmp_path, monkeypatch, capsys, command):
  """Runs `command` twice unchanged, then with the module edited: the returns it reports."""
  monkeypatch.chdir(tmp_path)
  module = f"edited_{command[0]}"
  out = []
  for gain in (1.0, 1.0, 0.0):
    (tmp_path / f"{module}.py").write_text(_pd(gain))
    sys.modules.pop(module, None)  # A new process would import the edited file afresh.
    argv = [*command, "--out", "o", "--controllers", f"{module}:make", "--no-video"]
    assert main_in_process(monkeypatch, [*argv, "--problems", "cartpole/balance"]) == 0
    out.append(
      (json.loads((tmp_path / "o" / f"{command[0]}.json").read_text()), capsys.readouterr().err)
    )
  return module, out


def test_an_edited_entry_is_scored_again_in_the_benchmark(tmp_path, monkeypatch, capsys):
  command = ["benchmark", "--episodes", "2"]
  module, runs = _edit_and_rerun(tmp_path, monkeypatch, capsys, command)
  (first,), (same,), (edited,) = (r["rows"] for r, _ in runs)
  assert "already done with the same settings" in runs[1][1]  # Unchanged: reused.
  assert same["returns"] == first["returns"]
  assert f"{module}:make ({module}) changed since the cell was computed" in runs[2][1]
  assert edited["returns"] != first["returns"]


@pytest.mark.slow
def test_an_edited_entry_is_scored_again_in_robustness(tmp_path, monkeypatch, capsys):
  command = ["robustness", "--criteria", "delay", "--steps", "3"]
  module, runs = _edit_and_rerun(tmp_path, monkeypatch, capsys, command)
  first, same, edited = (r["runs"] for r, _ in runs)
  assert "already done with the same settings" in runs[1][1]
  assert same == first
  assert f"{module}:make ({module}) changed since the cell was computed" in runs[2][1]
  assert [r["return"] for r in edited] != [r["return"] for r in first]


@pytest.mark.slow
def test_a_third_party_entry_point_runs_by_name(tmp_path):
  # What `pip install` of a package declaring the group leaves in site-packages.
  site = tmp_path / "site"
  (site / "third_pd").mkdir(parents=True)
  (site / "third_pd" / "__init__.py").write_text(
    _pd(2.0) + "\nmake_for = lambda problem, options: PD()\n"
  )
  info = site / "third_pd-0.1.dist-info"
  info.mkdir()
  (info / "METADATA").write_text("Metadata-Version: 2.1\nName: third-pd\nVersion: 0.1\n")
  (info / "entry_points.txt").write_text("[fqi_mujoco.controllers]\nthird-pd = third_pd:make_for\n")
  env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}
  code = "from fqi_mujoco import controllers; print(controllers.registered())"
  listed = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
  assert "third-pd" in listed.stdout, listed.stderr
  result = subprocess.run(
    [sys.executable, "-m", "fqi_mujoco", "benchmark", "--out", str(tmp_path / "b"),
     "--controllers", "third-pd,lqr", "--no-video", *_PROBLEMS["suite"]],
    env=env, capture_output=True, text=True, timeout=300,
  )  # fmt: skip
  assert result.returncode == 0, result.stderr
  rows = json.loads((tmp_path / "b" / "benchmark.json").read_text())["rows"]
  third = next(r for r in rows if r["controller"] == "third-pd")
  cell = json.loads((tmp_path / "b" / "cells" / "third-pd--cartpole-balance.json").read_text())
  assert cell["settings"]["entry"]["distribution"] == "third-pd 0.1"
  assert "third_pd" in cell["settings"]["entry"]["source"]  # Not site-packages: its source.
  assert third["control_steps"] == 1000


def test_the_tutorial_entry_is_the_file_the_tests_run():
  root = pathlib.Path(__file__).resolve().parents[2]
  readme = (root / "docs" / "tutorials" / "own-controller.md").read_text()
  entry = (pathlib.Path(__file__).resolve().parents[1] / "support" / "user_entry.py").read_text()
  assert f"```python\n{entry}```" in readme
  imports = [line for line in entry.splitlines() if line.startswith(("import", "from"))]
  assert imports == ["import numpy as np", "import fqi_mujoco as fqi"]


def test_every_entry_is_made_one_way():
  # The built-ins are the entry points of this package, made as make(problem, options),
  # with their classes' defaults, then the problem's preset for them (the planners', SAC's).
  assert {"fqi", "fqi-greedy", "lqr", "mpc", "cem", "ilqg", "sac"} <= set(controllers.registered())
  arm = problems.named("two_link_arm/stabilize")
  for name in ("fqi", "fqi-greedy", "lqr", "mpc", "cem", "ilqg"):
    entry = controllers.entry(name)
    assert entry.own and not entry.no_arguments and not entry.learned
    assert entry.identity == {"name": name, "version": fqi.__version__}
    assert isinstance(entry.make(arm).controller, fqi.Controller)
  lqr = controllers.entry("lqr").make(arm).controller
  assert (lqr.q_scale, lqr.r_scale) == (10.0, 0.1)
  mpc = controllers.entry("mpc").make(arm).controller.settings
  assert (mpc.samples, mpc.horizon_s, mpc.noise, mpc.knots) == (128, 1.0, 0.01, 4)  # Preset.
  assert (mpc.spline, mpc.temperature) == ("linear", 0.0)  # The class's defaults otherwise.
  given = controllers.entry("mpc[samples=8]").make(arm).controller.settings
  assert (given.samples, given.noise) == (8, 0.01)  # A setting given overrides the preset.
  balance = controllers.entry("mpc").make(problems.named("cartpole/balance")).controller
  assert balance.settings.samples == 16


def test_a_settings_type_refuses_an_unknown_key_and_declares_the_capabilities():
  with pytest.raises(fqi.ValidationError, match=r"mpc takes no setting 'sample'; its settings"):
    controllers.entry("mpc[sample=8]")
  assert controllers.entry("mpc").planner and controllers.entry("ilqg[iterations=2]").planner
  assert not controllers.entry("fqi").planner and not controllers.entry("lqr").planner
  assert controllers.entry("sac").learned and not controllers.entry("mpc").learned
  # Parentheses and braces keep their commas: a tuple and a dict are one setting each.
  found = controllers.entry("fqi[sizes=(5,5,3,3),velocity_bounds=(16.0,32.0)]")
  assert found.given == {"sizes": (5, 5, 3, 3), "velocity_bounds": (16.0, 32.0)}
  made = found.make(problems.named("acrobot/swingup")).controller
  assert (made.problem.sizes, made.problem.velocity_bounds) == ((5, 5, 3, 3), (16.0, 32.0))
  with pytest.raises(fqi.ValidationError, match="sizes of acrobot/swingup must have 4"):
    controllers.entry("fqi[sizes=(5,5)]").make(problems.named("acrobot/swingup"))
  hyper = controllers.entry("sac[hyperparameters={'gamma': 0.9, 'tau': 0.01}]").given
  assert hyper == {"hyperparameters": {"gamma": 0.9, "tau": 0.01}}


def test_a_python_factory_scores_through_the_face():
  class Zero:
    def prepare(self, env):
      self.nu = env.action_spec().shape[0]

    def reset(self):
      pass

    def __call__(self, state):
      return np.zeros(self.nu)

  row, trajectory = fqi.score(Zero, fqi.problem("cartpole/balance"), episodes=1)
  assert row["clipped_steps"] == 0 and len(trajectory.actions) == 1000
  with pytest.raises(EntryError, match="cartpole/balance, episode 0 .*control step 0"):
    fqi.score(_Broken, fqi.problem("cartpole/balance"))
  with pytest.raises(ValidationError, match="problem must be DOMAIN/TASK"):
    fqi.problem("cartpole")


class _Broken:
  def prepare(self, env):
    return None

  def reset(self):
    pass

  def __call__(self, state):
    return [float("nan")]
