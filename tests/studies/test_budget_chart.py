"""The budget chart: one line per planner, the entry a budgeted row was made from."""

from fqi_mujoco.rendering import budget_chart


def _row(planner, budget, iqm, terminal="none"):
  return {
    "controller": f"{planner}@{budget}", "problem": "pendulum/swingup", "planner": planner,
    "budget": budget, "iqm": iqm, "ci95": [iqm - 1, iqm + 1],
    "online_steps_per_control_step": budget, "settings": {"terminal": terminal},
  }  # fmt: skip


def test_two_planners_of_one_base_are_two_lines_named_apart(monkeypatch):
  drawn = []
  monkeypatch.setattr(budget_chart, "save", lambda figure, path: drawn.append(figure) or path)
  terminal = "mpc[terminal=fqi,horizon_s=0.2]"
  rows = [
    _row("mpc", 1000, 900.0), _row("mpc", 4000, 910.0),
    _row(terminal, 1000, 920.0, "fqi"), _row(terminal, 4000, 930.0, "fqi"),
    {**_row("lqr", None, 300.0), "controller": "lqr", "online_steps_per_control_step": 0},
  ]  # fmt: skip
  budget_chart.budget_figure(rows, "unused.png")
  (axes, *_) = drawn[0].axes
  lines = {line.get_label(): line for line in axes.get_lines()}
  assert set(lines) == {"mpc", "mpc + fqi V", "lqr (0)"}
  assert list(lines["mpc + fqi V"].get_ydata()) == [920.0, 930.0]
  assert lines["mpc"].get_marker() != lines["mpc + fqi V"].get_marker()
