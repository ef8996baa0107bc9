"""Named settings of the entries, which a registered problem chooses from (`presets`).

Each is chosen per problem by its entry's tuning sweep on the tuning seeds
(`studies/tuning.py`), and the sweep tries exactly these.

SAC's: gSDE, state-dependent exploration noise held for the 64 steps between updates
(Raffin, Kober, Stulp, CoRL 2021; RL Baselines3 Zoo tunes SAC so on MountainCarContinuous,
the sparse-reward task of its set), with as many gradient steps as environment steps, like
the defaults; and a warm-up of 10,000 uniformly random steps before learning (the Zoo's
SAC setting of the MuJoCo locomotion tasks). gSDE swung pendulum up (931.7 against the
defaults' 64.3) and cartpole (835.4 against 736.3); the warm-up was the only setting that
reached the arm's box (-26.7 against -49.1).
"""

from typing import Any

__all__ = ["MPC_ACROBOT", "CEM_ACROBOT", "SAC_GSDE", "SAC_WARM_UP"]

SAC_GSDE: dict[str, Any] = {
  "hyperparameters": {"use_sde": True, "train_freq": 64, "gradient_steps": 64}
}
SAC_WARM_UP: dict[str, Any] = {"hyperparameters": {"learning_starts": 10_000}}

# Predictive sampling on acrobot, by its coordinate sweep (`studies/planner_tuning.py`,
# results/tuning/mpc.json): a 2 s horizon (612.7 against 333.3 at 1 s), noise 0.1 (652.0),
# 4 knots; 128 samples scored 662.9, within 2% of 32's, at four times the time.
MPC_ACROBOT: dict[str, Any] = {"horizon_s": 2.0, "noise": 0.1, "knots": 4, "samples": 32}
# The cross-entropy method on acrobot takes the sampler's horizon; it was not swept.
CEM_ACROBOT: dict[str, Any] = {"horizon_s": 2.0, "noise": 0.1}
