"""The command line's contract: no abbreviations, one exit-status rule, errors that name options."""

import argparse
import importlib.metadata
import json
import subprocess
import sys

import pytest

from fqi_mujoco.cli import main as cli
from fqi_mujoco.storage import saved_model
from support.cli import one_line_error, run, run_here

_REQUIRED = {  # What each subcommand needs to parse, so that only the option under test fails.
  "solve": ["--out", "m.npz"],
  "rollout": ["m.npz"],
  "evaluate": ["m.npz"],
  "leaderboard": ["--out", "d"],
  "study consistency": ["--out", "d"],
  "study cluster-time": ["--out", "d"],
  "benchmark": ["--out", "d"],
  "robustness": ["--out", "d"],
  "tune": ["lqr"],
}


def _subcommands(parser, prefix=()):
  """(words, parser) for every leaf subcommand, nested ones (study consistency) included."""
  for action in parser._actions:
    if isinstance(action, argparse._SubParsersAction):
      for name, sub in action.choices.items():
        yield from _subcommands(sub, (*prefix, name))
      return
  yield prefix, parser


_LEAVES = list(_subcommands(cli.build_parser()))


def test_every_subcommand_is_covered():
  names = {" ".join(words) for words, _ in _LEAVES}
  assert names == {
    "reproduce",
    "solve",
    "rollout",
    "evaluate",
    "leaderboard",
    "study consistency",
    "study cluster-time",
    "benchmark",
    "robustness",
    "tune",
    "specs",
    "bench",
  }


@pytest.mark.parametrize("words, parser", _LEAVES, ids=[" ".join(w) for w, _ in _LEAVES])
def test_no_option_can_be_abbreviated(words, parser, capsys):
  options = [
    o for a in parser._actions for o in a.option_strings if o.startswith("--") and o != "--help"
  ]
  assert options, words
  top = cli.build_parser()
  for option in options:
    abbreviation = option[:-1]
    if any(o.startswith(abbreviation) and o != option for o in options):
      abbreviation = option[:-2]  # Still a prefix of this option alone, or of none.
    if abbreviation in options or len(abbreviation) < 3:
      continue
    with pytest.raises(SystemExit) as stop:
      top.parse_args([*words, *_REQUIRED.get(" ".join(words), []), abbreviation, "1"])
    assert stop.value.code == 2
    assert f"unrecognized arguments: {abbreviation}" in capsys.readouterr().err


def test_an_abbreviated_video_option_is_one_line_not_a_traceback(tmp_path):
  result = run("rollout", str(tmp_path / "m.npz"), "--vid", str(tmp_path / "v.mp4"), check=False)
  one_line_error(result, "unrecognized arguments: --vid")


def test_every_subcommand_takes_quiet():
  for words, parser in _LEAVES:
    assert any("--quiet" in a.option_strings for a in parser._actions), words


def test_a_solver_that_did_not_converge_exits_0_with_a_warning(tmp_path):
  out = tmp_path / "m.npz"
  result = run(
    "solve", "--out", str(out), "--domain", "pendulum", "--task", "swingup",
    "--sizes", "9,9", "--max-iterations", "2",
  )  # fmt: skip
  assert result.returncode == 0
  assert "not converged within --max-iterations 2" in result.stderr
  assert saved_model.load(out).converged is False


@pytest.fixture(scope="module")
def pendulum_model(tmp_path_factory):
  path = tmp_path_factory.mktemp("pendulum") / "p.npz"
  run("solve", "--out", str(path), "--domain", "pendulum", "--task", "swingup", "--sizes", "9,9")
  return path


@pytest.mark.parametrize(
  "args, needles",
  [
    (["evaluate", "{model}", "--seed", "4294967296"], ["--seed", "4294967295"]),
    (["evaluate", "{model}", "--seed", "4294967290", "--episodes", "10"], ["--seed + --episodes"]),
    (["rollout", "{model}", "--x0", "0,1e300"], ["--x0", "diverged"]),
    (["solve", "--out", "{tmp}/a.npz", "--action-repeat", "100000000"], ["GiB", "action repeats"]),
    (
      ["solve", "--out", "{tmp}/a.npz", "--domain", "pendulum", "--task", "swingup",
       "--velocity-bounds", "1e308"],
      ["--velocity-bounds"],
    ),
    (
      ["solve", "--out", "{tmp}/a.npz", "--sizes", "5,5,5,5", "--angle-cores=-180,0"],
      ["--sizes", "--angle-cores"],
    ),
    (
      ["solve", "--out", "{tmp}/a.npz", "--domain", "cartpole", "--task", "balance_sparse"],
      ["no problem is registered", "--sizes and --velocity-bounds"],
    ),
    (
      ["solve", "--out", "{tmp}/a.npz", "--domain", "reacher", "--task", "easy",
       "--sizes", "3,3,3,3", "--velocity-bounds", "5"],
      ["changes the model from one episode to the next"],
    ),
    (["leaderboard", "--out", "{tmp}/lb", "--problems", "pendulum/swingup,pendulum/swingup"],
     ["--problems", "twice"]),
    (["leaderboard", "--out", "{tmp}/lb", "--seed", "4294967295", "--episodes", "2"], ["--seed"]),
    (["leaderboard", "--out", "{tmp}/lb", "--quick", "--ray", "127.0.0.1:9"], ["--ray", "answers"]),
    (["leaderboard", "--out", "{tmp}/file", "--quick"], ["--out", "not a directory"]),
    (["leaderboard", "--out", "{tmp}/file/lb", "--quick"], ["--out", "not a directory"]),
    (["study", "consistency", "--out", "{tmp}/file/s"], ["--out", "not a directory"]),
    (["reproduce", "--out", "{tmp}/file/r"], ["--out", "not a directory"]),
    (["solve", "--out", "{tmp}/file/m.npz"], ["--out", "a file"]),
    (["robustness", "--out", "{tmp}/r", "--steps", "4"], ["--steps", "odd"]),
    (["robustness", "--out", "{tmp}/r", "--starts", "2"], ["--starts", "from 5"]),
    (["robustness", "--out", "{tmp}/r", "--criteria", "wind"], ["--criteria", "model"]),
    (["robustness", "--out", "{tmp}/r", "--controllers", "sac"], ["--models", "sac"]),
    (["benchmark", "--out", "{tmp}/b", "--train-steps", "0"], ["--train-steps"]),
  ],
)  # fmt: skip
def test_bad_input_is_one_line_and_leaves_nothing(
  args, needles, pendulum_model, tmp_path, monkeypatch, capsys
):
  (tmp_path / "file").write_text("mine")
  filled = [a.format(model=pendulum_model, tmp=tmp_path) for a in args]
  one_line_error(run_here(monkeypatch, capsys, *filled), *needles)
  assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # Nothing created, nothing lost.


@pytest.mark.slow
def test_an_unregistered_task_solves_as_an_ad_hoc_problem(tmp_path):
  out = tmp_path / "sparse.npz"
  run(
    "solve", "--out", str(out), "--domain", "cartpole", "--task", "balance_sparse",
    "--sizes", "5,5,5,5", "--velocity-bounds", "5,15", "--action-repeat", "5", "--quiet",
  )  # fmt: skip
  saved = saved_model.load(out)
  assert (saved.domain, saved.task, saved.action_repeat) == ("cartpole", "balance_sparse", 5)
  assert saved.partition.shape == (5, 5, 5, 5)
  scored = tmp_path / "scores.json"
  run("evaluate", str(out), "--episodes", "1", "--json", str(scored), "--quiet")
  scores = json.loads(scored.read_text())
  assert (scores["domain"], scores["task"]) == ("cartpole", "balance_sparse")
  assert set(scores["policies"]) == {"interpolated", "greedy"}


def test_library_parameter_names_become_the_options_typed():
  args = argparse.Namespace(command="solve", velocity_bounds=(1.0,), seconds=1.0)
  assert cli._as_options("velocity_bounds must be positive", args) == (
    "--velocity-bounds must be positive"
  )
  assert cli._as_options("seconds must be a multiple", args) == "--seconds must be a multiple"
  assert cli._as_options("the model diverged", args) == "the model diverged"


def test_the_program_is_main_then_the_process_end():
  """The installed `fqi-mujoco` and `python -m fqi_mujoco` both run `console`: main's exit
  status, with every object frozen for the exit that follows (`startup.end`)."""
  (script,) = importlib.metadata.entry_points(group="console_scripts", name="fqi-mujoco")
  assert script.value == "fqi_mujoco.cli.main:console"
  # A run that returns 2 (a missing file); `main` alone leaves some 370 objects unfrozen.
  code = (
    "import gc, sys; from fqi_mujoco.cli import main; "
    "sys.argv = ['fqi-mujoco', 'rollout', 'missing.npz']; "
    "status = main.console(); print(status, len(gc.get_objects()), gc.isenabled())"
  )
  done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
  status, unfrozen, enabled = done.stdout.split()
  assert (status, enabled) == ("2", "True"), done.stderr
  assert int(unfrozen) < 50, f"{unfrozen} objects left for the exit's collection"
