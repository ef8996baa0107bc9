"""The robustness study, as Real AI Gym scores it: the grid and its folder (`study`), the
criteria and one perturbed run (`criteria`), the plant's perturbations (`perturbations`),
the scores (`scores`) and their intervals over the starts (`intervals`).

The names of 0.6.0's `fqi_mujoco.studies.robustness` module are here too."""

from fqi_mujoco.studies.robustness.study import (
  ROBUSTNESS_JSON,
  RobustnessCell,
  markdown_tables,
  run,
  scores,
)

__all__ = ["run", "markdown_tables", "scores", "RobustnessCell", "ROBUSTNESS_JSON"]
