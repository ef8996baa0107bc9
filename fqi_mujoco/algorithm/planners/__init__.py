"""The baselines' receding-horizon planners, as MuJoCo MPC's, on a model the caller owns:
`predictive_sampling`, `cross_entropy` and `ilqg` on what they share (`planning`: the
cost, a whole `Plan`; `rollouts`: counted `mujoco.rollout` batches; `control_spline`;
`finite_differences`), fuzzy Q-iteration's value as their terminal cost
(`terminal_value`), and a planner run as MuJoCo MPC's real-time agent
(`real_time_agent`). Apart from the paper's solver, which none of them imports."""
