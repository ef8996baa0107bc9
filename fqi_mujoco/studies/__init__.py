"""The studies, on the problems, the controllers, scoring and the cell runner: one module
each where one does, a folder where a study has several.

`reproduce` (the paper's experiment), `consistency` (the consistency study, with
`convergence`), `leaderboard` (fuzzy Q-iteration on every problem), `benchmark/` (every
entry by one protocol, at budgets, and the aggregate), `evaluation` (a saved solution's
episodes), `robustness/` (Real AI Gym's criteria), `tuning/` (the baselines' sweeps),
and `speed/` (the `bench` command's timings).

The other modules here are the 0.6.0 paths of moved modules, each a one-line alias that
warns and names the new place; they go in the next release.
"""
