"""Invariants of every registered task, in the style of dm_control's suite_test."""

import unittest

from dm_env import test_utils
import numpy as np
import pytest

from fqi_mujoco import tasks

_ALL_TASKS = [(d, t) for d in sorted(tasks.DOMAINS) for t in tasks.task_names(d)]


def _random_actions(env, rng, n):
  spec = env.action_spec()
  return [rng.uniform(spec.minimum, spec.maximum) for _ in range(n)]


def _conformance_class(domain, task):
  class Conformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    def make_object_under_test(self):
      return tasks.load(domain, task, task_kwargs={"random": 0})

    def make_action_sequence(self):
      env = self.make_object_under_test()
      yield from _random_actions(env, np.random.default_rng(0), 100)

  Conformance.__name__ = Conformance.__qualname__ = f"Conformance_{domain}_{task}"
  return Conformance


for _domain, _task in _ALL_TASKS:
  globals()[f"Conformance_{_domain}_{_task}"] = _conformance_class(_domain, _task)


@pytest.mark.parametrize("domain, task", _ALL_TASKS)
def test_same_seed_same_trajectory(domain, task):
  def trajectory(seed):
    env = tasks.load(domain, task, task_kwargs={"random": seed})
    time_step = env.reset()
    out = [np.concatenate([np.ravel(v) for v in time_step.observation.values()])]
    for action in _random_actions(env, np.random.default_rng(1), 30):
      time_step = env.step(action)
      out.append(
        np.concatenate([np.ravel(v) for v in time_step.observation.values()] + [[time_step.reward]])
      )
    return np.concatenate(out)

  np.testing.assert_array_equal(trajectory(7), trajectory(7))
  assert not np.array_equal(trajectory(7), trajectory(8))


@pytest.mark.parametrize("domain, task", _ALL_TASKS)
def test_observations_match_specs_and_are_finite(domain, task):
  env = tasks.load(domain, task, task_kwargs={"random": 0})
  spec = env.observation_spec()
  time_step = env.reset()
  for action in _random_actions(env, np.random.default_rng(2), 20):
    assert list(time_step.observation) == list(spec)
    for name, value in time_step.observation.items():
      spec[name].validate(value)
      assert np.isfinite(value).all()
    time_step = env.step(action)
    assert np.isfinite(time_step.reward)


@pytest.mark.parametrize("domain, task", _ALL_TASKS)
def test_control_timestep_is_a_multiple_of_the_physics_timestep(domain, task):
  env = tasks.load(domain, task)
  ratio = env.control_timestep() / env.physics.timestep()
  assert ratio >= 1 and abs(ratio - round(ratio)) < 1e-9


@pytest.mark.parametrize("domain, task", _ALL_TASKS)
def test_every_model_element_is_named(domain, task):
  model = tasks.load(domain, task).physics.model.ptr
  kinds = {
    "body": model.nbody,
    "joint": model.njnt,
    "geom": model.ngeom,
    "site": model.nsite,
    "camera": model.ncam,
    "actuator": model.nu,
    "light": model.nlight,
    "material": model.nmat,
    "texture": model.ntex,
  }
  for kind, count in kinds.items():
    for i in range(1 if kind == "body" else 0, count):  # Body 0 is MuJoCo's world.
      assert getattr(model, kind)(i).name, f"{domain}: {kind} {i} has no name"
