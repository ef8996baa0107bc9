"""`fqi-mujoco bench`'s planner section: a plan's time beside the raw roll-outs it makes.

Predictive sampling on acrobot swingup at the tuned size (K = 32 roll-outs of 2 s): the
median time of one `plan` (drawing, splines, roll-outs, costs, choice, shift) against the
median time of `mujoco.rollout` alone on the same K x H physics steps, with every array
made beforehand and the same threads. Their ratio is the planner's overhead, the two timed
alternately (a plan, the roll-outs, a plan, ...), so that a machine whose speed changes
part-way weighs on both.
"""

import os
from typing import Any

import mujoco
from mujoco import rollout
import numpy as np

from fqi_mujoco.algorithm import state
from fqi_mujoco.controllers.interface import own_model
from fqi_mujoco.controllers.mpc import SamplingMPC, Settings
from fqi_mujoco.problems import registry
from fqi_mujoco.studies.speed.timing import alternate_medians

__all__ = ["planner_section"]

TARGET_OVERHEAD_MAX = 1.2  # A plan within 20% of its raw roll-outs.


def planner_section(quick: bool, log: Any) -> dict[str, Any]:
  """The planner's time per plan, the raw roll-outs' and their ratio."""
  problem = registry.get("acrobot", "swingup")
  samples, horizon_s, repeats = (8, 0.5, 3) if quick else (32, 2.0, 20)
  log(f"planner: mpc on {problem.name}, K {samples}, {horizon_s} s, against raw rollouts")
  env = problem.environment(random=0)
  env.reset()
  x = state.physics_state(env.physics)
  controller = SamplingMPC(
    Settings(samples=samples, horizon_s=horizon_s, noise=0.1), goal=problem.goal
  )
  prepared = controller.prepare(env)
  planner = controller.planner
  model, _ = own_model(env)
  threads = len(os.sched_getaffinity(0))
  datas = [mujoco.MjData(model) for _ in range(threads)]
  nstep = prepared.online_steps_per_control_step // samples
  initial = np.tile(state.full_states(model, x[None]), (samples, 1))
  controls = np.zeros((samples, nstep, model.nu))
  out = np.empty((samples, nstep, initial.shape[1]))
  sensors = np.empty((samples, nstep, model.nsensordata))
  with rollout.Rollout(nthread=threads) as pool:

    def raw() -> None:
      pool.rollout(
        [model] * samples, datas, initial, controls, nstep=nstep, skip_checks=True,
        state=out, sensordata=sensors,
      )  # fmt: skip

    planner.plan(x)  # Untimed first calls: each one's threads and buffers are set up.
    raw()
    plan_s, raw_s = alternate_medians(lambda: planner.plan(x), raw, repeats)
  controller.close()
  return {
    "problem": problem.name,
    "samples": samples,
    "horizon_s": horizon_s,
    "physics_steps": prepared.online_steps_per_control_step,
    "plan_ms": plan_s * 1e3,
    "rollout_ms": raw_s * 1e3,
    "plan_over_rollout": plan_s / raw_s,
    "target_max": TARGET_OVERHEAD_MAX,
  }
