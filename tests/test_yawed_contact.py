"""The contact trace line of a yawed wheelset (railcore.geometry.yawed_contact).

Independent references: the unyawed 2-D search (psi = 0 must reproduce it to rounding) and the
exact 3-D contact of a cone on knife-edge rails (railcore.geometry.cone_knife_edge through the
native ExactConeKinematics, a Newton solve on the closed-form contact; seen: 1e-16). Then the
models' first-order yaw (eq. P2) is measured against it on S1002/UIC60.
"""

import math

import numpy as np
import pytest

from native_model.wheelset.mechanism import ExactConeKinematics
from railcore.case_file import load_case
from railcore.geometry.profile_contact import ProfileContact
from railcore.geometry.yawed_contact import YawedProfileContact, first_order_shift, yawed_contact
from railcore.profiles import TrackLayout, conical_wheel, knife_edge_rail


@pytest.fixture(scope="module")
def s1002():
    return load_case("s1002_uic60_wheelset").wheelset.profile


@pytest.mark.parametrize("y", [0.0, 2.0e-3, -4.0e-3, 6.5e-3])
def test_zero_yaw_is_the_2d_search(s1002, y):
    a = ProfileContact(s1002.wheel, s1002.rail, s1002.layout).solve(y)
    b = yawed_contact(s1002.wheel, s1002.rail, s1002.layout, y, 0.0)
    assert b.x_left == b.x_right == 0.0
    c = b.contact
    assert abs(c.z - a.z) < 1e-14 and abs(c.phi - a.phi) < 1e-14
    for s in ("left", "right"):
        assert np.allclose(getattr(c, s).rail_point, getattr(a, s).rail_point, rtol=0, atol=1e-14)
        assert getattr(c, s).r == pytest.approx(getattr(a, s).r, abs=1e-14)


@pytest.mark.parametrize("y", [0.0, 3.0e-3, -5.0e-3])
@pytest.mark.parametrize("psi", [5.0e-3, -1.0e-2, 2.0e-2])
def test_cone_on_knife_edges_matches_the_exact_3d_contact(y, psi):
    w = load_case("suspended_wheelset_exact").wheelset
    layout = TrackLayout(r0=w.r_0, rail_origin=w.a, wheel_origin=w.a, rail_inclination=0.0)
    yc = yawed_contact(conical_wheel(w.gamma), knife_edge_rail(), layout, y, psi)
    kin = ExactConeKinematics(w)
    q = np.array([0.0, y, psi])
    z, phi = kin.dependent(q)
    left, right = kin.contacts(q, np.array([0.0, y, z, psi, phi, 0.0]))
    assert abs(yc.contact.z - z) < 1e-12 and abs(yc.contact.phi - phi) < 1e-12
    assert abs(yc.x_left - left.point[0]) < 1e-12 and abs(yc.x_right - right.point[0]) < 1e-12


def test_first_order_yaw_of_the_models_against_the_trace_line(s1002):
    """P2 against the trace line at y = 2 mm: the shift is odd in psi; P2's slope is the trace
    line's to 1e-4 (seen 7e-5: r tan(delta_w) is the first-order term of a cone, the S1002 tread's
    curvature adds a little), so the error is 2e-4 of the shift at 10 mrad (seen 1.5e-6 m of
    7.5 mm). z and phi change as psi^2 (the yaw gravitational stiffness the 2-D tables leave out):
    dz = -1.70 um at 10 mrad."""
    base = ProfileContact(s1002.wheel, s1002.rail, s1002.layout).solve(2e-3)
    dz = {}
    for psi in (5e-3, 1e-2):
        yc = yawed_contact(s1002.wheel, s1002.rail, s1002.layout, 2e-3, psi)
        mirror = yawed_contact(s1002.wheel, s1002.rail, s1002.layout, 2e-3, -psi)
        for s in (1, -1):
            p2 = first_order_shift(base, s, psi)
            assert abs(yc.x(s) - p2) <= 5e-4 * abs(p2)
            assert yc.x(s) == pytest.approx(-mirror.x(s), abs=1e-15)
        dz[psi] = yc.contact.z - base.z
    h = 1e-4
    slope = (yawed_contact(s1002.wheel, s1002.rail, s1002.layout, 2e-3, h).x(-1)
             - yawed_contact(s1002.wheel, s1002.rail, s1002.layout, 2e-3, -h).x(-1)) / (2 * h)
    assert slope == pytest.approx(first_order_shift(base, -1, 1.0), rel=1e-4)
    assert 3.5 < dz[1e-2] / dz[5e-3] < 4.5 and dz[1e-2] < 0.0  # ~ psi^2 (4), the centre drops


def test_yaw_gravitational_stiffness_of_the_cone():
    """2 W dz/psi^2 of the trace-line solution = -W a gamma (1 - r0 gamma / a), the value derived
    for the exact cone model (docs/linkage.md); the models' 2-D tables lack this term."""
    w = load_case("suspended_wheelset_exact").wheelset
    layout = TrackLayout(r0=w.r_0, rail_origin=w.a, wheel_origin=w.a, rail_inclination=0.0)
    psi = 2e-3
    c = yawed_contact(conical_wheel(w.gamma), knife_edge_rail(), layout, 0.0, psi).contact
    k = 2.0 * (c.z - w.r_0) / psi ** 2        # dz/dpsi^2 * 2, per unit weight
    assert k == pytest.approx(-w.a * w.gamma * (1.0 - w.r_0 * w.gamma / w.a), rel=1e-3)


def test_bad_yaw_is_refused(s1002):
    for psi in (math.nan, 0.3):
        with pytest.raises(ValueError, match="psi"):
            YawedProfileContact(s1002.wheel, s1002.rail, s1002.layout, psi)
