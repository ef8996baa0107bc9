"""The plots of the grids: the leaderboard's bars, the study's lines, the benchmark's scores.

Figs. 3 and 4 of the paper, drawn on the arm's own axes, are `figures`; these draw rows of
results, whatever the problem.
"""

from collections.abc import Mapping, Sequence
import os
import pathlib
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

from fqi_mujoco.rendering.figures import save
from fqi_mujoco.rendering.labels import row_label

# The pages show a figure at most about 960 px wide (at 1280 px, beside the navigation):
# figures are drawn at that width at 100 dpi, panels wrapped into rows of at most three,
# so that 10-11 pt text reads at about the body's size.
PAGE_WIDTH_IN = 9.6
COLUMNS = 3


def _grid(count: int, panel_height_in: float, extra_in: float) -> tuple[Figure, np.ndarray]:
  """A page-wide figure with `count` panels in rows of at most COLUMNS; the unused hidden."""
  columns = min(COLUMNS, count)
  lines = -(-count // columns)
  figure = Figure(figsize=(PAGE_WIDTH_IN, panel_height_in * lines + extra_in))
  axes = np.atleast_1d(figure.subplots(lines, columns, squeeze=False)).ravel()
  for ax in axes[count:]:
    ax.set_visible(False)
  return figure, axes


__all__ = ["returns_figure", "consistency_figure", "benchmark_returns_figure", "compute_figure"]


def returns_figure(
  rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str], *, episodes: int
) -> pathlib.Path:
  """The leaderboard's bar chart: mean return (and the min as a tick) per problem and policy.

  Args:
    rows: leaderboard rows, each with `problem`, `target` and `policies` (a mapping from
      policy name to its `mean` and `min` return).
  """
  figure = Figure(figsize=(8.0, 4.5))
  figure.subplots_adjust(left=0.09, right=0.98, top=0.9, bottom=0.28)
  ax = figure.subplots()
  kinds = ("interpolated", "greedy")
  x = np.arange(len(rows))
  width = 0.38
  for k, kind in enumerate(kinds):
    means = [r["policies"][kind]["mean"] for r in rows]
    mins = [r["policies"][kind]["min"] for r in rows]
    offset = (k - 0.5) * width
    ax.bar(x + offset, means, width, label=f"{kind} (mean)")
    ax.plot(x + offset, mins, "k_", ms=14, label="min" if k == 0 else None)
  for i, r in enumerate(rows):
    if r.get("target") is not None:
      ax.plot(
        [i - width, i + width],
        [r["target"]] * 2,
        color="red",
        lw=1.5,
        label="target" if i == 0 or "target" not in ax.get_legend_handles_labels()[1] else None,
      )
  ax.set_xticks(x, [r["problem"] for r in rows], rotation=30, ha="right")
  ax.set_ylabel("return per episode")
  ax.set_title(f"Fuzzy Q-iteration on dm_control tasks ({episodes} seeded episodes)")
  ax.grid(alpha=0.3, axis="y")
  ax.legend(fontsize=8)
  return save(figure, path)


def consistency_figure(
  rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]
) -> pathlib.Path:
  """The study's answer: both held fractions and the mean box return against sets, log x.

  One line per reward (and per Ts mode: refined-Ts cells dashed, never joined with the
  fixed-Ts ones).
  """
  figure = Figure(figsize=(8.0, 9.0))
  figure.subplots_adjust(left=0.11, right=0.97, top=0.94, bottom=0.06, hspace=0.25)
  end_ax, first_ax, return_ax = figure.subplots(3, 1, sharex=True)
  series: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
  for r in rows:
    series.setdefault((r["reward"], r["ts_mode"]), []).append(r)
  for (reward, mode), entries in sorted(series.items()):
    entries = sorted(entries, key=lambda e: e["sets"])
    sets = [e["sets"] for e in entries]
    style = "-o" if mode == "fixed" else "--s"
    label = f"{reward} reward" + ("" if mode == "fixed" else ", Ts halved per level")
    for ax, key in ((end_ax, "held_at_end"), (first_ax, "held_from_first_entry")):
      ax.semilogx(sets, [e[key] / e["starts"] for e in entries], style, label=label)
    return_ax.semilogx(sets, [e["mean_box_return"] for e in entries], style, label=label)
  end_ax.set_ylabel("held at the end\n(fraction of starts)")
  first_ax.set_ylabel("held from first entry\n(fraction of starts)")
  for ax in (end_ax, first_ax):
    ax.set_ylim(-0.05, 1.05)
  return_ax.set_ylabel("mean box return")
  return_ax.set_xlabel("fuzzy sets (log scale)")
  for ax in (end_ax, first_ax, return_ax):
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
  figure.suptitle("Consistency: the controller as the cores get denser")
  return save(figure, path)


def benchmark_returns_figure(
  rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]
) -> pathlib.Path:
  """The benchmark's scores: each entry's IQM with its 95% interval, one panel per problem."""
  by_problem: dict[str, list[Mapping[str, Any]]] = {}
  for r in rows:
    by_problem.setdefault(r["problem"], []).append(r)
  figure, axes = _grid(len(by_problem), 3.4, 0.5)
  figure.subplots_adjust(left=0.08, right=0.98, top=1 - 0.5 / figure.get_figheight(),
                         bottom=0.12, wspace=0.35, hspace=0.9)  # fmt: skip
  for ax, (problem, entries) in zip(axes, by_problem.items()):
    names = [row_label(e) for e in entries]
    iqm = np.array([e["iqm"] for e in entries])
    low = iqm - np.array([e["ci95"][0] for e in entries])
    high = np.array([e["ci95"][1] for e in entries]) - iqm
    ax.bar(range(len(names)), iqm, color="#6a8caf")
    ax.errorbar(range(len(names)), iqm, yerr=[low, high], fmt="none", color="k", capsize=4)
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=9)
    ax.set_title(problem, fontsize=11)
    ax.grid(axis="y", alpha=0.3)
  for ax in axes[::COLUMNS]:
    ax.set_ylabel("IQM return, 95% interval", fontsize=10)
  figure.suptitle("Each entry by one protocol", fontsize=12)
  return save(figure, path)


def compute_figure(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> pathlib.Path:
  """Return against compute: offline seconds plus one episode's online seconds, log x.

  A panel per problem (their returns are on different scales), a colour and marker per
  entry, one legend of the entries under the panels (so no label is cut off), and log
  ticks at 1, 2 and 5 of each decade, labelled as plain numbers.
  """
  from matplotlib import ticker  # noqa: PLC0415  # With the figure, like Figure itself.

  problems = list(dict.fromkeys(r["problem"] for r in rows))
  entries = list(dict.fromkeys(row_label(r) for r in rows))
  columns = min(COLUMNS, len(problems))
  legend_in = 0.3 * -(-len(entries) // 3)  # Three entries a legend line.
  figure, axes = _grid(len(problems), 3.0, 0.8 + legend_in)
  figure.subplots_adjust(
    left=0.09, right=0.98, top=1 - 0.6 / figure.get_figheight(), hspace=0.75, wspace=0.3,
    bottom=(0.5 + legend_in) / figure.get_figheight(),
  )  # fmt: skip
  style = {e: (f"C{i % 10}", "osD^v<>ph*"[i % 10]) for i, e in enumerate(entries)}
  for ax, problem in zip(axes, problems):
    for r in (r for r in rows if r["problem"] == problem):
      episodes = max(1, len(r["returns"]))
      seconds = r["offline_s"] + r["online_ms_median"] * r["control_steps"] / episodes / 1e3
      colour, marker = style[row_label(r)]
      ax.semilogx(seconds, r["iqm"], marker, color=colour, label=row_label(r))
    ax.xaxis.set_major_locator(ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_formatter(ticker.NullFormatter())
    ax.tick_params(axis="x", labelsize=9, labelrotation=45)
    ax.set_title(problem, fontsize=11)
    ax.set_xlabel("seconds (log)", fontsize=10)
    ax.grid(alpha=0.3)
  for ax in axes[::columns]:
    ax.set_ylabel("IQM return", fontsize=10)
  handles = [axes[0].plot([], [], style[e][1], color=style[e][0], label=e)[0] for e in entries]
  figure.legend(handles, entries, loc="lower center", ncol=min(3, len(entries)), fontsize=9)
  figure.suptitle(
    "What each entry's score costs: offline seconds + one episode's online seconds", fontsize=12
  )
  return save(figure, path)


def learning_curves_figure(
  rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]
) -> pathlib.Path:
  """Each learned entry's training episodes' returns against environment steps, per problem.

  Each row's `learning_curve` is {"steps": [...], "returns": [...]}; the line is the
  running mean of 10 episodes, the dots the episodes themselves.
  """
  problems = sorted({r["problem"] for r in rows})
  figure = Figure(figsize=(4.2 * len(problems), 3.6))
  figure.subplots_adjust(left=0.08, right=0.98, top=0.84, bottom=0.16, wspace=0.3)
  axes = np.atleast_1d(figure.subplots(1, len(problems)))
  for ax, problem in zip(axes, problems):
    for r in (r for r in rows if r["problem"] == problem):
      steps = np.asarray(r["learning_curve"]["steps"], dtype=float)
      returns = np.asarray(r["learning_curve"]["returns"], dtype=float)
      (line,) = ax.plot([], [], label=row_label(r))
      ax.plot(steps, returns, ".", ms=2, alpha=0.4, color=line.get_color())
      if len(returns):
        window = min(10, len(returns))
        running = np.convolve(returns, np.ones(window) / window, mode="valid")
        line.set_data(steps[window - 1 :], running)
    ax.set_title(problem, fontsize=10)
    ax.set_xlabel("environment steps")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
  axes[0].set_ylabel("training episode's return")
  figure.suptitle("Learning curves (running mean of 10 episodes)")
  return save(figure, path)


_ROBUSTNESS_AXES = {
  "model": "model parameter factor",
  "measurement_noise": "velocity noise sigma, rad/s or m/s",
  "torque_noise": "torque noise sigma, fraction of range",
  "torque_response": "torque response k",
  "delay": "delay, physics steps",
}


def robustness_figure(
  runs: Sequence[Mapping[str, Any]],
  criteria: Sequence[str],
  path: str | os.PathLike[str],
  *,
  title: str,
) -> pathlib.Path:
  """Success rate against the perturbation's value: a panel per criterion, a line per entry.

  A value's rate is over its starts (and, for `model`, every parameter at that factor).
  Each entry has its colour and its marker; the filtered measurement-noise runs are that
  panel's dashed lines with the entry's marker open, drawn over the unfiltered ones so
  that neither hides the other.
  """
  figure, axes = _grid(len(criteria), 2.9, 1.1)
  figure.subplots_adjust(left=0.08, right=0.98, top=1 - 1.0 / figure.get_figheight(),
                         bottom=0.12, wspace=0.3, hspace=0.6)  # fmt: skip
  entries = list(dict.fromkeys(r["controller"] for r in runs))
  colours = {e: f"C{i}" for i, e in enumerate(entries)}
  markers = {e: "osD^v<>ph*"[i % 10] for i, e in enumerate(entries)}  # Told apart in grey.
  for ax, criterion in zip(axes, criteria):
    variants = [(criterion, {"linestyle": "-", "zorder": 2})]
    if criterion == "measurement_noise":
      filtered = {"linestyle": "--", "fillstyle": "none", "zorder": 3}
      variants.append(("measurement_noise_filtered", filtered))
    for entry in entries:
      for name, style in variants:
        mine = [r for r in runs if r["controller"] == entry and r["criterion"] == name]
        xs = sorted({r["value"] for r in mine})
        ys = [100 * np.mean([r["success"] for r in mine if r["value"] == x]) for x in xs]
        label = entry if name == criterion else f"{entry}, filtered"
        ax.plot(xs, ys, color=colours[entry], marker=markers[entry], label=label, ms=5, **style)
    ax.set_xlabel(_ROBUSTNESS_AXES.get(criterion, criterion), fontsize=10)
    ax.set_title(criterion, fontsize=11)
    ax.set_ylim(-5, 105)
    ax.grid(alpha=0.3)
  for ax in axes[::COLUMNS]:
    ax.set_ylabel("successful runs, %", fontsize=10)
  handles, labels = (
    axes[list(criteria).index("measurement_noise")].get_legend_handles_labels()
    if "measurement_noise" in criteria
    else axes[0].get_legend_handles_labels()
  )
  heading = figure.suptitle(f"Robustness on {title}", x=0.02, ha="left", fontsize=12)
  # As many columns as fit beside the title: long entry names (`ilqg[horizon_s=0.3]`) in
  # four columns would run over it.
  renderer = FigureCanvasAgg(figure).get_renderer()  # What `save` draws with.
  for ncol in range(min(4, len(labels)), 0, -1):
    legend = figure.legend(handles, labels, loc="upper right", fontsize=9, ncol=ncol)
    if ncol == 1 or not legend.get_window_extent(renderer).overlaps(
      heading.get_window_extent(renderer)
    ):
      break
    legend.remove()
  return save(figure, path)
