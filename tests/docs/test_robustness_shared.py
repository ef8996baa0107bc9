"""The planners' coarser robustness grid beside the main one: every entry scored over the
values both grids ran, so a 3-step grid's row compares like with like."""

import json
import pathlib

import pytest
import results_pages

from fqi_mujoco.errors import ValidationError

_ROOT = pathlib.Path(__file__).resolve().parents[2]

_MAIN = _ROOT / "docs" / "results" / "data" / "robustness" / "robustness.json"


def _coarse_copy(main, controller, keep):
  """LQR's runs of the main grid at every `keep`-th value, renamed: a 3-step grid's twin."""
  values = {c: main["values"][c][::keep] for c in main["criteria"]}
  wanted = {c: {round(v * 1e6) for v in vs} for c, vs in values.items()}
  wanted["measurement_noise_filtered"] = wanted["measurement_noise"]
  runs = [
    {**r, "controller": controller}
    for r in main["runs"]
    if r["controller"] == "lqr"
    and (r["criterion"] == "nominal" or round(r["value"] * 1e6) in wanted[r["criterion"]])
  ]
  return {**main, "values": values, "runs": runs}


def _rows(text, problem):
  block = text.split(f"{problem}\n\n", 1)[1].split("\n\n", 1)[0]
  return {line.split(" | ")[0].strip("| "): line for line in block.splitlines()[2:]}


def test_the_main_entries_are_scored_at_the_coarse_grids_values_alone(tmp_path):
  main = json.loads(_MAIN.read_text())
  path = tmp_path / "robustness.json"
  path.write_text(json.dumps(_coarse_copy(main, "lqr-twin", 2)))
  text = results_pages.render("robustness_shared", path)
  for problem in ("two_link_arm/stabilize", "pendulum/swingup"):
    rows = _rows(text, problem)
    # LQR's row recomputed over the shared values equals its twin's, cell for cell.
    assert rows["lqr"].split(" | ")[1:] == rows["lqr-twin"].split(" | ")[1:]
    assert {"fqi", "fqi-greedy", "lqr", "lqr-twin"} <= set(rows)
  # ... and differs from the main grid's own 5-step row somewhere: the values matter.
  full = results_pages.render("robustness", _MAIN)
  assert _rows(text, "pendulum/swingup")["lqr"] != _rows(full, "pendulum/swingup")["lqr"]


def test_a_grid_with_values_the_main_grid_never_ran_is_refused(tmp_path):
  main = json.loads(_MAIN.read_text())
  payload = _coarse_copy(main, "lqr-twin", 2)
  payload["values"]["delay"] = [0.0, 7.0, 20.0]
  path = tmp_path / "robustness.json"
  path.write_text(json.dumps(payload))
  with pytest.raises(ValidationError, match="delay's values are not all in the main grid"):
    results_pages.render("robustness_shared", path)
