"""The figures (validation.plots): what a reader sees, not only that a PNG was written.

Every figure: axis labels with units, speed in km/h with a secondary m/s axis, no offset or
multiplier text on any axis, legends naming what is drawn, labels inside the figure and not on
each other. Cheap inputs: the textbook case's critical-speed search (a few seconds) and
hand-made diagrams.
"""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from railcore.case_file import load_case
from railcore.nonlinear_speed import BifurcationDiagram, BifurcationPoint, Criterion, Verdict
from validation import plots
from validation.api import native_critical_speed


@pytest.fixture(scope="module")
def textbook():
    return native_critical_speed(load_case("suspended_wheelset_textbook"))


def legend_texts(fig) -> list[str]:
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    return [t.get_text() for lg in legends for t in lg.get_texts()]


def assert_no_offset_text(fig):
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            assert axis.get_offset_text().get_text() == "", (ax.get_title(), axis.get_offset_text().get_text())


def speed_axis(ax, which="x"):
    """The secondary m/s axis of ``ax``; checks that it reads the main km/h axis / 3.6."""
    for child in ax.child_axes:
        label = child.get_xlabel() if which == "x" else child.get_ylabel()
        if "m/s" in label:
            lim = child.get_xlim() if which == "x" else child.get_ylim()
            main = ax.get_xlim() if which == "x" else ax.get_ylim()
            np.testing.assert_allclose(lim, np.asarray(main) / 3.6, rtol=1e-12)
            return child
    raise AssertionError("no secondary m/s axis")


def extents(fig, texts):
    FigureCanvasAgg(fig).draw()  # a closed figure has lost its canvas
    renderer = fig.canvas.get_renderer()
    return [t.get_window_extent(renderer) for t in texts if t.get_text() and t.get_visible()]


def assert_inside_and_apart(fig, texts):
    """Every text inside the figure and no two of them overlapping."""
    boxes = extents(fig, texts)
    w, h = fig.canvas.get_width_height()
    for b in boxes:
        assert b.x0 >= -1 and b.y0 >= -1 and b.x1 <= w + 1 and b.y1 <= h + 1, b
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b), (a, b)


def hunting_branch(result):
    return next(b for b in plots.mode_branches(result) if b.hunting)


# ----------------------------------------------------------------------------- eigenvalue plots
def test_real_parts_zoom_on_the_hunting_branch(textbook, tmp_path):
    fig = plots.plot_real_parts(textbook, tmp_path / "re.png", "textbook: Re(lambda) vs V")
    assert (tmp_path / "re.png").stat().st_size > 10_000
    ax = fig.axes[0]
    assert "(km/h)" in ax.get_xlabel() and "(1/s)" in ax.get_ylabel()
    speed_axis(ax)
    lo, hi = ax.get_ylim()
    hunt = hunting_branch(textbook).eigenvalues.real
    assert lo < hunt.min() and hunt.max() < hi  # the whole hunting branch is in the frame ...
    assert hi - lo < 10 * (hunt.max() - hunt.min())  # ... and fills a good part of it
    assert lo > -100.0  # the creep-damped modes (-1546 1/s) are off-scale ...
    texts = legend_texts(fig)
    assert "hunting" in texts and "longitudinal" in texts
    note = next(t for t in texts if t.startswith("off-scale"))  # ... and the legend says so
    assert "creep-damped lateral" in note and "creep-damped yaw" in note
    assert any(t.startswith("V_cr 323.5 km/h (89.86 m/s)") for t in texts)
    assert_no_offset_text(fig)
    assert_inside_and_apart(fig, [ax.title, ax.xaxis.label, ax.child_axes[0].xaxis.label])


def test_real_parts_all_modes(textbook, tmp_path):
    ax = plots.plot_real_parts(textbook, tmp_path / "re.png", all_modes=True).axes[0]
    assert ax.get_ylim()[0] <= np.nanmin(np.real(textbook.scan_eigenvalues))
    assert not any(t.startswith("off-scale") for t in legend_texts(ax.figure))


def test_each_branch_is_one_mode_in_one_colour(textbook, tmp_path):
    fig = plots.plot_real_parts(textbook, tmp_path / "re.png")
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    branches = plots.mode_branches(textbook)
    assert len({b.colour for b in branches}) == len(branches)
    for b in branches:
        np.testing.assert_array_equal(lines[b.name].get_ydata(), b.eigenvalues.real)
        assert lines[b.name].get_color() == b.colour
    # the hunting and longitudinal branches cross near 140 km/h: each stays smooth through it
    # (up to 300 km/h; the longitudinal mode merges with its creep-damped twin near 400 km/h)
    low = textbook.scan_speeds * 3.6 < 300.0
    for name in ("hunting", "longitudinal"):
        y = lines[name].get_ydata()[low]
        assert np.max(np.abs(np.diff(y, 2))) < 0.2 * np.ptp(y), name


def test_root_locus_zoom_and_damping_labels(textbook, tmp_path):
    fig = plots.plot_root_locus(textbook, tmp_path / "rl.png", "textbook: root locus")
    ax = fig.axes[0]
    assert "Re" in ax.get_xlabel() and "(1/s)" in ax.get_xlabel() and "(1/s)" in ax.get_ylabel()
    hunt = hunting_branch(textbook).eigenvalues
    x0, x1 = ax.get_xlim()
    assert x0 < hunt.real.min() and hunt.real.max() < x1 and x1 - x0 < 100.0
    assert hunt.imag.max() < ax.get_ylim()[1]
    zeta = [t for t in ax.texts if "zeta" in t.get_text()]
    assert len(zeta) >= 3
    assert_inside_and_apart(fig, zeta + [ax.title])
    assert "hunting" in legend_texts(fig)
    assert_no_offset_text(fig)


def test_eigen_comparison(textbook, tmp_path):
    fig = plots.plot_eigen_comparison(textbook, textbook, tmp_path / "cmp.png", "textbook")
    ax1 = fig.axes[0]
    assert "(km/h)" in ax1.get_xlabel()
    speed_axis(ax1)
    assert ax1.get_ylim()[0] > -100.0
    assert {"native DeNOC", "Exudyn"} <= set(legend_texts(fig))
    assert_no_offset_text(fig)


# ----------------------------------------------------------------------------- contact stiffness, time
def test_stiffness_convergence_has_no_offset(tmp_path):
    k = np.array([2.5e9, 1e10, 4e10])
    V = 93.5015 + 3e-2 * 1e9 / k  # m/s: a few mm/s apart, the case that printed "+2.438e2"
    fig = plots.plot_stiffness_convergence(k, V, 93.5, 93.5015, 3e7, tmp_path / "k.png", "exact")
    ax = fig.axes[0]
    assert "(km/h)" in ax.get_ylabel() and "(pm/N)" in ax.get_xlabel()
    speed_axis(ax, "y")
    assert_no_offset_text(fig)
    assert "native, constrained contact: 336.600 km/h (93.5000 m/s)" in legend_texts(fig)


def test_time_histories(tmp_path):
    t = np.linspace(0.0, 1.0, 101)
    run = SimpleNamespace(t=t, y=1e-3 * np.sin(30 * t), speed=80.0)
    fig = plots.plot_time_histories({"below": (run, run)}, tmp_path / "t.png", "exact")
    assert "288.0 km/h (80.00 m/s)" in fig.axes[0].get_title()
    assert_no_offset_text(fig)


# ----------------------------------------------------------------------------- bifurcation diagrams
def verdict(V, kind, amplitude=0.0, failure_kind=""):
    if kind == "failed":  # what the plots read of a failed Verdict
        return SimpleNamespace(speed=V, verdict="failed", hunting=False, amplitude=float("nan"), frequency=None,
                               failure_kind=failure_kind)
    return Verdict(speed=V, verdict=kind, rms=amplitude / 2, amplitude=amplitude,
                   frequency=6.0 if kind != "decaying" else None, wavelength=None, ratio=1.0, reference=5e-3)


@pytest.fixture
def diagram():
    runs = {5e-4: [(20.0, "decaying", 1e-6, ""), (40.0, "decaying", 1e-5, ""), (60.0, "persisting", 4e-3, ""),
                   (70.0, "failed", 0, "numerical")],
            5e-3: [(20.0, "decaying", 1e-6, ""), (40.0, "persisting", 2e-3, ""), (60.0, "persisting", 4.5e-3, ""),
                   (70.0, "failed", 0, "flange_climb")]}
    points = tuple(BifurcationPoint(V, y0, verdict(V, k, a, f)) for y0, rs in runs.items() for V, k, a, f in rs)
    return BifurcationDiagram(points=points, speeds=(20.0, 40.0, 60.0, 70.0), y0s=(5e-4, 5e-3), t_end=10.0,
                              window=2.0, criterion=Criterion())


def failed_markers(ax, text):
    return [ln for ln in ax.get_lines() if text in ln.get_label()]


def test_bifurcation_plot(diagram, tmp_path):
    fig = plots.plot_bifurcation(diagram, 67.73, tmp_path / "bif.png", "s1002: hunting amplitude vs speed "
                                 "(native; subcritical Hopf)")
    ax, axf = fig.axes[0], fig.axes[1]
    assert "(mm)" in ax.get_ylabel() and "(km/h)" in axf.get_xlabel() and "(Hz)" in axf.get_ylabel()
    speed_axis(ax)
    texts = legend_texts(fig)
    assert "linear V_cr 243.8 km/h (67.73 m/s)" in texts
    climb, = failed_markers(ax, "flange climb")
    numerical, = failed_markers(ax, "numerical failure")
    for line in (climb, numerical):  # at the top of the frame, not at 0 mm where decaying runs sit
        np.testing.assert_allclose(line.get_xdata(), [70.0 * 3.6])
        assert line.get_ydata()[0] > 0.9 and line.get_transform().contains_branch_seperately(ax.transAxes)[1]
    # every amplitude below the failed-run row
    assert max(p.amplitude for p in diagram.points if p.verdict.verdict != "failed") * 1e3 < 0.9 * ax.get_ylim()[1]
    assert_no_offset_text(fig)
    assert_inside_and_apart(fig, [ax.title, ax.child_axes[0].xaxis.label])


def test_bifurcation_plot_without_failures_or_failure_kind(diagram, tmp_path):
    legacy = SimpleNamespace(verdict="failed", hunting=False, amplitude=float("nan"), frequency=None)
    d = replace(diagram, points=diagram.points[:3] + (BifurcationPoint(70.0, 5e-4, legacy),))
    fig = plots.plot_bifurcation(d, None, tmp_path / "bif.png")
    assert failed_markers(fig.axes[0], "numerical failure")  # no failure_kind: numerical
    fig = plots.plot_bifurcation(replace(diagram, points=diagram.points[:3]), None, tmp_path / "bif.png")
    assert not any("failure" in t or "climb" in t for t in legend_texts(fig))


def test_nonlinear_comparison_plot(diagram, tmp_path):
    exudyn = [(40.0, 2.1e-3, "persisting"), (30.0, 1e-6, "decaying"), (70.0, float("nan"), "failed", "flange_climb")]
    fig = plots.plot_nonlinear_comparison(diagram, exudyn, 67.73, 31.15, 30.98, tmp_path / "nl.png", "s1002")
    ax = fig.axes[0]
    assert "(km/h)" in ax.get_xlabel() and "(mm)" in ax.get_ylabel()
    speed_axis(ax)
    texts = legend_texts(fig)
    assert {"Exudyn, hunting", "Exudyn, decaying"} <= set(texts)
    assert any(t.startswith("Exudyn: flange climb") for t in texts)
    assert any(t.startswith("native: flange climb") for t in texts)
    assert any(t.startswith("native: numerical failure") for t in texts)
    assert "V_nl native 112.1 km/h (31.15 m/s)" in texts
    assert_no_offset_text(fig)


# ----------------------------------------------------------------------------- contact functions
def test_contact_summary_figures(tmp_path):
    y = np.linspace(-8e-3, 8e-3, 81)
    s = {"case": "c", "wheel": "S1002", "rail": "UIC60",
         "table": {"y_m": y, "rolling_radius_difference_m": 0.2 * y, "contact_angle_l_rad": 0.03 + 0 * y,
                   "contact_angle_r_rad": 0.03 + 0 * y, "roll_rad": 0.2438 + 1e-6 * y},
         "jumps": [{"y_m": 2e-4, "side": "left"}],
         "creep_coefficients": {"f11_l_N": 7e6 + 0 * y, "f33_l_N": 8e6 + 1e2 * y, "f12_l_Nm": 1e4 + 0 * y,
                                "f22_l_Nm2": 50 + 0 * y, "normal_load_N": 66686.5},
         "equivalent_conicity": {"results": [{"status": "ok", "amplitude_m": a, "equivalent_conicity": 0.2 + a}
                                             for a in (1e-3, 2e-3, 3e-3)]}}
    figures = plots.plot_contact_summary(s, tmp_path)
    assert len(figures) == 5 and all(p.exists() for p in figures)
    for fig in figures.values():
        assert "(" in fig.axes[0].get_xlabel() and "(" in fig.axes[0].get_ylabel()
        assert_no_offset_text(fig)
