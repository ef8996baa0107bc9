"""The factored build is streamed: each chunk's transitions go straight into the model's
arrays, so the build's peak memory is the model plus a bounded buffer
(`builder.build_buffer_bytes`). Measured in a child process, whose peak is its own, reset
to its resident set just before the build (Linux's clear_refs), so that an earlier spike
(an import, a first call) is not counted as the build's."""

import json
import subprocess
import sys

import pytest

_CHILD = r"""
import json, re
from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions, builder, durations
from fqi_mujoco.problems import paper_setup

def status(key):  # This process's VmRSS or VmHWM (its peak), bytes.
  with open("/proc/self/status") as f:
    return int(re.search(key + r":\s+(\d+) kB", f.read())[1]) * 1024

env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK)
acts = actions.bound_levels(env.action_spec())
# A small build first, so the libraries' one-off allocations are in the baseline.
builder.build_model(env, paper_setup.scaled_arm_partition(3, 3), acts, layout="factored")
partition = paper_setup.scaled_arm_partition(28, 17)
with open("/proc/self/clear_refs", "w") as f:
  f.write("5")  # The peak (VmHWM) from here: what came before is not the build's.
before = status("VmRSS")
# Chunks of 8,192 rows: a buffer small beside the model, so a second copy would show.
model = builder.build_model(env, partition, acts, layout="factored", chunk_size=8192)
peak = status("VmHWM")
print(json.dumps({
  "growth": peak - before,
  "model": model.nbytes,
  "buffer": builder.build_buffer_bytes(
    env, partition, len(acts), durations.n_substeps(env), chunk_size=8192
  ),
  "transitions": model.n_transitions,
}))
"""
# malloc's arenas and numpy's small caches, beyond any array of ours.
_SLACK = 32 * 2**20


@pytest.mark.slow  # A 2 M-transition build: about 15 s on 2 cores.
def test_the_factored_builds_peak_is_its_model_and_the_stated_buffer():
  out = subprocess.run(
    [sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=600, check=True
  )
  facts = json.loads(out.stdout.strip().splitlines()[-1])
  assert facts["transitions"] == 28**2 * 17**2 * 9
  # The model dominates: a second copy of it (a concatenation at the end) would not fit.
  assert facts["model"] > 2 * (facts["buffer"] + _SLACK)
  assert facts["growth"] <= facts["model"] + facts["buffer"] + _SLACK, facts
