"""The evidence plot is drawn from the verdict's description: the limit of a level metric as a
horizontal line in the limit's unit, settling bands and deadlines, the worst point; checked on
the figure itself (its artists), not by eye; and the drawing helpers every figure shares."""

import io

import numpy as np
import pytest

import verify.report.plots as plots
from adcs.core.signals import Channel, Event, Signals
from verify.evaluate import evaluate
from verify.requirements import Requirement


@pytest.fixture
def drawn(monkeypatch):
    """plot_requirement's figure, kept instead of closed."""
    figures = []
    monkeypatch.setattr(plots.plt, "close", lambda fig: figures.append(fig))

    def draw(verdict, signals):
        plots.plot_requirement(verdict, signals, io.BytesIO(), scenario_name="s")
        return figures[-1]

    return draw


def _signals(x, events=()):
    t = np.arange(x.size, dtype=float)
    return Signals(t_s=t, channels={"x": Channel(x[None], "rad", "-", "")}, events=list(events), provenance={})


def _req(**d):
    return Requirement.model_validate({"id": "R", "text": "t", "applies_to": ["S"], "signal": "x", **d})


def test_a_level_limit_is_a_horizontal_line_in_the_limits_unit(drawn):
    x = np.deg2rad(np.linspace(0.0, 2.0, 50))
    v = evaluate(_req(metric="max", limit={"value": 3.0, "unit": "deg"}), _signals(x))
    ax = drawn(v, _signals(x)).axes[0]
    limits = [line for line in ax.get_lines() if line.get_label().startswith("limit")]
    assert limits and np.allclose(limits[0].get_ydata(), 3.0)  # degrees, not radians
    assert ax.get_ylabel() == "x [deg]"
    assert np.isclose(max(np.max(line.get_ydata()) for line in ax.get_lines() if line.get_label().startswith("x")), 2.0)


def test_settling_draws_its_band_deadline_and_settled_mark(drawn):
    t = np.arange(100.0)
    x = np.where(t < 10, 0.0, np.exp(-(t - 10) / 5.0))
    events = [Event("target_change", 10.0, {"x": 1.0})]
    v = evaluate(_req(trigger={"upon": "target_change"}, metric={"type": "settling_time", "band_fraction": 0.02},
                      limit={"value": 50, "unit": "s"}), _signals(x, events))
    ax = drawn(v, _signals(x, events)).axes[0]
    labels = {artist.get_label() for artist in ax.get_children() if isinstance(artist.get_label(), str)}
    assert {"settling band", "limit (50 s after trigger)"} <= labels
    assert any(label.startswith("settled 20 s") for label in labels)


def test_spans_and_lines_over_the_axes_height_move_the_x_limits_only():
    """vertical_spans / vertical_lines (one collection each): a span beyond the data widens the
    x limits, and neither touches the y limits, on a linear or a log axis."""
    fig, (lin, log) = plots.plt.subplots(2, 1)
    for ax in (lin, log):
        ax.plot([0.0, 10.0], [1.0, 100.0])
        ax.set_yscale("log" if ax is log else "linear")
        before = ax.get_ylim()
        plots.vertical_spans(ax, [(2.0, 3.0), (12.0, 15.0)], color="k", label="spans")
        plots.vertical_lines(ax, [4.0, 5.0], color="r", label="lines")
        ax.autoscale_view()
        assert ax.get_xlim()[1] >= 15.0 and ax.get_ylim() == pytest.approx(before)
        assert ax.get_legend_handles_labels()[1] == ["spans", "lines"]  # one legend entry each
    plots.plt.close(fig)


def test_a_laid_out_figure_is_saved_as_savefig_would_save_it():
    """save_png lays a constrained figure out once and saves it: the same pixels as savefig's own
    two passes."""
    import matplotlib.image

    def figure():
        fig, axes = plots.plt.subplots(3, 1, sharex=True, layout="constrained")
        for i, ax in enumerate(axes):
            ax.plot(np.arange(100.0), np.sin(np.arange(100.0) / (i + 3)) * 10 ** i, label=f"series {i}")
            ax.set_ylabel(f"quantity {i} [unit]")
            ax.legend(loc="upper right")
        fig.suptitle("a title\nof two lines")
        return fig

    ours, theirs = io.BytesIO(), io.BytesIO()
    plots.save_png(figure(), ours, dpi=110)  # (not the figure's own 100 dpi: the layout is made at 110)
    fig = figure()
    fig.savefig(theirs, dpi=110, format="png")
    plots.plt.close(fig)
    ours.seek(0)
    theirs.seek(0)
    np.testing.assert_array_equal(matplotlib.image.imread(ours), matplotlib.image.imread(theirs))
