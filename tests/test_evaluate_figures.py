"""Figures: returned as Figures on an Agg canvas, with the expected panels and lines."""

import io

import numpy as np
import pytest
from matplotlib.figure import Figure

from landmarks.evaluate.figures import THRESHOLD_GID, plot_cdf, plot_cdf_grid, plot_error_distribution

ERRS = {
    "m1-template": [1.0, 2.0, 5.0, 90.0],
    "m1-votes": [3.0, 4.0, 80.0, 95.0],
    "m2-template": [0.0, 10.0, 20.0],
    "none-sift": [2.0, 3.0, 4.0, 100.0],
}


def _data_lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_gid() != THRESHOLD_GID]


def _threshold_lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_gid() == THRESHOLD_GID]


def test_plot_cdf_lines_steps_and_labels():
    fig = plot_cdf({"m1-template": ERRS["m1-template"], "none-sift": ERRS["none-sift"], "e-empty": []}, threshold_px=70.0, max_t_px=140.0)
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    ax = fig.axes[0]
    lines = _data_lines(ax)
    assert [ln.get_label() for ln in lines] == ["m1-template", "none-sift"]  # the empty series is skipped
    assert lines[1].get_linestyle() == "--"  # the baseline is dashed
    x, y = lines[0].get_data()
    assert (x[0], y[0]) == (0.0, 0.0) and x[-1] == 140.0  # from 0 to max_t_px
    np.testing.assert_allclose(y[1:], [0.25, 0.5, 0.75, 1.0, 1.0])
    (thr,) = _threshold_lines(ax)
    assert thr.get_xdata()[0] == 70.0
    assert "px" in ax.get_xlabel() and ax.get_ylabel()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")  # renders on the Agg canvas
    assert buf.getvalue()[:4] == b"\x89PNG"


def test_plot_cdf_scales_threshold_and_draws_into_given_axes():
    fig = Figure()
    ax = fig.add_subplot()
    assert plot_cdf({"a-b": [1.0]}, ax=ax, threshold_px=70.0, width=640, reference_width=320, max_t_px=100) is fig
    assert _threshold_lines(ax)[0].get_xdata()[0] == 140.0 and ax.get_xlim() == (0.0, 200.0)


def test_cdf_grid_panels_and_lines():
    fig = plot_cdf_grid(ERRS, ncols=2, threshold_px=70.0, max_t_px=140.0)
    # m1, m2 (none has only the baseline: no panel) and the representatives: 3 of the 2 x 2 grid.
    assert len(fig.axes) == 3
    m1, m2, reps = fig.axes
    assert m1.get_title() == "mask: m1" and reps.get_title() == "representatives"
    assert [ln.get_label() for ln in _data_lines(m1)] == ["template (rep.)", "votes", "none-sift"]
    assert len(_data_lines(m2)) == 2
    assert [ln.get_label() for ln in _data_lines(reps)] == ["m1-template", "m2-template", "none-sift"]
    assert all(len(_threshold_lines(ax)) == 1 for ax in fig.axes)
    assert all(ax.get_legend() is not None for ax in fig.axes)
    assert fig.get_suptitle() == ""
    assert plot_cdf_grid(ERRS, title="dataset X", threshold_px=70.0, max_t_px=140.0).get_suptitle() == "dataset X"


def test_cdf_grid_baseline_method_with_other_aligners_gets_a_panel():
    fig = plot_cdf_grid({**ERRS, "none-template": [0.0, 1.0]}, representatives=["m1-votes", "none-sift"], threshold_px=70.0, max_t_px=140.0)
    assert [ax.get_title() for ax in fig.axes] == ["mask: m1", "mask: m2", "mask: none", "representatives"]
    assert [ln.get_label() for ln in _data_lines(fig.axes[2])] == ["template", "none-sift"]
    assert len(_data_lines(fig.axes[3])) == 2


@pytest.mark.parametrize("kind", ["box", "violin"])
def test_error_distribution(kind):
    fig = plot_error_distribution(ERRS, kind=kind, order=["none-sift", "m2-template"], log=True, threshold_px=70.0)
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["none-sift", "m2-template"]
    assert len(_threshold_lines(ax)) == 1 and "px" in ax.get_ylabel()


@pytest.mark.parametrize("kind", ["box", "violin"])
def test_error_distribution_of_combinations_without_errors_is_an_empty_axes(kind):
    """A report whose chosen combinations were not aligned (e.g. the strongest baseline not run yet) still draws."""
    fig = plot_error_distribution({"none-aliked": np.array([])}, kind=kind, threshold_px=70.0)
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    assert "none-aliked" not in labels and len(_threshold_lines(fig.axes[0])) == 1


def test_error_distribution_rejects_unknown_kind():
    with pytest.raises(ValueError):
        plot_error_distribution(ERRS, kind="bar", threshold_px=70.0)


def test_cdf_grid_draws_references_dotted_everywhere_and_bands_in_the_representatives_panel():
    from landmarks.evaluate.figures import BAND_GID

    t = np.array([0.0, 50.0, 100.0])
    bands = {"m1-template": (t, [0.0, 0.5, 0.9], [0.1, 0.9, 1.0]), "none-constant": (t, [0.0, 0.2, 0.5], [0.0, 0.6, 0.9])}
    fig = plot_cdf_grid({**ERRS, "none-constant": [5.0, 50.0, 60.0]}, ncols=2, references=["none-constant"],
                        bands=bands, threshold_px=70.0, max_t_px=140.0)
    assert [ax.get_title() for ax in fig.axes] == ["mask: m1", "mask: m2", "representatives"]  # no "none" panel
    for ax in fig.axes:
        ref = [ln for ln in _data_lines(ax) if ln.get_label() == "none-constant"]
        assert len(ref) == 1 and ref[0].get_linestyle() == ":"
    reps = fig.axes[-1]
    assert "none-constant" not in [ln.get_label() for ln in _data_lines(reps)][:-1]  # drawn last, not a rep
    assert len([c for c in reps.collections if c.get_gid() == BAND_GID]) == 2
    assert not [c for c in fig.axes[0].collections if c.get_gid() == BAND_GID]


def test_error_by_hour_has_a_panel_per_combination_and_a_point_per_hour():
    from landmarks.evaluate.figures import plot_error_by_hour

    hours = np.array([6.0, 6.0, 12.0, 22.0])
    fig = plot_error_by_hour({"a": np.array([1.0, 3.0, 5.0, 9.0]), "b": np.ones(4)}, hours,
                             conditions=["night-day", "night-day", "night-day", "night-night"], threshold_px=70.0)
    axes = fig.get_axes()
    assert len(axes) == 2
    mean_line = axes[0].get_lines()[0]
    assert list(mean_line.get_xdata()) == [6.0, 12.0, 22.0] and list(mean_line.get_ydata()) == [2.0, 5.0, 9.0]
