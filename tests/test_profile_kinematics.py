"""The instantaneous linkage on tabulated profile contact (contact triangle).

Independent references: the exact 3-D cone/knife-edge linkage (a different
geometry code path: closed-form tangency instead of the 2-D profile search),
and the derivatives of the tabulated roll and height (the contact triangle must
give the same velocity map).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from native_model.wheelset.equations_of_motion import WheelsetModel, wheelset_model
from native_model.wheelset.linearization import linearize
from native_model.wheelset.mechanism import PHI, Z, wheelset_chain
from native_model.wheelset.profile_kinematics import TabulatedProfileKinematics, refined_contact_table
from railcore.case_file import load_case
from railcore.geometry.profile_contact import contact_table
from railcore.profiles import TrackLayout, conical_wheel, knife_edge_rail, manchester_benchmark_profiles


def _tabulated_model(case, table):
    kin = TabulatedProfileKinematics(table)
    return WheelsetModel(case=case, chain=wheelset_chain(case.wheelset), kinematics=kin,
                         z_ref=float(kin.dependent(np.zeros(3))[0]))


@pytest.fixture(scope="module")
def cone():
    # no spin creep (f12 = f22 = 0): then the only 3-D yaw effect the tables lack is W z_psipsi
    case = load_case("suspended_wheelset_textbook").with_kinematics("exact")
    case = dataclasses.replace(case, wheelset=dataclasses.replace(
        case.wheelset, profile=dataclasses.replace(case.wheelset.profile, gamma=0.2)))
    w = case.wheelset
    layout = TrackLayout(r0=w.r_0, wheel_origin=w.a, rail_origin=w.a, rail_height=0.0, rail_inclination=0.0)
    table = contact_table(conical_wheel(w.gamma), knife_edge_rail(), layout, np.linspace(-0.01, 0.01, 201))
    return case, _tabulated_model(case, table)


def test_cone_tables_reproduce_the_exact_linkage(cone):
    case, tab = cone
    exact = wheelset_model(case)
    for y in (0.0, 0.0031, -0.0077):
        q = np.array([0.0, y, 0.0])
        np.testing.assert_allclose(tab.kinematics.dependent(q), exact.kinematics.dependent(q), atol=1e-12)
    la, lb = linearize(exact, 60.0), linearize(tab, 60.0)
    # mass and damping: identical to rounding (spline error of the smooth cone tables ~1e-13)
    np.testing.assert_allclose(lb.M, la.M, rtol=1e-9, atol=1e-9 * np.abs(la.M).max())
    np.testing.assert_allclose(lb.C, la.C, rtol=1e-8, atol=1e-8 * np.abs(la.C).max())
    # stiffness: identical except the yaw gravitational stiffness W z_psipsi, which 2-D tables do not
    # have (exact cone: z_psipsi = -gamma (a - r0 gamma), docs/linearization.md)
    w = case.wheelset
    dK = lb.K - la.K
    yaw_gravity = -w.W * w.gamma * (w.a - w.r_0 * w.gamma)
    assert dK[2, 2] == pytest.approx(-yaw_gravity, rel=5e-3)
    dK[2, 2] = 0.0
    assert np.max(np.abs(dK)) < 1e-8 * np.abs(la.K).max()


@pytest.fixture(scope="module")
def s1002():
    wheel, rail = manchester_benchmark_profiles()
    return TabulatedProfileKinematics(refined_contact_table(wheel, rail, TrackLayout(), np.linspace(-0.01, 0.01, 201)))


@pytest.mark.parametrize("y", [0.0, 0.001, 0.003, -0.002, 0.0055])
def test_contact_triangle_gives_the_derivative_of_the_tables(s1002, y):
    # (P1) from the normals vs the spline derivative of the tabulated z(y), phi(y): two
    # computations of one velocity map; they agree to the table's discretisation (~1e-5 rel.)
    q = np.array([0.0, y, 0.0])
    z, phi = s1002.dependent(q)
    S = s1002.coupling(q, np.array([0.0, y, z, 0.0, phi, 0.0]), None)
    assert S[PHI, 1] == pytest.approx(s1002._at(y, "phi", 1), rel=1e-4)
    assert S[Z, 1] == pytest.approx(s1002._at(y, "z", 1), rel=1e-4, abs=1e-9)


def test_jumps_split_the_interpolation_and_stay_discontinuities(s1002):
    jumps = sorted(j.y for j in s1002.table.jumps)
    assert len(s1002.segments) == len(set(jumps)) + 1
    flange = max(jumps)
    assert flange == pytest.approx(6.25e-3, abs=0.05e-3)
    eps = 1e-7
    d_before, d_after = s1002._at(flange - eps, "delta_l"), s1002._at(flange + eps, "delta_l")
    assert np.degrees(d_after - d_before) > 20.0  # the contact jumps onto the flange
    z_before, z_after = s1002._at(flange - eps, "z"), s1002._at(flange + eps, "z")
    # the wheelset itself does not jump: z changes only by its (steep, on the flange) slope
    slope = abs(s1002._at(flange - eps, "z", 1)) + abs(s1002._at(flange + eps, "z", 1))
    assert abs(z_after - z_before) <= 2 * eps * slope + 1e-9
    with pytest.raises(RuntimeError, match="outside the contact table"):
        s1002.dependent(np.array([0.0, 0.0101, 0.0]))


def test_roll_centre_moves_as_the_wheelset_hunts(s1002):
    centred, shifted = s1002.roll_centre(0.0), s1002.roll_centre(0.003)
    assert abs(centred[0]) < 1e-9 and centred[1] > 10.0  # above the track centre when centred
    assert shifted[1] < 0.6 * centred[1] and shifted[0] < -0.1  # lower and to the other side


def test_memo_tells_a_complex_step_from_the_real_point(s1002):
    # a complex step along a zero rate asks for y + 0j, equal to (and hashed as) the real y: the
    # remembered values must keep their type both ways (a complex entry answering a real call made
    # the vehicle's reference run fail to cast complex to float)
    y = 1.234e-3
    complex_first = s1002._values(complex(y, 0.0), 1)
    real_after = s1002._values(y, 1)
    assert np.iscomplexobj(complex_first) and not np.iscomplexobj(real_after)
    assert np.allclose(np.real(complex_first), real_after, rtol=0.0, atol=0.0)
    real_first = s1002._values(2.0 * y, 0)
    assert np.iscomplexobj(s1002._values(complex(2.0 * y, 0.0), 0)) and not np.iscomplexobj(real_first)
