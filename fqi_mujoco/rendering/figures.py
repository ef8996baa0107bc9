"""The paper's Figs. 3 and 4 as PNG files (matplotlib's Agg canvas, no pyplot state)."""

import os
import pathlib

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator
import numpy as np

from fqi_mujoco.algorithm.closed_loop import Trajectory
from fqi_mujoco.storage.atomic import atomic_path

__all__ = ["trajectory_figure", "convergence_figure", "save"]

DPI = 100
FIGURE3_SIZE = (8.0, 9.0)  # inches: 800 x 900 px.
FIGURE4_SIZE = (8.0, 5.0)  # inches: 800 x 500 px.


def save(figure: Figure, path: str | os.PathLike[str]) -> pathlib.Path:
  FigureCanvasAgg(figure)
  with atomic_path(path) as tmp:
    figure.savefig(tmp, format="png", dpi=DPI)
  return pathlib.Path(path)


def trajectory_figure(
  trajectory: Trajectory, path: str | os.PathLike[str], *, title: str = ""
) -> pathlib.Path:
  """Fig. 3: link angles, link velocities, torques and reward against time."""
  figure = Figure(figsize=FIGURE3_SIZE)
  figure.subplots_adjust(left=0.1, right=0.97, top=0.95, bottom=0.06, hspace=0.12)
  axes = figure.subplots(4, 1, sharex=True)
  t, x, u = trajectory.times, trajectory.states.copy(), trajectory.actions
  x[:, :2] = np.unwrap(x[:, :2], axis=0)  # Continuous curves where the angle crosses +-pi.
  for p in range(2):
    # Plain-text labels: mathtext parsing doubles the time to draw the figure.
    axes[0].plot(t, x[:, p], label=f"α{p + 1}")
    axes[1].plot(t, x[:, 2 + p], label=f"α{p + 1}'")
    axes[2].step(t[:-1], u[:, p], where="post", label=f"τ{p + 1}")
  axes[3].step(t[1:], trajectory.rewards, where="pre", color="k", label="r")
  labels = ("angle, unwrapped [rad]", "velocity [rad/s]", "torque [N m]", "reward [-]")
  for ax, label in zip(axes, labels):
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
  if trajectory.time_to_goal_s is not None:
    for ax in axes:
      ax.axvline(trajectory.time_to_goal_s, color="g", ls=":", lw=1)
  axes[-1].set_xlabel("time [s]")
  figure.suptitle(title or "Controlled trajectory (Fig. 3)")
  return save(figure, path)


def convergence_figure(
  distances: dict[str, np.ndarray],
  path: str | os.PathLike[str],
  *,
  tolerance: float,
  iterations_to_tolerance: dict[str, int | None],
) -> pathlib.Path:
  """Fig. 4: ||theta_l - theta*||_inf against iteration l, log scale, one line per algorithm.

  The tolerance is drawn as a line, and each algorithm's first iteration within it is
  marked. theta* is the certified fixed point, so no curve reaches exactly 0.
  """
  figure = Figure(figsize=FIGURE4_SIZE)
  figure.subplots_adjust(left=0.1, right=0.97, top=0.92, bottom=0.11)
  ax = figure.subplots()
  for name, d in distances.items():
    d = np.asarray(d, dtype=float)
    l = np.arange(1, len(d) + 1)
    crossing = iterations_to_tolerance.get(name)
    where = "not reached" if crossing is None else f"within tolerance at l = {crossing}"
    (line,) = ax.semilogy(l[d > 0], d[d > 0], label=f"{name} ({where})")
    if crossing is not None:
      ax.plot([crossing], [d[crossing - 1]], "o", color=line.get_color(), ms=6)
  ax.axhline(tolerance, color="gray", ls="--", lw=1, label=f"tolerance {tolerance:g}")
  # Plain tick labels: the default log formatter typesets each one with mathtext (slow).
  ax.yaxis.set_major_locator(LogLocator(base=10.0, numticks=12))
  ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"1e{np.log10(v):.0f}"))
  ax.yaxis.set_minor_locator(NullLocator())  # Minor ticks: many more artists to draw.
  ax.set_xlabel("iteration l")
  ax.set_ylabel("‖θ_l − θ*‖∞")
  ax.set_title("Convergence of fuzzy Q-iteration (Fig. 4)")
  ax.grid(alpha=0.3)
  ax.legend()
  return save(figure, path)
