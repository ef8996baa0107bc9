"""The paper's method on any dm_control task: partitions, actions, the MuJoCo-built model,
the sweeps of Algorithms 1 and 2, the fixed point, policies and closed-loop roll-outs; and,
apart, the baselines' receding-horizon planners (`planners`) and LQR (`lqr`)."""
