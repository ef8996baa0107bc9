"""What the planner entries (`mpc`, `cem`, `ilqg`) share: the planning cost, the horizon,
the budget, and the contract's methods.

Each replans at every control step from the observed state on its own copy of the nominal
model (`own_model`), and is scored, like every entry, by the task's reward. It ranks its
roll-outs by one of two costs, its `cost` setting:
- "goal": the planning cost written for the task's model (`problems/goals.py`), dense
  where the task's reward is sparse (a sparse reward gives a planner no signal where no
  roll-out reaches the goal);
- "reward": minus the task's own reward of each transition, computed for the batch
  (`problems.suite_rewards`, or a task's `transition_rewards`, or its get_reward one
  transition at a time), on a fresh nominal environment of its own;
- "lqr": the tuned LQR's quadratic about the goal, e' (10 Q) e + u' (0.1 R) u with the
  goal's weights and its angle errors wrapped (`lqr.LQR`'s defaults): the objective LQR
  optimises, given to a planner that can also respect the actuators' bounds.

A `budget` fixes the physics steps the planner simulates per control step (`benchmark
--budgets`): a sampling planner then draws as many roll-outs as the budget holds, so
planners compare at equal compute, independent of the machine.
"""

import dataclasses
from typing import Any

from dm_control.rl import control
import numpy as np

from fqi_mujoco import validation
from fqi_mujoco.algorithm import durations, model_rewards
from fqi_mujoco.algorithm.planners.finite_differences import AngleWrap
from fqi_mujoco.algorithm.planners.lqr_catch import LqrCatch, lqr_catch
from fqi_mujoco.algorithm.planners.planning import Cost, Terminal
from fqi_mujoco.algorithm.planners.terminal_value import FuzzyValue
from fqi_mujoco.controllers import fqi
from fqi_mujoco.controllers.interface import Preparation, own_model
from fqi_mujoco.controllers.maker import settings_of
from fqi_mujoco.errors import ValidationError
from fqi_mujoco.problems import Problem, goals, solving
from fqi_mujoco.problems.goals import Goal

__all__ = ["InfeasibleBudget", "PlanSettings", "PlannerEntry", "rollouts_for_budget"]

COSTS = ("goal", "reward", "lqr")
# The tuned LQR's scales of the goal's weights (`controllers.lqr.LQR`'s defaults).
LQR_Q_SCALE, LQR_R_SCALE = 10.0, 0.1


def goal_cost(goal: Goal) -> Cost:
  """The goal's planning cost as a planner's running cost (of the state reached)."""

  def cost(before: np.ndarray, controls: np.ndarray, after: np.ndarray) -> np.ndarray:
    del before
    return goal.planning_cost(after, controls)

  return cost


def lqr_cost(goal: Goal) -> Cost:
  """The tuned LQR's quadratic about the goal, of the state reached and the control."""
  q = LQR_Q_SCALE * np.asarray(goal.q)
  r = LQR_R_SCALE * np.asarray(goal.r)

  def cost(before: np.ndarray, controls: np.ndarray, after: np.ndarray) -> np.ndarray:
    del before
    error = goals.wrapped_error(after, goal)
    return (error**2 * q).sum(axis=1) + (controls**2 * r).sum(axis=1)

  return cost


def reward_cost(problem: Problem) -> Cost:
  """Minus the task's reward of each transition, on a fresh nominal environment."""
  env = problem.environment()
  batch = problem.batch_rewards(env)

  def cost(before: np.ndarray, controls: np.ndarray, after: np.ndarray) -> np.ndarray:
    return -model_rewards.batch_rewards(env.physics, env.task, batch, before, controls, after)

  return cost


class InfeasibleBudget(ValidationError):
  """A budget of physics steps that holds no plan of the planner's (`benchmark --budgets`
  lists such an entry as not run, with this message, instead of failing)."""


def rollouts_for_budget(budget: int, steps_per_rollout: int, *, least: int = 2) -> int:
  """How many roll-outs of `steps_per_rollout` physics steps a budget holds.

  Raises:
    ValidationError: a budget that is not a positive integer.
    InfeasibleBudget: it holds fewer than `least`.
  """
  budget = validation.integer("budget", budget, low=1, note="physics steps")
  count = budget // steps_per_rollout
  if count < least:
    raise InfeasibleBudget(
      f"budget {budget} holds {count} roll-outs of {steps_per_rollout} physics steps; this "
      f"planner needs at least {least} (at least {least * steps_per_rollout} steps), or a "
      f"shorter horizon_s"
    )
  return count


@dataclasses.dataclass(frozen=True)
class PlanSettings:
  """What every planner entry takes besides its algorithm's settings.

  Attributes:
    horizon_s: the horizon, s (H = horizon_s / the control timestep).
    cost: "goal", "reward" or "lqr" (the module docstring).
    budget: physics steps per control step, None for the entry's own count.
    terminal: "none", or "fqi": each roll-out also costs minus terminal_weight x the
      problem's fuzzy Q-iteration value at its last state (`terminal_value`), theta* solved
      once per process (`solving.fixed_point`).
    terminal_weight: that value's weight against the running cost, >= 0.
    terminal_fqi: the fuzzy Q-iteration whose value it is, as the `fqi` entry's settings
      (`fqi.Settings`' keys: {"sizes": (61, 61, 33, 33), "gamma": 0.99}); None solves the
      problem as registered. A finer grid's value costs its solve once per process.
    catch: "none", or "lqr": the tuned LQR about the goal acts instead of the plan at each
      control step where its own run on the model from the observed state, catch_horizon_s
      long, brings the state in (`algorithm.planners.lqr_catch`); the real-time agent asks
      it at every control step too.
    catch_horizon_s: that run's length, s, a multiple of the control timestep.
  """

  horizon_s: float = 1.0
  cost: str = "goal"
  budget: int | None = None
  terminal: str = "none"
  terminal_weight: float = 1.0
  terminal_fqi: dict[str, Any] | None = None
  catch: str = "none"
  catch_horizon_s: float = 2.0


TERMINALS = ("none", "fqi")
CATCHES = ("none", "lqr")


def _value_problem(settings: PlanSettings, problem: Problem | None) -> Problem | None:
  """The problem whose theta* is the terminal value: `problem` with `terminal_fqi` applied.

  Raises:
    ValidationError: terminal_fqi without terminal "fqi", not a mapping, or with a key or
      value the `fqi` entry refuses.
  """
  given = settings.terminal_fqi
  if given is None:
    return problem if settings.terminal == "fqi" else None
  if settings.terminal != "fqi":
    raise ValidationError(
      f"terminal_fqi is given, but terminal is {settings.terminal!r}, not 'fqi'"
    )
  if not isinstance(given, dict):
    raise ValidationError(f"terminal_fqi must be a dict of fqi's settings, got {given!r:.60}")
  assert problem is not None  # Refused before for terminal "fqi".
  chosen = settings_of(fqi.Settings, fqi.Settings(), "terminal_fqi", given)
  try:
    return chosen.applied(problem)
  except ValidationError as e:
    raise ValidationError(f"terminal_fqi: {e}") from None


class PlannerEntry:
  """The contract's methods around a planner made in `prepare`.

  Args:
    settings: the entry's settings: a `PlanSettings` and its algorithm's, in one frozen
      dataclass (`mpc.Settings`), which `_build` hands to the algorithm as it is.
    goal: the goal of cost "goal"; None: the one written for the environment's model.
    problem: the problem of cost "reward" (the entry's maker passes it).
  """

  takes_terminal = True  # Whether `_build` passes a terminal cost to its algorithm.
  why_no_terminal = ""

  def __init__(self, settings: Any, *, goal: Goal | None = None, problem: Problem | None = None):
    if not isinstance(settings, PlanSettings):
      raise ValidationError(f"settings must be a planner's settings, got {settings!r:.60}")
    if settings.cost not in COSTS:
      raise ValidationError(f"cost must be one of {list(COSTS)}, got {settings.cost!r}")
    if settings.cost in ("goal", "lqr") and not isinstance(goal, Goal):
      where = f"the problem {problem.name} has none (Problem.goal)" if problem else "none given"
      raise ValidationError(
        f"goal: cost {settings.cost!r} ranks by a goal (problems.goals.Goal), {where}; give "
        f"one, or cost='reward'"
      )
    if settings.cost == "reward" and problem is None:
      raise ValidationError("cost 'reward' needs the problem whose task's reward it is")
    if settings.terminal not in TERMINALS:
      raise ValidationError(f"terminal must be one of {list(TERMINALS)}, got {settings.terminal!r}")
    if settings.terminal != "none" and not self.takes_terminal:
      raise ValidationError(f"terminal: {self.why_no_terminal}")
    if settings.terminal == "fqi" and problem is None:
      raise ValidationError("terminal 'fqi' needs the problem whose fixed point it is")
    validation.number("terminal_weight", settings.terminal_weight, low=0)
    if settings.catch not in CATCHES:
      raise ValidationError(f"catch must be one of {list(CATCHES)}, got {settings.catch!r}")
    if settings.catch == "lqr" and not isinstance(goal, Goal):
      raise ValidationError("catch 'lqr' regulates to a goal (problems.goals.Goal); none given")
    validation.number("catch_horizon_s", settings.catch_horizon_s, above=0, finite=True)
    self._value_problem = _value_problem(settings, problem)
    self.settings: Any = settings  # The entry's own type (`mpc.Settings`).
    self.horizon_s, self.cost, self.budget = settings.horizon_s, settings.cost, settings.budget
    self.goal, self.problem = goal, problem
    self._planner: Any = None
    self.terminal: Terminal | None = None  # Set by `prepare`, passed by `_build`.
    # The angles the cost wraps, set by `prepare`; `ilqg` differentiates the cost by them.
    self.cost_wrap: AngleWrap | None = None
    self.catch: LqrCatch | None = None  # Set by `prepare` for catch "lqr".

  def _terminal(self) -> tuple[Terminal | None, dict[str, Any], Preparation]:
    """The terminal cost (None for none), its report, and the offline work it took."""
    if self.settings.terminal == "none":
      return None, {}, Preparation()
    assert self._value_problem is not None
    solution, solved_now = solving.fixed_point(self._value_problem)
    value = FuzzyValue(solution.partition, solution.theta)
    weight = float(self.settings.terminal_weight)

    def terminal(states: np.ndarray) -> np.ndarray:
      return -weight * value(states)

    report = {"terminal_sets": solution.partition.n_sets}
    done = Preparation(
      offline_transitions=solution.offline_transitions,
      earlier_offline_s=0.0 if solved_now else solution.offline_s,
    )
    return terminal, report, done

  def _build(
    self, model: Any, cost: Cost, low: np.ndarray, high: np.ndarray, n_substeps: int, horizon: int
  ) -> tuple[Any, dict[str, Any]]:
    """(the planner, what its budget changed of the settings: {"samples": 128}); each
    entry writes its own."""
    raise NotImplementedError

  def prepare(self, env: control.Environment) -> Preparation:
    model, _ = own_model(env)
    if self.cost in ("goal", "lqr"):
      goal = self.goal
      assert goal is not None  # Refused in __init__ for these costs.
      cost, description = goal_cost(goal), goal.description
      if self.cost == "lqr":
        cost = lqr_cost(goal)
        description = f"the tuned LQR's quadratic: {LQR_Q_SCALE:g} Q, {LQR_R_SCALE:g} R"
      if goal.angles and (self.cost == "lqr" or goal.cost_wraps_angles):
        self.cost_wrap = AngleWrap(tuple(goal.angles), np.asarray(goal.state, dtype=float))
    else:
      assert self.problem is not None
      cost, description = reward_cost(self.problem), f"minus {self.problem.name}'s reward"
    horizon = durations.whole_steps(
      self.horizon_s, env.control_timestep(), message="horizon_s must be a multiple of Ts"
    )
    spec = env.action_spec()
    n_substeps = durations.n_substeps(env)
    if self._planner is not None:
      self._planner.close()
    self.terminal, terminal_report, terminal_work = self._terminal()
    self._planner, derived = self._build(
      model, cost, spec.minimum, spec.maximum, n_substeps, horizon
    )
    self.catch = self._catch(model, spec.minimum, spec.maximum, n_substeps, env)
    steps = self._planner.physics_steps_per_plan
    if self.catch is not None:
      steps += self.catch.physics_steps_per_check
    report = {**dataclasses.asdict(self.settings), **derived, **terminal_report}
    report |= {"horizon_steps": horizon, "planning_cost": description}
    return Preparation(
      offline_transitions=terminal_work.offline_transitions,
      online_steps_per_control_step=steps,
      settings=report,
      earlier_offline_s=terminal_work.earlier_offline_s,
    )

  def _catch(
    self, model: Any, low: np.ndarray, high: np.ndarray, n_substeps: int, env: control.Environment
  ) -> LqrCatch | None:
    """The LQR catch of catch "lqr", with the tuned LQR's weights; None for none."""
    if self.settings.catch == "none":
      return None
    goal = self.goal
    assert goal is not None  # Refused in __init__ for catch "lqr".
    horizon = durations.whole_steps(
      self.settings.catch_horizon_s,
      env.control_timestep(),
      message="catch_horizon_s must be a multiple of Ts",
    )
    return lqr_catch(
      model,
      np.asarray(goal.state, dtype=float),
      tuple(goal.angles),
      LQR_Q_SCALE * np.diag(goal.q),
      LQR_R_SCALE * np.diag(goal.r),
      low,
      high,
      n_substeps=n_substeps,
      horizon=horizon,
    )

  @property
  def planner(self) -> Any:
    """The planner `prepare` made (None before it), for a bench that times it alone."""
    return self._planner

  def close(self) -> None:
    """Ends the planner's thread pool, if `prepare` made one (its roll-outs' threads)."""
    if self._planner is not None:
      self._planner.close()
      self._planner = None

  def reset(self) -> None:
    if self._planner is not None:
      self._planner.reset()

  def __call__(self, state: np.ndarray) -> np.ndarray:
    if self._planner is None:
      raise RuntimeError("prepare(env) must run before the controller acts")
    if self.catch is not None and self.catch.captures(state):
      return self.catch.action(state)
    return self._planner.plan(state)
