"""Arm problems shared by the solver tests: the paper's, and a small one for references."""

import functools
from typing import Any

from dm_control.rl import control

from fqi_mujoco import tasks
from fqi_mujoco.algorithm import actions, builder, fuzzy_model
from fqi_mujoco.algorithm.partition import ProductPartition
from fqi_mujoco.problems import paper_setup


def arm_env(**task_kwargs: Any) -> control.Environment:
  return tasks.load(paper_setup.DOMAIN, paper_setup.TASK, task_kwargs=task_kwargs)


def small_partition() -> ProductPartition:
  return paper_setup.arm_partition((-180, -90, 0, 5, 90), (-360, 0, 360))


@functools.cache
def paper_model() -> fuzzy_model.FuzzyModel:
  env = arm_env()
  return builder.build_model(
    env, paper_setup.arm_partition(), actions.bound_levels(env.action_spec())
  )


@functools.cache
def small_model() -> fuzzy_model.FuzzyModel:
  env = arm_env()
  return builder.build_model(env, small_partition(), actions.bound_levels(env.action_spec()))
