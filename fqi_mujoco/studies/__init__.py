"""The studies, one module each, on the problems, the controllers and the cell runner.

`reproduce` (the paper's experiment), `consistency` (the consistency study, with
`convergence`), `leaderboard` (fuzzy Q-iteration on every problem), `benchmark` (every
entry by one protocol, `scoring`), `evaluation` (a saved solution's episodes),
`robustness` (Real AI Gym's criteria: `robustness_criteria`, `perturbations`), `tuning`
(the baselines' sweeps) and `speed` (the `bench` command's timings).
"""
