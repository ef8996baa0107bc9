"""The subcommands behind `fqi-mujoco` (imported once the GL backend is chosen)."""

import dataclasses
import json
import pathlib
import time

import numpy as np

from fqi_mujoco import actions as actions_lib
from fqi_mujoco import evaluation, fuzzy_model, paper_setup, q_iteration, reproduce as repro
from fqi_mujoco import saved_model, tasks
from fqi_mujoco.tasks import two_link_arm

__all__ = ["reproduce", "solve", "rollout", "specs", "bench"]


def _partition_settings(args) -> dict:
  return dict(angle_cores_deg=args.angle_cores or paper_setup.ANGLE_CORES_DEG,
              velocity_cores_deg=args.velocity_cores or paper_setup.VELOCITY_CORES_DEG,
              goal_faces=args.goal_faces)


def _table(rows: list[tuple[str, str]]) -> str:
  width = max(len(k) for k, _ in rows)
  return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def reproduce(args, reporter) -> int:
  start = time.perf_counter()
  settings = repro.Settings(
      out=args.out, eps=args.eps, gamma=args.gamma, max_iterations=args.max_iterations,
      seconds=args.seconds, video=not args.no_video, camera=args.camera, width=args.width,
      height=args.height, fps=args.fps, **_partition_settings(args))
  results = repro.run(settings, log=reporter.log, progress=reporter.progress)
  loop = results["closed_loop"]
  rows = [("sets x actions", f"{results['n_sets']} x {results['n_actions']}"),
          ("model build", f"{results['build_seconds']:.2f} s")]
  for name in ("serial", "parallel"):
    r = results[name]
    rows.append((name, f"{r['iterations']} iterations "
                       f"({'converged' if r['converged'] else 'NOT converged'}), "
                       f"{r['solve_seconds']:.2f} s"))
  goal = loop["time_to_goal_s"]
  rows += [("goal from x0", "not reached for good" if goal is None else f"{goal:.2f} s"),
           ("discounted return", f"{loop['discounted_return']:.3f}"),
           ("wall time", f"{time.perf_counter() - start:.2f} s"),
           ("files", f"{settings.out}/: " + ", ".join(results["files"].values())
            + ", results.json")]
  print("fqi-mujoco reproduce (Busoniu et al. 2007, Section VI)\n" + _table(rows))
  return 0


def solve(args, reporter) -> int:
  if args.output.suffix != ".npz":
    raise ValueError(f"--output must end in .npz, got {str(args.output)!r}")
  settings = _partition_settings(args)
  env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK,
                   task_kwargs={"goal_faces": settings["goal_faces"]})
  partition = paper_setup.arm_partition(settings["angle_cores_deg"],
                                        settings["velocity_cores_deg"])
  acts = actions_lib.bound_levels(env.action_spec())
  model = fuzzy_model.build_model(env, partition, acts,
                                  progress=lambda d, n: reporter.progress("model", d, n))
  result = q_iteration.q_iteration(
      model, algorithm=args.algorithm, gamma=args.gamma, eps=args.eps,
      max_iterations=args.max_iterations,
      callback=lambda l, _: reporter.progress(args.algorithm, l, None))
  saved_model.save_result(args.output, result, model, domain=paper_setup.DOMAIN,
                          task=paper_setup.TASK,
                          task_kwargs={"goal_faces": settings["goal_faces"]},
                          physics=env.physics)
  reporter.end_line()
  print(_table([("sets x actions", f"{model.n_sets} x {model.n_actions}"),
                (args.algorithm, f"{result.iterations} iterations, {result.status.value}, "
                                 f"{result.solve_seconds:.2f} s"),
                ("saved", str(args.output))]))
  return 0 if result.converged else 1


def rollout(args, reporter) -> int:
  saved = saved_model.load(args.model)
  env = tasks.load(saved.domain, saved.task,
                   task_kwargs={**saved.task_kwargs, "time_limit": args.seconds})
  saved.check_matches(env)
  if args.video is not None:
    from fqi_mujoco import video  # pylint: disable=g-import-not-at-top
    video.check_video_settings(env, args.video, camera=args.camera, width=args.width,
                               height=args.height, fps=args.fps)
  trajectory = evaluation.closed_loop(env, saved.policy(args.policy), np.array(args.x0),
                                      seconds=args.seconds, gamma=saved.gamma)
  if args.video is not None:
    video.render_trajectory(env, trajectory, args.video, camera=args.camera, width=args.width,
                            height=args.height, fps=args.fps,
                            progress=lambda d, n: reporter.progress("video", d, n))
  if args.json is not None:
    repro.write_json(args.json, {
        "x0": list(args.x0), "policy": args.policy, "times": trajectory.times.tolist(),
        "states": trajectory.states.tolist(), "actions": trajectory.actions.tolist(),
        "rewards": trajectory.rewards.tolist(), "time_to_goal_s": trajectory.time_to_goal_s,
        "stays_in_goal": trajectory.stays_in_goal,
        "discounted_return": trajectory.discounted_return})
  reporter.end_line()
  goal = trajectory.time_to_goal_s
  print(_table([("model", f"{args.model} ({saved.algorithm}, {saved.iterations} iterations)"),
                ("x0", str(list(args.x0))),
                ("goal", "not reached for good" if goal is None else f"for good at {goal:.2f} s"),
                ("discounted return", f"{trajectory.discounted_return:.3f}")]
               + ([("video", str(args.video))] if args.video else [])))
  return 0


def specs(args, reporter) -> int:
  del args, reporter
  env = tasks.load(paper_setup.DOMAIN, paper_setup.TASK)
  a = env.action_spec()
  rows = [("domain / task", f"{paper_setup.DOMAIN} / {paper_setup.TASK}"),
          ("action", f"shape {a.shape}, min {a.minimum.tolist()}, max {a.maximum.tolist()} N m")]
  rows += [(f"observation {k}", f"shape {v.shape}, {v.dtype}")
           for k, v in env.observation_spec().items()]
  rows += [("control timestep", f"{env.control_timestep()} s"),
           ("physics timestep", f"{env.physics.timestep()} s "
                                f"({fuzzy_model.n_substeps(env)} substeps per control step)"),
           ("time limit", f"{two_link_arm.DEFAULT_TIME_LIMIT} s (default)"),
           ("reward", "0 in the goal box |a| <= 5 deg, |a'| <= 0.1 rad/s, else -1")]
  print(_table(rows))
  return 0


def bench(args, reporter) -> int:
  from fqi_mujoco import bench as bench_lib  # pylint: disable=g-import-not-at-top
  return bench_lib.main(args, reporter)
