"""`fqi-mujoco bench`: every stage timed beside its baseline in one run (`bench`), the
planners' (`planners`) and the Ray solve's (`ray`) sections, their tables (`table`) and
the one clock (`timing`).

The names of 0.6.0's `fqi_mujoco.studies.speed` module are here too."""

from fqi_mujoco.studies.speed.bench import run

__all__ = ["run"]
