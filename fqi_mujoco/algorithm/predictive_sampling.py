"""Moved to fqi_mujoco.algorithm.planners.predictive_sampling (0.7.0);
this path goes in the next release."""

from fqi_mujoco.deprecation import moved

moved(__name__, "fqi_mujoco.algorithm.planners.predictive_sampling")
