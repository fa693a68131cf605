"""Exudyn wheelset with the tabulated 2-D profile contact (exudyn_models.profile_contact).

References: the Exudyn cone/knife-edge model (a different contact code path: the closed-form
3-D cone tangency) for a cone table, and the native DeNOC model on the same S1002/UIC60
tables (critical speed).
"""

from __future__ import annotations

import numpy as np
import pytest

from railcore.case_file import load_case
from railcore.critical_speed import find_critical_speeds
from railcore.errors import ModelError
from railcore.geometry.profile_contact import contact_table
from railcore.profiles import TrackLayout, conical_wheel, knife_edge_rail

import exudyn_models.wheelset as ew
from exudyn_models.profile_contact import TableContact, TableRangeError, table_for_case


@pytest.fixture(scope="module")
def cone():
    case = load_case("suspended_wheelset_exact")
    w = case.wheelset
    layout = TrackLayout(r0=w.r_0, wheel_origin=w.a, rail_origin=w.a, rail_height=0.0, rail_inclination=0.0)
    table = contact_table(conical_wheel(w.gamma), knife_edge_rail(), layout, np.linspace(-0.01, 0.01, 201))
    return case, TableContact(table)


@pytest.fixture(scope="module")
def s1002():
    case = load_case("s1002_uic60_wheelset")
    return case, TableContact(table_for_case(case))


def _condensed(K, keep=(0, 1, 4), drop=(2, 3)):
    """Static condensation of the stiff contact coordinates (z, phi): the stiffness on (x, y, psi)."""
    i, c = np.ix_(keep, keep), np.ix_(drop, drop)
    return K[i] - K[np.ix_(keep, drop)] @ np.linalg.solve(K[c], K[np.ix_(drop, keep)])


def test_check_case_gate_and_profile_entry_points(s1002):
    case, _ = s1002
    with pytest.raises(ModelError, match="allow_profiles=True"):
        ew.check_case(case)
    ew.check_case(case, allow_profiles=True)
    model = ew.build_wheelset(case, 40.0)
    assert model.table is not None
    with pytest.raises(ModelError, match="symbolic"):
        ew.build_wheelset(case, 40.0, user_functions="symbolic")


def test_centred_rolling_radius_spin_and_reference_height(s1002):
    case, tab = s1002
    prof = case.wheelset.profile
    model = ew.build_wheelset(case, 40.0)
    assert model.rolling_radius == pytest.approx(prof.rolling_radius, rel=1e-12)
    assert model.Omega == pytest.approx(40.0 / prof.rolling_radius, rel=1e-12)
    assert model.z_ref == pytest.approx(tab.z_centred, rel=1e-15)
    # rigid centred pose: zero gaps, no longitudinal creep (spin V / r_c), no lateral force
    left, right = model.sides(np.zeros(6), ew._spin_rates(model))
    assert abs(left.gap) < 1e-15 and abs(right.gap) < 1e-15
    # (zero gap: no load; evaluate the creepage with a tiny penetration)
    q = np.zeros(6); q[2] = -1e-9
    left, right = model.sides(q, ew._spin_rates(model))
    assert abs(left.xi_x) < 1e-8 and abs(right.xi_x) < 1e-8
    # the sides' gaps differ by the table's centred roll phi_t(0) = -4.3e-18 rad (the splines'
    # rounding) times the 0.75 m arm, 6.3e-18 m (measured; railcore.gauge_pose.side_gap keeps that
    # term, which the former copy of the law lost to rounding): 6.3e-9 of this 1e-9 m penetration
    assert abs(left.gap - right.gap) < 1e-17
    assert left.normal_force > 0 and left.normal_force == pytest.approx(right.normal_force, rel=2e-8)


def test_table_interpolation_keeps_the_jumps(s1002):
    _, tab = s1002
    t = tab.table
    for k in (0, 57, 100, 133, len(t.y) - 1):
        v = tab.values(t.y[k])
        assert v[0] == pytest.approx(t.z[k], abs=1e-14) and v[4] == pytest.approx(t.delta_l[k], abs=1e-12)
    flange = max(j.y for j in t.jumps)
    eps = 1e-7
    assert np.degrees(tab.value(flange + eps, "delta_l") - tab.value(flange - eps, "delta_l")) > 20.0
    with pytest.raises(TableRangeError, match="outside the contact table"):
        tab.values(0.0101)


def test_gap_is_zero_on_the_rigid_poses_and_its_gradient_is_the_normal_wrench(s1002):
    case, tab = s1002
    model = ew.build_wheelset(case, 40.0, contact=ew.ContactSettings(d_n=0.0))
    qt = ew._spin_rates(model)
    for y in (0.0, 1.3e-3, -2.7e-3, 5.0e-3):
        z_t, phi_t = tab.rigid_pose(y)
        for x, psi in ((0.0, 0.0), (0.01, 0.004)):
            q = np.array([x, y, z_t - model.z_ref, phi_t, -psi, 0.0])
            assert max(abs(s.gap) for s in model.sides(q, qt)) < 1e-15   # yaw and x do not change it
        # first order: a small rigid-body displacement (dz, dphi) changes the gap by n . (dG + dphi e_x x r)
        q = np.array([0.0, y, z_t - model.z_ref, phi_t, 0.0, 0.0])
        dz, dphi = -2e-6, 1e-6
        q2 = q + np.array([0.0, 0.0, dz, dphi, 0.0, 0.0])
        for s0, s2 in zip(model.sides(q, qt), model.sides(q2, qt)):
            r = s0.point - np.array([0.0, y, z_t])
            expected = s0.normal @ (np.array([0.0, 0.0, dz]) + dphi * np.cross([1.0, 0.0, 0.0], r))
            assert s2.gap == pytest.approx(expected, rel=1e-5)


def test_cone_table_reproduces_the_cone_model_except_the_yaw_gravitational_stiffness(cone):
    case, tab = cone
    w = case.wheelset
    assert tab.rolling_radius == pytest.approx(w.r_0, rel=1e-12) and tab.z_centred == pytest.approx(w.r_0, rel=1e-12)
    contact = ew.ContactSettings(k_n=4e10)
    la = ew.linearize(case, 50.0, contact)
    lb = ew.linearize(case, 50.0, contact, table=tab)
    np.testing.assert_array_equal(lb.M, la.M)
    np.testing.assert_allclose(lb.C, la.C, rtol=1e-6, atol=1e-6 * np.abs(la.C).max())
    # the exact 3-D cone has the yaw gravitational stiffness W z_psipsi = -W gamma (a - r0 gamma);
    # the 2-D tables do not (measured ratio 0.9979 in the full and in the condensed stiffness)
    yaw_gravity = w.W * w.gamma * (w.a - w.r_0 * w.gamma)
    dK = lb.K - la.K
    assert dK[4, 4] == pytest.approx(yaw_gravity, rel=5e-3)
    dKc = _condensed(lb.K) - _condensed(la.K)
    assert dKc[2, 2] == pytest.approx(yaw_gravity, rel=5e-3)
    # everything else: the O(1/k_n) elastic differences of the two gap functions (measured < 3.3e-5 of
    # each row's largest entry)
    dK[4, 4] = 0.0
    row_scale = np.abs(la.K).max(axis=1, keepdims=True)
    assert np.all(np.abs(dK) <= 1e-4 * row_scale)
    dKc[2, 2] = 0.0
    assert np.all(np.abs(dKc) <= 1e-4 * np.abs(_condensed(la.K)).max(axis=1, keepdims=True))


@pytest.fixture(scope="module")
def native_critical_speed(s1002):
    from native_model.wheelset.linearization import speed_family

    return find_critical_speeds(speed_family(s1002[0]), 5.0, 150.0).critical_speed.speed


def test_s1002_critical_speed_matches_the_native_tabulated_model(s1002, native_critical_speed):
    case, tab = s1002
    assert native_critical_speed == pytest.approx(67.7348, abs=1e-4)
    speeds = {}
    for k_n in (1e10, 4e10):
        fam = ew.ExudynSpeedFamily(case, ew.ContactSettings(k_n=k_n), table=tab)
        speeds[k_n] = find_critical_speeds(fam, 5.0, 150.0).critical_speed.speed
    err = {k: v / native_critical_speed - 1.0 for k, v in speeds.items()}
    # measured: +3.09e-5 at 1e10, +2.4e-6 at 4e10 N/m; the 1/k_n extrapolation -7.2e-6
    assert abs(err[4e10]) < 1e-4 < 1e-3
    assert abs(err[4e10]) < abs(err[1e10])
    v_inf = (4.0 * speeds[4e10] - speeds[1e10]) / 3.0
    assert abs(v_inf / native_critical_speed - 1.0) < 3e-5


def test_s1002_short_simulation_stays_in_contact(s1002):
    case, tab = s1002
    res = ew.simulate(case, 60.0, 1e-3, 0.3, table=tab)
    assert res.stats["contact"] == "tabulated" and res.stats["spin_rate_error"] < 1e-9
    assert np.all(np.isfinite(res.y)) and np.min(res.y) < -2.1e-4   # crossed the tread jumps at +-0.21 mm
    model = ew.build_wheelset(case, 60.0, table=tab)
    qt = ew._spin_rates(model)
    gaps = np.array([[s.gap for s in model.sides(np.array([x, y, z - model.z_ref, phi, -psi, 0.0]), qt)]
                     for x, y, z, phi, psi in zip(res.x, res.y, res.z, res.phi, res.psi)])
    assert np.all(gaps < -3e-6)   # both wheels loaded throughout (static penetration 6.7e-6 m)
