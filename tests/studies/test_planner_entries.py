"""The planner entries through the command line and the benchmark: settings in brackets,
budgets and the real-time mode, on the arm's first start (seconds each)."""

import json

import pytest

from fqi_mujoco import controllers, problems
from fqi_mujoco.controllers import entry_text
from fqi_mujoco.errors import EntryError, ValidationError
from fqi_mujoco.studies.benchmark import study as benchmark
from support.cli import run

_ARM = problems.get("two_link_arm", "stabilize")


def test_settings_in_brackets_are_parsed_as_literals():
  assert controllers.split_settings("mpc[horizon_s=2,noise=0.25,cost=reward]") == (
    "mpc",
    (("horizon_s", 2), ("noise", 0.25), ("cost", "reward")),
  )
  assert controllers.split_settings("lqr") == ("lqr", ())
  assert controllers.split_names("lqr,mpc[horizon_s=2,noise=0.25],cem") == [
    "lqr",
    "mpc[horizon_s=2,noise=0.25]",
    "cem",
  ]


@pytest.mark.parametrize(
  "name",
  ["lqr", "mpc[terminal=fqi,terminal_weight=10.0,horizon_s=0.2]", "fqi[sizes=(3, 5, 5, 5)]"],
)
def test_settings_are_written_back_as_the_command_line_reads_them(name):
  base, settings = controllers.split_settings(name)
  assert entry_text.join_settings(base, settings) == name
  assert controllers.split_settings(entry_text.join_settings(base, settings)) == (base, settings)


def test_a_budgeted_entry_names_the_planner_it_was_made_from():
  budgeted = controllers.entry("mpc[terminal=fqi,noise=0.1]").with_settings(budget=1000)
  assert budgeted.name == "mpc[terminal=fqi,noise=0.1,budget=1000]"
  assert budgeted.given == {"terminal": "fqi", "noise": 0.1, "budget": 1000}
  assert budgeted.unbudgeted_name == "mpc[terminal=fqi,noise=0.1]"
  assert controllers.entry("mpc").with_settings(budget=1000).unbudgeted_name == "mpc"


@pytest.mark.parametrize(
  "name, message",
  [
    ("mpc[horizon_s]", "'horizon_s', which is not key=value"),
    ("mpc[noise=0.1,noise=0.2]", "gives 'noise' twice"),
    ("mpc[noise=0.1", "is not NAME[key=value,...]"),
    (
      "mpc[horizon=2]",
      "mpc takes no setting 'horizon'; its settings: ['horizon_s', 'cost', 'budget', 'terminal',",
    ),
  ],
)
def test_bad_settings_are_refused_naming_them(name, message):
  with pytest.raises(ValidationError, match=message.replace("[", r"\[")):
    controllers.check_entries([name], [_ARM])


def test_a_factory_without_settings_refuses_them():
  with pytest.raises(EntryError, match=r"user_entry:make\[gain=2\]: make\(\) takes no settings"):
    controllers.entry("support.user_entry:make[gain=2]")


def test_a_setting_reaches_the_planner_and_the_row(tmp_path):
  payload = benchmark.run(
    tmp_path / "b", controllers=["mpc[horizon_s=0.5,samples=4]"], problems=[_ARM], starts=1,
    videos=False,
  )  # fmt: skip
  (row,) = payload["rows"]
  assert row["settings"]["horizon_s"] == 0.5 and row["settings"]["samples"] == 4
  assert row["online_steps_per_control_step"] == 4 * 10 * 5  # K x H x substeps.


@pytest.mark.slow  # Among the slowest of the fast loop's: the whole suite runs it.
def test_budgets_score_each_planner_at_each_budget(tmp_path):
  payload = benchmark.run(
    tmp_path / "b", controllers=["lqr", "mpc[horizon_s=0.5]", "ilqg[horizon_s=0.25]"],
    problems=[_ARM], starts=1, videos=False, budgets=[1000, 8000],
  )  # fmt: skip
  rows = {r["controller"]: r for r in payload["rows"]}
  assert set(rows) == {
    "lqr",
    "mpc[horizon_s=0.5]",
    "ilqg[horizon_s=0.25]",
    "mpc[horizon_s=0.5,budget=1000]",
    "mpc[horizon_s=0.5,budget=8000]",
    "ilqg[horizon_s=0.25,budget=1000]",
    "ilqg[horizon_s=0.25,budget=8000]",
  }
  assert rows["mpc[horizon_s=0.5,budget=8000]"]["online_steps_per_control_step"] == 8000
  assert rows["mpc[horizon_s=0.5,budget=8000]"]["budget"] == 8000
  # Each budgeted row's line is the entry it was made from, its settings kept.
  assert rows["mpc[horizon_s=0.5,budget=8000]"]["planner"] == "mpc[horizon_s=0.5]"
  assert rows["mpc[horizon_s=0.5,budget=1000]"]["settings"]["samples"] == 20  # 1000 / (10 x 5).
  assert "budgets" in payload["files"] and payload["budgets"] == [1000, 8000]


def test_a_budget_that_holds_no_plan_is_not_run_and_says_why(tmp_path):
  payload = benchmark.run(
    tmp_path / "b", controllers=["ilqg[horizon_s=0.25]"], problems=[_ARM], starts=1,
    videos=False, budgets=[100, 8000],
  )  # fmt: skip
  (skipped,) = payload["infeasible"]
  assert skipped["controller"] == "ilqg[horizon_s=0.25,budget=100]"
  assert "below one iLQG iteration of 525 physics steps" in skipped["why"]
  assert {r["controller"] for r in payload["rows"]} == {
    "ilqg[horizon_s=0.25]",
    "ilqg[horizon_s=0.25,budget=8000]",
  }
  assert "Not run, their budget holds no plan" in (tmp_path / "b" / "benchmark.md").read_text()


@pytest.mark.slow  # Among the slowest of the fast loop's: the whole suite runs it.
def test_the_real_time_mode_reports_its_factor_and_the_machine(tmp_path):
  result = run(
    "benchmark", "--out", str(tmp_path / "b"), "--controllers", "lqr,mpc[samples=4]",
    "--problems", "two_link_arm/stabilize", "--starts", "1", "--no-video", "--real-time",
  )  # fmt: skip
  assert result.returncode == 0, result.stderr
  payload = json.loads((tmp_path / "b" / "benchmark.json").read_text())
  assert payload["real_time"] is True and payload["machine"]["cores"] >= 1
  for row in payload["rows"]:
    assert row["real_time"]["factor"] > 0 and row["real_time"]["missed_deadlines"] >= 0
  assert "real-time factor" in result.stdout


@pytest.mark.slow  # The agent's episode takes its real duration: 10 s on the arm.
def test_the_real_time_agent_reports_replans_and_plan_ages(tmp_path):
  result = run(
    "benchmark", "--out", str(tmp_path / "b"), "--controllers", "mpc[samples=4]",
    "--problems", "two_link_arm/stabilize", "--starts", "1", "--no-video",
    "--real-time", "agent",
  )  # fmt: skip
  assert result.returncode == 0, result.stderr
  payload = json.loads((tmp_path / "b" / "benchmark.json").read_text())
  assert payload["real_time"] == "agent" and payload["machine"]["cores"] >= 1
  (row,) = payload["rows"]
  rt = row["real_time"]
  assert rt["mode"] == "agent" and rt["replans_per_s"] > 0 and rt["plans"] >= 1
  assert 0 <= rt["plan_age_ms_median"] <= rt["plan_age_ms_p99"]
  assert rt["no_plan_steps"] >= 1  # Step 0 comes before any plan is finished.
  assert "agent; plan age" in result.stdout


def test_the_real_time_agent_refuses_an_entry_that_is_not_a_planner(tmp_path):
  result = run(
    "benchmark", "--out", str(tmp_path / "b"), "--controllers", "lqr,mpc",
    "--problems", "two_link_arm/stabilize", "--real-time", "agent", check=False,
  )  # fmt: skip
  assert result.returncode == 2
  assert "--real-time 'agent' runs planner entries only" in result.stderr
  assert "['lqr']" in result.stderr
