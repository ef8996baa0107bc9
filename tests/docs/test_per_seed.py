"""The per-seed table: each entry's return from each seed, the best of them, and the
refusals of files it cannot compare."""

import json

import numpy as np
import pytest
import results_pages

from fqi_mujoco.errors import ValidationError


def _row(controller, returns, *, problem="pendulum/swingup", seeds=(100, 101, 102)):
  return {"controller": controller, "problem": problem, "seeds": list(seeds), "returns": returns}


def _render(tmp_path, rows):
  path = tmp_path / "benchmark.json"
  path.write_text(json.dumps({"rows": rows}))
  return results_pages.render("per_seed", path)


def test_the_best_column_is_each_seeds_maximum_and_its_summaries_are_its_own(tmp_path):
  text = _render(
    tmp_path, [_row("mpc", [900.0, 700.0, 1000.0]), _row("fqi", [910.0, 690.0, 990.0])]
  )
  lines = text.splitlines()
  assert lines[0] == "| seed | (1) | (2) | best of them |"
  assert "| 100 | 900.0 | 910.0 | 910.0 |" in lines
  assert "| 101 | 700.0 | 690.0 | 700.0 |" in lines
  # The best column's mean (910 + 700 + 1000) / 3 is above both entries' own means.
  assert "| **mean** | **866.7** | **863.3** | **870.0** |" in lines
  assert "| **min** | **700.0** | **690.0** | **700.0** |" in lines
  assert "- (1) `mpc`" in lines and "- (2) `fqi`" in lines


def test_budgeted_rows_are_left_out(tmp_path):
  budgeted = {**_row("mpc", [1.0, 1.0, 1.0]), "budget": 1000}
  text = _render(tmp_path, [_row("mpc", [900.0, 700.0, 1000.0]), budgeted])
  assert text.splitlines()[0] == "| seed | (1) | best of them |"


def test_rows_of_two_problems_or_of_other_seeds_are_refused(tmp_path):
  with pytest.raises(ValidationError, match="exactly one problem"):
    _render(tmp_path, [_row("mpc", [1.0] * 3), _row("mpc", [1.0] * 3, problem="acrobot/swingup")])
  with pytest.raises(ValidationError, match="same seeds"):
    _render(tmp_path, [_row("mpc", [1.0] * 3), _row("fqi", [1.0] * 3, seeds=(0, 1, 2))])


def test_the_pendulums_low_seeds_are_the_ones_that_start_hanging():
  # The planners' page explains the pendulum's lowest returns by their starts: the seeds
  # whose best return is below 780 are those that start more than 120 degrees from
  # upright, between 121 and 177. A rerun of the committed file must keep that true.
  from fqi_mujoco.problems import goals, registry

  path = results_pages._DATA / "pendulum-per-seed" / "benchmark.json"
  rows = json.loads(path.read_text())["rows"]
  best = {s: max(r["returns"][i] for r in rows) for i, s in enumerate(rows[0]["seeds"])}
  problem = registry.named("pendulum/swingup")
  from_upright = {}
  for seed in best:
    env = problem.environment(random=seed)
    env.reset()
    # 0 is upright; wrapped as every cost and rule here wraps an angle.
    from_upright[seed] = abs(np.degrees(goals.wrap_angle(env.physics.data.qpos[0])))
    assert env.physics.data.qvel[0] == 0.0  # At rest.
  low = {s for s, b in best.items() if b < 780}
  assert low == {s for s, a in from_upright.items() if a > 120}
  assert min(from_upright[s] for s in low) >= 121 and max(from_upright[s] for s in low) <= 177


def test_fixed_starts_are_named_by_their_states(tmp_path):
  # A run near the goal (`benchmark --near-goal`) has starts, not seeds: a line per start.
  def fixed(controller, returns, x0s):
    starts = [{"x0": list(x0)} for x0 in x0s]
    return {"controller": controller, "problem": "acrobot/swingup", "starts": starts,
            "returns": returns}  # fmt: skip

  x0s = [(-0.05, 0.0, 0.0, 0.0), (0.05, 0.0, 0.0, 0.0)]
  lines = _render(tmp_path, [fixed("lqr", [990.0, 991.0], x0s), fixed("fqi", [300.0, 320.0], x0s)])
  lines = lines.splitlines()
  assert lines[0] == "| start | (1) | (2) | best of them |"
  assert "| x0 = (-0.05, 0, 0, 0) | 990.0 | 300.0 | 990.0 |" in lines
  assert "| x0 = (0.05, 0, 0, 0) | 991.0 | 320.0 | 991.0 |" in lines
  with pytest.raises(ValidationError, match="same seeds or starts"):
    _render(tmp_path, [fixed("lqr", [1.0, 1.0], x0s), fixed("fqi", [1.0, 1.0], x0s[::-1])])
