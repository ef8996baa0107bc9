"""The baselines' tuning sweeps on the tuning seeds: LQR's and SAC's grids (`baselines`)
and the planners' and fuzzy Q-iteration's coordinate sweeps (`planners`).

The names of 0.6.0's `fqi_mujoco.studies.tuning` module are here too."""

from fqi_mujoco.studies.tuning.baselines import GRIDS, label, sweep

__all__ = ["GRIDS", "label", "sweep"]
