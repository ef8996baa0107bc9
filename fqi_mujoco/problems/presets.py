"""Named settings of the entries, which a registered problem chooses from (`presets`).

Each is chosen per problem by its entry's tuning sweep on the tuning seeds
(`studies/tuning/baselines.py`), and the sweep tries exactly these.

SAC's: gSDE, state-dependent exploration noise held for the 64 steps between updates
(Raffin, Kober, Stulp, CoRL 2021; RL Baselines3 Zoo tunes SAC so on MountainCarContinuous,
the sparse-reward task of its set), with as many gradient steps as environment steps, like
the defaults; and a warm-up of 10,000 uniformly random steps before learning (the Zoo's
SAC setting of the MuJoCo locomotion tasks). gSDE swung pendulum up (931.7 against the
defaults' 64.3) and cartpole (835.4 against 736.3); the warm-up was the only setting that
reached the arm's box (-26.7 against -49.1).
"""

from typing import Any

__all__ = ["CEM", "ILQG", "MPC", "SAC_GSDE", "SAC_WARM_UP", "planners"]

SAC_GSDE: dict[str, Any] = {
  "hyperparameters": {"use_sde": True, "train_freq": 64, "gradient_steps": 64}
}
SAC_WARM_UP: dict[str, Any] = {"hyperparameters": {"learning_starts": 10_000}}

# The planners' presets, by their coordinate sweeps on the tuning seeds
# (`studies/tuning/planners.py`; the rows are docs/results/data/tuning/{mpc,ilqg}.json).
# Predictive sampling: the best mean at each coordinate; of the sample counts, the smallest
# within 2% of the best (acrobot: 128 samples scored 662.9, 32 scored 652.0).
MPC: dict[str, dict[str, Any]] = {
  "two_link_arm/stabilize": {"horizon_s": 1.0, "noise": 0.01, "knots": 4, "samples": 128},
  "pendulum/swingup": {"horizon_s": 1.0, "noise": 0.25, "knots": 4, "samples": 16},
  "cartpole/balance": {"horizon_s": 1.0, "noise": 0.01, "knots": 4, "samples": 16},
  "cartpole/swingup": {"horizon_s": 1.0, "noise": 0.05, "knots": 4, "samples": 16},
  "point_mass/easy": {"horizon_s": 1.0, "noise": 0.1, "knots": 4, "samples": 16},
  "acrobot/swingup": {"horizon_s": 2.0, "noise": 0.1, "knots": 4, "samples": 32},
}
# The cross-entropy method was not swept: it takes the sampler's horizon and noise as its
# starting deviation, with its own defaults otherwise.
CEM: dict[str, dict[str, Any]] = {
  name: {"horizon_s": s["horizon_s"], "noise": s["noise"]} for name, s in MPC.items()
}
# iLQG, by its sweep run with an earlier tie rule: at every coordinate a value within 2% of
# the best mean that ran faster was taken (pendulum's 1 s horizon, 926.3, over 2 s, 927.0;
# cartpole swingup's LQR cost, 809.9, over the goal's, 826.2). Problems its sweep did not
# reach (acrobot: stopped for time) keep the class's defaults.
ILQG: dict[str, dict[str, Any]] = {
  "two_link_arm/stabilize": {"cost": "lqr", "horizon_s": 0.5, "iterations": 1},
  "pendulum/swingup": {"cost": "goal", "horizon_s": 1.0, "iterations": 1},
  "cartpole/balance": {"cost": "goal", "horizon_s": 1.0, "iterations": 1},
  "cartpole/swingup": {"cost": "lqr", "horizon_s": 1.0, "iterations": 1},
  "point_mass/easy": {"cost": "lqr", "horizon_s": 0.5, "iterations": 1},
}


def planners(name: str) -> tuple[tuple[str, dict[str, Any]], ...]:
  """The planners' (entry, settings) presets of the problem `name` ("domain/task")."""
  out = [(entry, table[name]) for entry, table in (("mpc", MPC), ("cem", CEM), ("ilqg", ILQG))
         if name in table]  # fmt: skip
  return tuple(out)
