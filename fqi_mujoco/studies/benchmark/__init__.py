"""The controllers benchmark (`study`), the planners at fixed budgets (`budgets`) and
rliable's aggregate across tasks (`aggregate`).

The names of 0.6.0's `fqi_mujoco.studies.benchmark` module are here too."""

from fqi_mujoco.studies.benchmark.study import BENCHMARK_JSON, markdown_report, markdown_table, run

__all__ = ["run", "markdown_report", "markdown_table", "BENCHMARK_JSON"]
