"""The robustness chart: its legend never runs over its title, whatever the entries' names."""

from matplotlib.backends.backend_agg import FigureCanvasAgg
import pytest

from fqi_mujoco.rendering import charts

_CRITERIA = ["model", "measurement_noise", "delay"]


def _runs(entries):
  runs = []
  for entry in entries:
    for criterion in [*_CRITERIA, "measurement_noise_filtered"]:
      for value, success in ((0.0, True), (1.0, False)):
        runs.append(
          {"controller": entry, "criterion": criterion, "value": value, "success": success}
        )
  return runs


@pytest.mark.parametrize(
  ("entries", "columns"),
  [
    (["lqr", "mpc"], 4),  # Short names: the four labels in one row.
    (["ilqg", "ilqg[horizon_s=0.3]"], 3),  # Four columns of these would reach the title.
  ],
)
def test_the_legend_takes_as_many_columns_as_fit_beside_the_title(monkeypatch, entries, columns):
  drawn = []
  monkeypatch.setattr(charts, "save", lambda figure, path: drawn.append(figure) or path)
  charts.robustness_figure(_runs(entries), _CRITERIA, "unused.png", title="two_link_arm/stabilize")
  (figure,) = drawn
  renderer = FigureCanvasAgg(figure).get_renderer()
  (legend,) = figure.legends
  heading = figure._suptitle
  assert len(legend.get_texts()) == 2 * len(entries)  # Each entry, plain and filtered.
  assert legend._ncols == columns
  assert not legend.get_window_extent(renderer).overlaps(heading.get_window_extent(renderer))
