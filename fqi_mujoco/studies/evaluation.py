"""The evaluation protocol: N seeded episodes from the suite's own starts, at its own rate.

Episode k runs in a fresh environment made with task_kwargs={"random": seed + k}, so its
start state is the task's own random draw, and is scored with the task's own rewards at
the environment's control rate (not the model's, when the model repeats actions). The
return of an episode is the undiscounted sum of its rewards (up to 1000 on the suite).
These are the runs of `problems.protocol.Protocol()`, the protocol of episodes, taken
from it: a saved model knows its task, not a registered problem's fixed starts.
"""

from collections.abc import Sequence
import dataclasses
from typing import Any

import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm.policy import PolicyKind
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import environments
from fqi_mujoco.problems.protocol import Protocol, play
from fqi_mujoco.storage.saved_model import SavedModel

__all__ = ["Evaluation", "PolicyScore", "evaluate"]

_EPISODES = Protocol()  # The task's own seeded episodes, scored by the sum of rewards.
MAX_SEED = 2**32 - 1  # dm_control seeds numpy's RandomState, which takes 0 .. 2**32 - 1.


@dataclasses.dataclass(frozen=True)
class PolicyScore:
  """The returns of one policy over the episodes.

  Attributes:
    policy: "interpolated" or "greedy".
    returns: per episode, in seed order.
  """

  policy: str
  returns: tuple[float, ...]
  mean: float
  min: float
  max: float
  std: float

  @classmethod
  def of(cls, policy: str, returns: Sequence[float]) -> "PolicyScore":
    """The score of `returns`, with their mean, min, max and (population) std."""
    r = np.asarray(returns, dtype=float)
    return cls(
      policy,
      tuple(float(v) for v in r),
      float(r.mean()),
      float(r.min()),
      float(r.max()),
      float(r.std()),
    )

  def as_dict(self) -> dict[str, Any]:
    return {
      "policy": self.policy,
      "mean": self.mean,
      "min": self.min,
      "max": self.max,
      "std": self.std,
      "returns": list(self.returns),
    }


@dataclasses.dataclass(frozen=True)
class Evaluation:
  """Scores of each policy on (domain, task), episodes seed .. seed + episodes - 1."""

  domain: str
  task: str
  episodes: int
  seed: int
  scores: dict[str, PolicyScore]

  def as_dict(self) -> dict[str, Any]:
    return {
      "domain": self.domain,
      "task": self.task,
      "episodes": self.episodes,
      "seeds": list(range(self.seed, self.seed + self.episodes)),
      "policies": {k: v.as_dict() for k, v in self.scores.items()},
    }


def check_protocol(*, episodes: int, seed: int) -> None:
  """Refuses counts the protocol cannot run: seeds seed .. seed + episodes - 1 must be valid.

  Args:

  Raises:
    ValidationError: episodes < 1, seed < 0, or a last seed past MAX_SEED.
  """
  episodes = validation.integer("episodes", episodes, low=1)
  seed = validation.integer("seed", seed, low=0)
  if seed + episodes - 1 > MAX_SEED:
    raise ValidationError(
      f"seed + `episodes` - 1 must be at most {MAX_SEED} (episode k is seeded with "
      f"seed + k), got {seed} + {episodes} - 1 = {seed + episodes - 1}"
    )


def evaluate(
  saved: SavedModel,
  *,
  episodes: int = 10,
  seed: int = 0,
  policies: Sequence[PolicyKind | str] = (PolicyKind.INTERPOLATED, PolicyKind.GREEDY),
) -> Evaluation:
  """Scores a saved solution on its own task: `episodes` seeded episodes from the task's
  own random starts (episode k seeded with seed + k), each the undiscounted sum of the
  task's rewards at the environment's control rate.

  Args:
    saved: the solution (`load`).
    episodes: how many episodes, >= 1.
    seed: the first episode's seed, 0 <= seed and seed + episodes - 1 <= 2**32 - 1.
    policies: which of its policies to score ("interpolated", "greedy").

  Returns:
    Evaluation: each policy's returns, mean and spread (`scores["interpolated"]`).

  Raises:
    ValidationError: bad counts, or an environment whose dynamics are not the model's.
  """
  check_protocol(episodes=episodes, seed=seed)
  kinds = [PolicyKind(p) for p in policies]
  scores = {}
  for kind in kinds:
    policy = saved.policy(kind)
    returns = []
    for run in _EPISODES.runs(count=episodes, seed=seed):
      env = environments.load(
        saved.domain, saved.task, task_kwargs={**saved.task_kwargs, "random": run.random}
      )
      saved.check_matches(env)
      trajectory = play(env, _EPISODES, run, policy.bound_to(env))
      returns.append(_EPISODES.score(trajectory))
    scores[kind.value] = PolicyScore.of(kind.value, returns)
  return Evaluation(saved.domain, saved.task, episodes, seed, scores)
