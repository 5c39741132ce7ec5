"""The report's figures (issue 13, items 4 and 5): log ratio axes tick with plain
numbers (0.25, 0.5, 1, 2, 4; never ``3x10^0``), and every line of the convergence
figure says which optimiser it belongs to.

The figures are inspected as saved: :func:`flowdivider.files.save_figure` is replaced
by a recorder, so the test reads the very ``Figure`` the plot module handed to it after
the package's saving rule (:func:`flowdivider.plots.figure.save_figure`) ran.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from flowdivider.plots.figure import log_ticks


@pytest.fixture()
def saved(monkeypatch, tmp_path):
    """The figures passed to ``files.save_figure`` (drawn, so tick labels are final)."""
    import flowdivider.files as files

    figs = []

    def record(fig, path, *, dpi=files.FIGURE_DPI):
        fig.canvas.draw()
        figs.append(fig)
        return path

    monkeypatch.setattr(files, "save_figure", record)
    return figs


def labels(axis, which="major") -> list[str]:
    """The tick labels of ``axis`` inside its view (matplotlib keeps a few outside)."""
    ticks = axis.get_majorticklabels() if which == "major" else axis.get_minorticklabels()
    lo, hi = sorted(axis.get_view_interval())
    k = 1 if axis.axis_name == "y" else 0
    return [t.get_text() for t in ticks if lo <= t.get_position()[k] <= hi]


@pytest.mark.parametrize("lo, hi, ticks", [
    (0.33, 3.0, [0.5, 1, 2]),               # the ratio curve of Eq. 6, phi/phi0 0.1-0.9
    (0.2, 5.0, [0.25, 0.5, 1, 2, 4]),       # issue 13's example
    (0.08, 7.0, [0.125, 0.25, 0.5, 1, 2, 4]),  # the convergence axis of a quick run
    (1e-3, 1e3, [1e-3, 1e-2, 0.1, 1, 10, 100, 1e3]),  # too many powers of two: decades
    (0.9, 1.1, [0.9, 0.95, 1.0, 1.05, 1.1]),  # too few: linear steps of 1-2-5
])
def test_log_ticks_by_hand(lo, hi, ticks):
    assert log_ticks(lo, hi) == pytest.approx(ticks)


@pytest.mark.parametrize("lo, hi", [(0.3, 3.3), (0.01, 50.0), (1e-9, 1e-2), (0.97, 1.02),
                                    (2.0, 9.0), (0.05, 0.2)])
def test_log_ticks_properties(lo, hi):
    t = log_ticks(lo, hi)
    assert all(lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9) for v in t)
    assert 3 <= len(t) <= 9
    assert t == sorted(t)
    steps = np.diff(np.log(t))  # powers of two and decades are even on the log axis
    if t[1] / t[0] in (2.0, 10.0, 100.0):
        assert np.allclose(steps, steps[0])


def test_log_ticks_refuses_a_non_positive_span():
    with pytest.raises(ValueError, match="0 < lo < hi"):
        log_ticks(0.0, 2.0)


def test_ratio_curve_ticks_plainly(saved, tmp_path):
    from flowdivider.plots.response import plot_ratio_curve
    from flowdivider.steady import ideal_flow_ratio

    F = np.linspace(0.1, 0.9, 17)
    plot_ratio_curve(F, [(ideal_flow_ratio(F), "k-", "Eq. 6")], tmp_path / "r.png")
    (fig,) = saved
    y = fig.axes[0].yaxis
    # Eq. 6 spans 3.0 .. 0.33 here: the powers of two inside are 0.5, 1 and 2
    assert labels(y) == ["0.5", "1", "2"]
    assert all(s == "" for s in labels(y, "minor"))  # no "3x10^-1" minor labels
    assert not any("times" in s or "10^" in s for s in labels(y) + labels(y, "minor"))


def test_an_axis_formatted_by_its_plot_is_left_alone(saved, tmp_path):
    from matplotlib.ticker import FuncFormatter

    from flowdivider.plots.figure import new_figure, save_figure

    fig, ax = new_figure()
    ax[0, 0].semilogy([1, 2, 3], [0.3, 1.0, 3.0])
    ax[0, 0].yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"<{v:g}>"))
    save_figure(fig, tmp_path / "own.png")
    assert all(s.startswith("<") for s in labels(saved[0].axes[0].yaxis) if s)


def _runs():
    h_cx = np.r_[np.full(14, 2.1), np.full(26, 0.39), np.full(20, 0.0953)]
    h_ga = np.r_[6.0, np.full(59, 1.45)]
    traj = np.tile([0.5, 0.5], (60, 1))
    return {"complex": SimpleNamespace(history=h_cx, trajectory=traj, fun=0.0953),
            "ga": SimpleNamespace(history=h_ga, trajectory=traj * 0.9, fun=1.45)}


def test_every_convergence_line_names_its_optimiser(saved, tmp_path):
    from flowdivider.plots.optimize_plots import plot_convergence

    plot_convergence(_runs(), tmp_path / "c.png", ("r", "PoPt"), [(0.0, 1.0), (0.0, 1.0)])
    (fig,) = saved
    top, bottom = fig.axes[:2]
    for ax in (top, bottom):
        lines = ax.get_lines()
        assert lines and all(not ln.get_label().startswith("_") for ln in lines)
        assert {("GA" in ln.get_label()) for ln in lines} == {True, False}
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert len(legend) == len(lines)  # every line in the legend
        assert any("GA" in t for t in legend) and any("Complex-RF" in t for t in legend)
    # 2 parameters x 2 optimisers, each line once
    assert sorted(ln.get_label() for ln in bottom.get_lines()) == \
        ["PoPt, Complex-RF", "PoPt, GA", "r, Complex-RF", "r, GA"]
    assert "dashed: GA" in bottom.get_legend().get_title().get_text()
    # its log axis ticks plainly too (0.0953 .. 6: powers of two 0.125 .. 4)
    assert labels(top.yaxis) == ["0.125", "0.25", "0.5", "1", "2", "4"]
