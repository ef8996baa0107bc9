"""Named settings of the entries, which a registered problem chooses from (`presets`), and
the planners' presets as a registration writes them.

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
import warnings

__all__ = ["SAC_GSDE", "SAC_WARM_UP", "planners"]

SAC_GSDE: dict[str, Any] = {
  "hyperparameters": {"use_sde": True, "train_freq": 64, "gradient_steps": 64}
}
SAC_WARM_UP: dict[str, Any] = {"hyperparameters": {"learning_starts": 10_000}}

# The planners' presets are written on each problem's registration (`registry`), from
# their coordinate sweeps on the tuning seeds (`studies/tuning/planners.py`; the rows are
# docs/results/data/tuning/{mpc,ilqg,ilqg-arm,ilqg-acrobot}.json). Predictive sampling:
# the best mean at each coordinate; of the sample counts, the smallest within 2% of the
# best (acrobot: 128 samples scored 662.9, 32 scored 652.0). iLQG's presets are a first
# sweep's, run with an earlier tie rule (at every coordinate a value within 2% of the best
# mean that ran faster) over horizons of 0.5 to 2 s, and every committed iLQG row was
# scored with them. The current rule over 0.2 to 3 s chooses the same on cartpole balance
# and four others: the arm's 0.3 s horizon (-23.5 against the preset's -24.2), pendulum's
# 2 s (927.0 against 926.3), cartpole swingup's goal cost (826.2 against the "lqr" cost's
# 809.9) and point mass's 0.2 s (908.9 against 908.8). Acrobot, which the first sweep did
# not reach, keeps the class's defaults: its sweep chose the "lqr" cost, 2 s and 2
# iterations (25.8 against 5.8), and the committed acrobot rows are the defaults'.


def planners(
  *, mpc: dict[str, Any], ilqg: dict[str, Any] | None = None
) -> tuple[tuple[str, dict[str, Any]], ...]:
  """One problem's planner presets, (entry, settings) pairs: `mpc`'s; `cem`'s, which was
  not swept and takes the sampler's horizon and noise (its starting deviation) with its
  own defaults otherwise; and `ilqg`'s where its sweep reached the problem."""
  cem = {"horizon_s": mpc["horizon_s"], "noise": mpc["noise"]}
  return (("mpc", mpc), ("cem", cem), *((("ilqg", ilqg),) if ilqg is not None else ()))


# The built-in registrations, for 0.6.0's tables below: set by `registry` once it has
# made them (this module cannot import the registry, which imports it).
_BUILT_IN: dict[Any, Any] = {}


def keep_built_in(problems: dict[Any, Any]) -> None:
  """Keeps the built-in registrations, from which 0.6.0's tables are read back."""
  _BUILT_IN.update(problems)


def __getattr__(name: str) -> Any:
  """0.6.0's tables keyed by problem name (`MPC`, `CEM`, `ILQG`), read back from the
  built-in registrations with a warning: they go in the next release."""
  if name not in ("MPC", "CEM", "ILQG"):
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
  warnings.warn(
    f"presets.{name} moved to each problem's registration in 0.7.0 (Problem.presets); the "
    f"table goes in the next release",
    DeprecationWarning,
    stacklevel=2,
  )
  entry = name.lower()
  return {
    p.name: dict(settings) for p in _BUILT_IN.values() for e, settings in p.presets if e == entry
  }
