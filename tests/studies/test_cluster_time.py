"""The cluster-time projection: Prop. 1's iteration bound against Algorithm 1's own count,
the projection's arithmetic by hand, and a small run on a local Ray cluster."""

import json
import math
import os

import pytest

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions, builder, q_iteration
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.runner import cells
from fqi_mujoco.storage.results_dir import check_listed_files
from fqi_mujoco.studies import cluster_time, consistency


def test_the_iteration_bound_is_prop_1s_contraction_from_theta_zero():
  assert cluster_time.iteration_bound(0.98, 1.0) == 913
  assert cluster_time.iteration_bound(0.98 ** (1 / 8), 1.0) == 7296
  # By its definition: the first L with gamma^(L-1) max|r| <= eps.
  for gamma, r in ((0.5, 3.0), (0.9, 1.0), (0.99, 20.0)):
    bound = cluster_time.iteration_bound(gamma, r)
    assert gamma ** (bound - 1) * r <= 1e-8 < gamma ** (bound - 2) * r
  assert cluster_time.iteration_bound(0.98, 1e-9) == 1
  with pytest.raises(ValidationError, match="gamma must satisfy 0 < gamma < 1, got 1.0"):
    cluster_time.iteration_bound(1.0, 1.0)


def test_algorithm_1_stops_within_the_bound_on_the_papers_grid():
  env = tasks.load("two_link_arm", "stabilize")
  model = builder.build_model(
    env, consistency.partition(0), actions.bound_levels(env.action_spec())
  )
  for gamma in (0.9, 0.98):
    result = q_iteration.parallel_q_iteration(model, gamma=gamma, eps=1e-8)
    bound = cluster_time.iteration_bound(gamma, float(abs(model.rewards).max()))
    assert result.converged and result.iterations <= bound, (gamma, result.iterations, bound)


def test_the_projection_is_its_formulas():
  rates = {
    "build_s_per_transition": 4e-5,
    "sweep_s_per_transition": 1e-7,
    "round_s_per_transition": 1.5e-7,
    "bytes_per_transition": 56.0,
  }
  n, m = 1000, 9
  rows = cluster_time.project(
    rates, n_sets=n, n_actions=m, iterations=913, workers=[4], bandwidth=1e6, local_cores=2
  )
  here, cluster = rows
  total = n * m
  assert here["where"] == "this machine" and cluster["where"] == "cluster"
  assert math.isclose(here["compute_s"] + here["exchange_s"], total * 1.5e-7 / 2)
  assert here["exchange_s"] == here["exchange_best_s"] and here["wall_s"] == here["wall_best_s"]
  assert math.isclose(cluster["build_s"], total * 4e-5 / 4)
  assert math.isclose(cluster["compute_s"], total * 1e-7 / 4)
  assert math.isclose(cluster["exchange_s"], 5 * total * 8 / 1e6)  # All on one link.
  assert math.isclose(cluster["exchange_best_s"], 2 * total * 8 / 1e6)  # One theta a link.
  assert cluster["bytes_per_iteration"] == 5 * total * 8
  iteration = cluster["compute_s"] + cluster["exchange_s"]
  assert math.isclose(cluster["wall_s"], cluster["build_s"] + 913 * iteration)
  assert cluster["wall_best_s"] < cluster["wall_s"]
  assert math.isclose(cluster["worker_gb"], (total / 4 * 56 + total * 8) / 1e9)


def test_a_bad_argument_is_named_before_any_work(tmp_path):
  with pytest.raises(ValidationError, match="sample must be 1 to this machine's"):
    cluster_time.run(tmp_path / "p", level=1, sample=(os.cpu_count() or 1) + 1)
  with pytest.raises(ValidationError, match=r"calibrate must be levels below 1, got \[1\]"):
    cluster_time.run(tmp_path / "p", level=1, calibrate=(1,))
  with pytest.raises(ValidationError, match="workers must be positive integers"):
    cluster_time.run(tmp_path / "p", level=1, workers=[0])
  with pytest.raises(ValidationError, match="levels must be among"):
    cluster_time.run(tmp_path / "p", level=4)
  assert not (tmp_path / "p").exists()
  if cells.ray_available():  # Refused before Ray is asked for anything.
    from fqi_mujoco.runner import ray_solve

    env = tasks.load("two_link_arm", "stabilize")
    acts = actions.bound_levels(env.action_spec())
    with pytest.raises(ValidationError, match="gamma must satisfy 0 <= gamma < 1, got 1.0"):
      ray_solve.sample_blocks(
        lambda: env, consistency.partition(0), acts, blocks=4, sample=2, gamma=1.0
      )


@pytest.mark.slow
def test_a_small_projection_on_a_local_ray_cluster(tmp_path):
  if not cells.ray_available():
    if os.environ.get("CI"):
      pytest.fail("Ray is not installed on this CI machine: install the project with '.[ray]'")
    pytest.skip("Ray is not installed (pip install -e '.[ray]'): the optional engine is untested")
  payload = cluster_time.run(
    tmp_path / "p", level=1, blocks=8, sample=2, sweeps=2, workers=[4], calibrate=(0,),
    chunk_size=1 << 12,  # Blocks of 12,288 rows: 8 of them, 7 full-size.
  )  # fmt: skip
  written = json.loads((tmp_path / "p" / cluster_time.MANIFEST).read_text())
  assert check_listed_files(tmp_path / "p", manifest=cluster_time.MANIFEST) == []
  assert written["run"]["wall_s"] is None or written["run"]["wall_s"] > 0
  first, last = payload["samples"]
  assert first["rows"][0] == 0 and last["rows"][0] > first["rows"][1]  # Spread, apart.
  assert first["transitions"] == last["transitions"]  # Full-size blocks only.
  # The factored layout holds a reward and D (int32, float64) pairs a transition.
  assert payload["rates"]["bytes_per_transition"] == 8 + 12 * 4
  assert all(len(s["sweep_s"]) == len(s["round_s"]) == 2 for s in payload["samples"])
  (calibrated,) = payload["calibration"]
  assert calibrated["level"] == 0 and calibrated["iterations"] <= calibrated["bound"] == 913
  fixed, refined = payload["cells"]
  here = fixed["rows"][0]
  assert here["where"] == "this machine" and here["exchange_s"] >= 0  # A round holds its sweeps.
  assert [r["iterations"] for r in fixed["rows"]] == [913, 913]
  assert refined["gamma"] == 0.98**0.5  # Level 1's refined Ts, 0.025 s.
  assert [r["iterations"] for r in refined["rows"]] == [1825, 1825]
  assert refined["ts"] == 0.025 and fixed["ts"] == 0.05
  assert "| 0.05 | 2 (this machine) |" in (tmp_path / "p" / "projection.md").read_text()
