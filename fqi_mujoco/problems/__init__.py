"""Problems: the one home of what the project knows about a task.

A registered problem (`registry`) carries the task's environment and partition, its
evaluation protocol, its planning goal for model-based entries, its per-entry presets and
its Gymnasium id. Beside it: the environments' one loader (`environments`), the paper's
settings (`paper_setup`), success rules (`success`), planning goals (`goals`), the suite's
rewards as functions of a batch of states (`suite_rewards`), the model parameters the
robustness criteria scale (`model_parameters`), a problem started near its goal
(`near_goal`), and fuzzy Q-iteration applied to a problem (`solving`).
"""

from fqi_mujoco.problems.near_goal import near_goal, near_goal_starts
from fqi_mujoco.problems.protocol import Protocol
from fqi_mujoco.problems.registry import (
  GROUP,
  PROBLEMS,
  Problem,
  ad_hoc,
  arm_problem,
  get,
  named,
  names,
  on_register,
  register,
  registered,
  unregister,
  with_arm_options,
)
from fqi_mujoco.problems.success import Success

__all__ = [
  "GROUP",
  "PROBLEMS",
  "Problem",
  "Protocol",
  "Success",
  "ad_hoc",
  "arm_problem",
  "get",
  "named",
  "names",
  "near_goal",
  "near_goal_starts",
  "on_register",
  "register",
  "registered",
  "unregister",
  "with_arm_options",
]
