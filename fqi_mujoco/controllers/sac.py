"""Soft Actor-Critic as a benchmark entry: a policy learned from environment steps.

Haarnoja, Zhou, Abbeel, Levine, "Soft Actor-Critic: Off-Policy Maximum Entropy Deep
Reinforcement Learning with a Stochastic Actor" (ICML 2018), as Stable-Baselines3 implements
it (Raffin et al., JMLR 2021), with its default settings or the hyperparameters given
(the benchmark's, per problem, are the problems' presets, chosen by a tuning sweep:
`studies/tuning/baselines.py`),
trained through the task's Gymnasium environment (`fqi_mujoco.gymnasium_envs.wrapper`) for a
budget counted in environment steps. It needs the optional extra
`pip install -e '.[rl]'` (Stable-Baselines3 and torch); nothing imports them without it.

The policy acts on the task's observation. At each control step the controller computes
that observation from the observed (qpos, qvel) on its own nominal copy of the task, as a
real controller computes its features from its sensors, never from the plant.

A trained model is saved (`PATH.zip`, Stable-Baselines3's format) beside its record
(`PATH.json`: the settings, the training's wall time and the learning curve:
`sac_models`). A later `prepare` with the same settings loads it instead of training
again, and reports the training's recorded cost.
"""

from collections.abc import Callable
import dataclasses
import importlib.util
import pathlib
import sys
import time
from typing import Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.controllers.interface import (
  DEFAULT_TRAIN_STEPS,
  EntryOptions,
  Preparation,
)
from fqi_mujoco.controllers.maker import Maker
from fqi_mujoco.controllers.sac_models import Curve, ModelStore, task_of
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem

__all__ = [
  "SoftActorCritic",
  "available",
  "check_hyperparameters",
  "DEFAULT_TRAIN_STEPS",
  "HYPERPARAMETERS",
  "Settings",
  "make",
]

# The constructor arguments of Stable-Baselines3's SAC a setting may override, with the
# types they take here (what a JSON record holds): the rest keep the library's defaults.
HYPERPARAMETERS: dict[str, tuple[type, ...]] = {
  "learning_rate": (float,),
  "buffer_size": (int,),
  "learning_starts": (int,),
  "batch_size": (int,),
  "tau": (float,),
  "gamma": (float,),
  "train_freq": (int,),
  "gradient_steps": (int,),
  "ent_coef": (str, float),
  "use_sde": (bool,),
  "sde_sample_freq": (int,),
}


def check_hyperparameters(hyperparameters: Any) -> dict[str, Any]:
  """A copy of the overrides of SAC's defaults, checked by name and type.

  Raises:
    ValidationError: not a mapping, an unknown name, or a value of the wrong type.
  """
  if not isinstance(hyperparameters, dict):
    raise ValidationError(f"hyperparameters must be a dict, got {hyperparameters!r}")
  for name, value in hyperparameters.items():
    if name not in HYPERPARAMETERS:
      raise ValidationError(f"hyperparameters: {name!r} is not one of {sorted(HYPERPARAMETERS)}")
    types = HYPERPARAMETERS[name]
    wrong_bool = isinstance(value, bool) and bool not in types
    if wrong_bool or not isinstance(value, types):
      kinds = " or ".join(t.__name__ for t in types)
      raise ValidationError(f"hyperparameters: {name} must be {kinds}, got {value!r}")
  return dict(hyperparameters)


def available() -> bool:
  """Whether the optional extra is installed (`pip install -e '.[rl]'`)."""
  return all(importlib.util.find_spec(m) is not None for m in ("stable_baselines3", "torch"))


def check_available() -> None:
  """Refuses the entry where the extra is missing, before any work.

  Raises:
    ValidationError: Stable-Baselines3 or torch is not installed.
  """
  if not available():
    raise ValidationError("sac needs Stable-Baselines3 and torch: pip install -e '.[rl]'")


class _Progress:
  """Training progress: a tqdm bar with an ETA on a terminal, else a line each tenth."""

  def __init__(self, total: int, label: str, log: Callable[[str], object]):
    self.total, self.label, self.log = total, label, log
    self._next_line = total / 10
    self._started = time.monotonic()
    self._bar = None
    if sys.stderr.isatty():
      from tqdm import tqdm  # noqa: PLC0415  # Stable-Baselines3 depends on it.

      self._bar = tqdm(total=total, desc=label, unit="step", file=sys.stderr)

  def update(self, done: int) -> None:
    if self._bar is not None:
      self._bar.update(done - self._bar.n)
    elif done >= self._next_line or done == self.total:
      elapsed = time.monotonic() - self._started
      left = elapsed / max(done, 1) * (self.total - done)
      self.log(f"{self.label}: {done:,}/{self.total:,} steps, {done / elapsed:.0f} steps/s, "
               f"about {left:.0f} s left")  # fmt: skip
      self._next_line += self.total / 10

  def close(self) -> None:
    if self._bar is not None:
      self._bar.close()


class SoftActorCritic:
  """SAC (Stable-Baselines3's) trained on the problem's task, as a controller.

  Args:
    problem: the task to train on (its Gymnasium environment, its task_kwargs).
    train_steps: the training budget, environment steps (control steps).
    hyperparameters: overrides of the library's defaults, by SAC's argument names
      (`HYPERPARAMETERS`); none keeps every default.
    seed: the training's seed (networks, replay sampling, and the training episodes' starts).
    model_path: where the trained model is saved (and loaded from when its record's
      settings match); None keeps it in memory only.
    train: False refuses to train: only a saved model is used (the robustness runs).
    log: where plain progress lines go when stderr is not a terminal.
    reuse_from: a folder of models trained elsewhere (a tuning sweep's, another
      benchmark's): one trained with these settings is copied to model_path and loaded
      instead of training. Needs model_path.
  """

  def __init__(
    self,
    problem: Problem,
    *,
    train_steps: int = DEFAULT_TRAIN_STEPS,
    hyperparameters: dict[str, Any] | None = None,
    seed: int = 0,
    model_path: pathlib.Path | None = None,
    train: bool = True,
    log: Callable[[str], object] = lambda _: None,
    reuse_from: pathlib.Path | None = None,
  ):
    if reuse_from is not None and model_path is None:
      raise ValidationError("reuse_from needs a model_path to copy the reused model to")
    if reuse_from is not None and not reuse_from.is_dir():
      raise ValidationError(f"models: {str(reuse_from)!r} is not a folder")
    train_steps = validation.integer("train_steps", train_steps, low=1)
    self.hyperparameters = check_hyperparameters({} if hyperparameters is None else hyperparameters)
    check_available()
    self.problem, self.train_steps, self.seed = problem, train_steps, seed
    self.model_path, self.log, self.train = model_path, log, train
    self.reuse_from = reuse_from
    self._policy: Any = None
    self._observer: control.Environment | None = None
    self.curve: Curve | None = None
    self.train_seconds: float | None = None
    self._store = (
      None
      if model_path is None
      else ModelStore(model_path, self.settings(), f"--{problem.domain}-{problem.task}.zip")
    )

  def settings(self) -> dict[str, Any]:
    """What decides the trained model: a saved one with other settings is not reused.

    The library's defaults hold except where `hyperparameters` overrides them; with no
    overrides the key is left out, so a model saved before overrides existed still matches.
    """
    settings = {
      "algorithm": "SAC",
      "library": "stable-baselines3 defaults",
      "problem": task_of(self.problem.settings()),
      "train_steps": self.train_steps,
      "seed": self.seed,
    }
    if self.hyperparameters:
      settings["hyperparameters"] = dict(sorted(self.hyperparameters.items()))
    return settings

  def has_saved_model(self) -> bool:
    """Whether model_path holds a model trained with these settings."""
    return self._store is not None and self._store.record() is not None

  def _load_saved(self) -> bool:
    loaded = None if self._store is None else self._store.load()
    if loaded is None:
      return False
    self._policy, self.curve, self.train_seconds = loaded
    return True

  def _train(self) -> None:
    from stable_baselines3 import SAC  # noqa: PLC0415
    from stable_baselines3.common.callbacks import BaseCallback  # noqa: PLC0415
    from stable_baselines3.common.monitor import Monitor  # noqa: PLC0415

    from fqi_mujoco.gymnasium_envs.wrapper import DmControlEnv  # noqa: PLC0415

    env = Monitor(
      DmControlEnv(self.problem.domain, self.problem.task, dict(self.problem.task_kwargs))
    )
    curve = Curve([], [])
    progress = _Progress(self.train_steps, f"sac on {self.problem.name}", self.log)

    class _Record(BaseCallback):
      def _on_step(self) -> bool:
        for info in self.locals.get("infos", []):
          if "episode" in info:
            curve.steps.append(int(self.num_timesteps))
            curve.returns.append(float(info["episode"]["r"]))
        progress.update(int(self.num_timesteps))
        return True

    start = time.perf_counter()
    model = SAC("MlpPolicy", env, seed=self.seed, device="cpu", verbose=0, **self.hyperparameters)
    try:
      model.learn(total_timesteps=self.train_steps, callback=_Record())
    finally:
      progress.close()
    self.train_seconds = time.perf_counter() - start
    self.curve, self._policy = curve, model
    if self._store is not None:
      self._store.save(model, curve, self.train_seconds)

  def files(self) -> list[pathlib.Path]:
    """The files this controller wrote or loaded: its model and its record."""
    return [] if self._store is None else self._store.files()

  def prepare(self, env: control.Environment) -> Preparation:
    del env  # Trained on its own environment of the problem's task (the same nominal one).
    import torch  # noqa: PLC0415  # The optional extra.

    # One thread: a forward pass of the small MLP is slower on two threads that wait for
    # each other (several times so while other work shares the cores), and it is what
    # each cell's other work uses.
    torch.set_num_threads(1)
    loaded = self._load_saved()
    store, reuse = self._store, self.reuse_from
    if not loaded and store is not None and reuse is not None and store.adopt(reuse):
      loaded = self._load_saved()
    if not loaded and not self.train:
      raise ValidationError(
        f"sac has no trained model of {self.problem.name} at {self.model_path}: train one with "
        f"the benchmark's sac entry and give its models/ folder"
      )
    if not loaded:
      self._train()
    self._observer = self.problem.environment()
    self._observer.reset()
    assert self.curve is not None
    assert self.train_seconds is not None
    return Preparation(
      offline_transitions=self.train_steps,
      earlier_offline_s=self.train_seconds if loaded else 0.0,
      files=tuple(self.files()),
      curve=self.curve,
      settings={
        **{k: v for k, v in self.settings().items() if k != "problem"},
        "train_seconds": self.train_seconds,
        "loaded_saved_model": loaded,
        "final_training_returns_mean": (
          float(np.mean(self.curve.returns[-10:])) if self.curve.returns else None
        ),
      },
    )

  def observation(self, state: np.ndarray) -> np.ndarray:
    """The task's flat observation of the state (qpos, qvel), on the controller's own copy."""
    assert self._observer is not None
    physics = self._observer.physics
    nq = physics.model.nq
    with physics.reset_context():  # Sets the state and recomputes what depends on it.
      physics.data.qpos[:] = state[:nq]
      physics.data.qvel[:] = state[nq:]
    observation = self._observer.task.get_observation(physics)
    return np.concatenate([np.asarray(v, dtype=np.float64).ravel() for v in observation.values()])

  def reset(self) -> None:
    pass

  def __call__(self, state: np.ndarray) -> np.ndarray:
    if self._policy is None or self._observer is None:
      raise RuntimeError("prepare(env) must run before the controller acts")
    action, _ = self._policy.predict(self.observation(np.asarray(state)), deterministic=True)
    spec = self._observer.action_spec()
    # The policy's squashed float32 action may pass a bound by an ulp of float32.
    return np.clip(np.asarray(action, dtype=np.float64), spec.minimum, spec.maximum)


@dataclasses.dataclass(frozen=True)
class Settings:
  """The entry's settings.

  Attributes:
    hyperparameters: Stable-Baselines3's SAC keywords (`HYPERPARAMETERS`) over the
      library's defaults; the problem's preset gives them where it has one.
  """

  hyperparameters: dict[str, Any] = dataclasses.field(default_factory=dict)


def _make(problem: Problem, options: EntryOptions, settings: Settings) -> SoftActorCritic:
  check_available()
  return SoftActorCritic(
    problem,
    train_steps=options.train_steps,
    seed=options.train_seed,
    hyperparameters=dict(settings.hyperparameters),
    model_path=options.model_path("sac", problem),
    train=options.train,
    log=options.log,
    reuse_from=options.reuse,
  )


# The entry `sac`: trained with the problem's preset hyperparameters (the library's defaults
# where it has none) and the options' budget; refused in one line without the extra.
make = Maker("sac", _make, Settings, learned=True)
