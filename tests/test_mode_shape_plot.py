"""The plan-view mode-shape figure: one outline per body, displaced as the mode says."""

import numpy as np
import pytest

from railcore.case_file import load_case
from railcore.vehicle_assembly import assemble
from validation.mode_shape import body_motion, plot_mode_shape


def test_every_body_is_drawn_and_named(tmp_path):
    a = assemble(load_case("manchester_car").vehicle)
    v = np.array([1.0 if n.endswith(".y") else (0.3j if n.endswith(".psi") else 0.0) for n in a.coordinates])
    fig = plot_mode_shape(a, a.coordinates, v, tmp_path / "m.png", "car", eigenvalue=-0.2 + 15j)
    assert (tmp_path / "m.png").stat().st_size > 10_000
    ax = fig.axes[0]
    texts = " ".join(t.get_text() for t in ax.texts)
    for b in a.bodies:
        assert f"{b.name}: y 1.00" in texts
    # three lines per body: the reference and the two phases
    assert len(ax.lines) == 3 * len(a.bodies)
    assert "Hz" in ax.get_title()


def test_the_displaced_outline_follows_lateral_and_yaw(tmp_path):
    """Phase 0 of a pure lateral mode of w1 shifts its axle by the exaggeration and leaves the
    others where they are; the plotted y of every point is read back from the figure."""
    a = assemble(load_case("manchester_bogie").vehicle)
    v = np.zeros(len(a.coordinates), complex)
    v[a.coordinates.index("w1.y")] = 2.0
    fig = plot_mode_shape(a, a.coordinates, v, tmp_path / "w1.png")
    ax = fig.axes[0]
    lines = ax.lines
    w1_ref, w1_phase0 = lines[0].get_ydata(), lines[1].get_ydata()
    np.testing.assert_allclose(w1_phase0 - w1_ref, 0.6, atol=1e-12)  # unit amplitude after normalizing
    w2_ref, w2_phase0 = lines[3].get_ydata(), lines[4].get_ydata()
    np.testing.assert_allclose(w2_phase0, w2_ref, atol=1e-12)


def test_body_motion_and_errors(tmp_path):
    assert body_motion(("b1.y", "b1.psi"), np.array([1 + 1j, 2.0]), "b1") == (1 + 1j, 2.0)
    assert body_motion(("b1.y",), np.array([1.0]), "c") == (0.0, 0.0)
    a = assemble(load_case("manchester_bogie").vehicle)
    with pytest.raises(ValueError, match="no lateral displacement"):
        plot_mode_shape(a, a.coordinates, np.zeros(len(a.coordinates)), tmp_path / "x.png")
