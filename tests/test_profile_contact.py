"""2-D contact-point search with profiles (railcore.geometry.profile_contact).

Checks: the cone on a knife edge against the exact 3-D solution of
railcore.geometry.cone_knife_edge; circular-arc wheel on circular-arc rail
against the closed-form four-bar solution (contact on the line of centres) and
its roll centre; left/right symmetry; the S1002/UIC60 1:40 benchmark pair
(tread contact at y = 0, jumps, flange contact); caching.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from scipy.optimize import fsolve

from railcore.geometry.cone_knife_edge import cone_rail_contact, roll_centre_from_normals
from railcore.geometry.profile_contact import (
    ProfileContact, clear_contact_cache, contact_table, wheelset_contact)
from railcore.profiles import (
    TrackLayout, circular_arc_rail, circular_arc_wheel, conical_wheel, knife_edge_rail,
    manchester_benchmark_profiles)


def _rot_x(phi):
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


# ------------------------------------------------------------------------------------------------
# Cone on knife edge
# ------------------------------------------------------------------------------------------------

R0, A, GAMMA = 0.45, 0.75, 0.05
CONE_LAYOUT = TrackLayout(r0=R0, wheel_origin=A, rail_origin=A, rail_height=0.0, rail_inclination=0.0)


def _cone_exact(y):
    """Roll, centre height and rolling radii from cone_rail_contact (both gaps zero)."""
    def gaps(x):
        phi, z = x
        G, R = np.array([0.0, y, z]), _rot_x(phi)
        return [cone_rail_contact(G, R, s, R0, A, GAMMA).gap for s in (1, -1)]
    phi, z = fsolve(gaps, [1.031 * GAMMA * y / A, R0 + 1.048 * GAMMA * y * y / A], xtol=1e-12)
    G, R = np.array([0.0, y, z]), _rot_x(phi)
    radii = []
    for s in (1, -1):
        X = R.T @ (cone_rail_contact(G, R, s, R0, A, GAMMA).point - G)   # wheelset coordinates
        radii.append(R0 + GAMMA * (A - s * X[1]))
    assert max(abs(g) for g in gaps([phi, z])) < 1e-14
    return phi, z, radii


@pytest.mark.parametrize("y", [0.0, 1e-3, -3e-3, 8e-3, 0.02])
def test_cone_on_knife_edge_matches_exact_3d_geometry(y):
    c = wheelset_contact(conical_wheel(GAMMA), knife_edge_rail(), CONE_LAYOUT, y)
    phi, z, (r_l, r_r) = _cone_exact(y)
    assert c.phi == pytest.approx(phi, abs=1e-9)
    assert c.z == pytest.approx(z, abs=1e-9)
    assert c.left.r == pytest.approx(r_l, abs=1e-9)
    assert c.right.r == pytest.approx(r_r, abs=1e-9)
    # the contact is on the knife edges
    assert c.left.rail_point == pytest.approx([A, 0.0], abs=1e-12)
    assert c.right.rail_point == pytest.approx([-A, 0.0], abs=1e-12)
    # contact angle to the track = cone angle + roll; to the axle = cone angle
    assert c.left.delta_wheel == pytest.approx(math.atan(GAMMA), abs=1e-12)
    assert c.left.delta == pytest.approx(math.atan(GAMMA) + c.phi, abs=1e-12)
    assert c.right.delta == pytest.approx(math.atan(GAMMA) - c.phi, abs=1e-12)
    assert c.left.kappa_wheel == pytest.approx(0.0, abs=1e-9)
    assert math.isinf(c.left.kappa_rail)
    assert c.left.kappa_wheel_rolling == pytest.approx(math.cos(math.atan(GAMMA)) / c.left.r, rel=1e-12)


def test_cone_rolling_radii_first_order():
    """r = r0 +- gamma*y to first order; the exact linear factor is 1/(1 - r0 gamma/a) (docs/references.md)."""
    pc = ProfileContact(conical_wheel(GAMMA), knife_edge_rail(), CONE_LAYOUT)
    y = 1e-5
    c = pc.solve(y)
    assert c.left.r - R0 == pytest.approx(GAMMA * y, rel=0.04)
    assert R0 - c.right.r == pytest.approx(GAMMA * y, rel=0.04)
    factor = 1.0 / (1.0 - R0 * GAMMA / A)
    assert c.delta_r / (2 * GAMMA * y) == pytest.approx(factor, rel=1e-6)
    assert c.phi / (GAMMA * y / A) == pytest.approx(1.031, abs=5e-4)         # docs/references.md
    # centre height h = r0 + 1.048 gamma y^2 / a (docs/references.md)
    y = 1e-3
    assert (pc.solve(y).z - R0) / (GAMMA * y * y / A) == pytest.approx(1.048, abs=2e-3)


# ------------------------------------------------------------------------------------------------
# Circular arcs: closed form
# ------------------------------------------------------------------------------------------------

def _arc_closed_form(Rw, Rr, alpha, d, e, r0, phi):
    """Exact pose of a wheelset with arc treads on arc rails at roll angle phi.

    Wheel arc (signed radius Rw, Hertz sign) centre in the wheel profile frame
    (-Rw sin a, Rw cos a); rail arc centre in the rail frame (Rr sin a, -Rr cos a).
    At a contact P with unit normal n (rail -> wheel): P = C_r + Rr n and
    C_w = P + Rw n, so C_w - C_r = (Rr + Rw) n: the contact lies on the line of
    centres at Rr from the rail centre. The wheel centres are a rigid bar on the
    wheelset, the rail centres are fixed: a four-bar linkage. For a given roll
    the bar B = C_wL - C_wR is known, n_L - n_R = (B - (C_rL - C_rR))/(Rr + Rw) = w,
    and two unit vectors with a given difference are n = m +- w/2 with m normal
    to w, |m|^2 = 1 - |w|^2/4 (pointing up). Returns centre (y, z), n_L, n_R,
    contact points P_L, P_R (track (Y, Z)).
    """
    lam = Rr + Rw
    eta, zeta = d - Rw * math.sin(alpha), Rw * math.cos(alpha) - r0
    CrL = np.array([e + Rr * math.sin(alpha), -Rr * math.cos(alpha)])
    CrR = np.array([-CrL[0], CrL[1]])
    c, s = math.cos(phi), math.sin(phi)
    offL = np.array([eta * c - zeta * s, eta * s + zeta * c])
    offR = np.array([-eta * c - zeta * s, -eta * s + zeta * c])
    w = ((offL - offR) - (CrL - CrR)) / lam
    nw = np.linalg.norm(w)
    if nw == 0.0:
        m = np.array([0.0, 1.0])
    else:
        perp = np.array([-w[1], w[0]]) / nw
        m = (perp if perp[1] > 0 else -perp) * math.sqrt(1.0 - nw * nw / 4.0)
    nL, nR = m + w / 2, m - w / 2
    centre = CrL + lam * nL - offL
    return centre, nL, nR, CrL + Rr * nL, CrR + Rr * nR


ARC_CASES = [
    # (wheel radius, rail radius, tread angle, roll angles): concave (worn-like) and convex tread
    (-0.5, 0.3, math.atan(0.05), [0.0, 2e-4, -5e-4, 1e-3]),
    (0.4, 0.3, math.atan(0.025), [0.0, 2e-4, -4e-4, 6e-4]),
]


@pytest.mark.parametrize("Rw, Rr, alpha, phis", ARC_CASES)
def test_circular_arcs_match_closed_form(Rw, Rr, alpha, phis):
    d = e = 0.75
    r0 = 0.46
    layout = TrackLayout(r0=r0, wheel_origin=d, rail_origin=e, rail_height=0.0, rail_inclination=0.0)
    pc = ProfileContact(circular_arc_wheel(Rw, angle=alpha), circular_arc_rail(Rr, angle=alpha, half_width=0.04),
                        layout)
    for phi in phis:
        centre, nL, nR, PL, PR = _arc_closed_form(Rw, Rr, alpha, d, e, r0, phi)
        c = pc.solve(centre[0])
        assert not (c.left.edge or c.right.edge)
        assert c.phi == pytest.approx(phi, abs=1e-9)
        assert c.z == pytest.approx(centre[1], abs=1e-9)
        assert c.left.delta == pytest.approx(math.atan2(-nL[0], nL[1]), abs=1e-9)
        assert c.right.delta == pytest.approx(math.atan2(nR[0], nR[1]), abs=1e-9)
        assert c.left.normal == pytest.approx(nL, abs=1e-9)
        assert c.right.normal == pytest.approx(nR, abs=1e-9)
        for sc, P in ((c.left, PL), (c.right, PR)):
            assert sc.rail_point == pytest.approx(P, abs=1e-9)
            assert sc.wheel_point == pytest.approx(P, abs=1e-9)
            assert sc.kappa_wheel == pytest.approx(1.0 / Rw, rel=1e-6)
            assert sc.kappa_rail == pytest.approx(1.0 / Rr, rel=1e-6)
            assert not sc.two_point


@pytest.mark.parametrize("Rw, Rr, alpha, phis", ARC_CASES)
def test_roll_rate_from_roll_centre(Rw, Rr, alpha, phis):
    """d phi/dy = -1/(z - Z_rc): the wheelset turns about the intersection of the contact normals."""
    layout = TrackLayout(r0=0.46, wheel_origin=0.75, rail_origin=0.75, rail_height=0.0, rail_inclination=0.0)
    pc = ProfileContact(circular_arc_wheel(Rw, angle=alpha), circular_arc_rail(Rr, angle=alpha, half_width=0.04),
                        layout)
    for y in (0.0, 2e-3):
        c = pc.solve(y)
        rc = roll_centre_from_normals(np.r_[0.0, c.left.rail_point], np.r_[0.0, c.left.normal],
                                      np.r_[0.0, c.right.rail_point], np.r_[0.0, c.right.normal])
        h = 1e-6
        rate = (pc.solve(y + h).phi - pc.solve(y - h).phi) / (2 * h)
        assert rate == pytest.approx(-1.0 / (c.z - rc[1]), rel=1e-5)


# ------------------------------------------------------------------------------------------------
# Symmetry
# ------------------------------------------------------------------------------------------------

def test_left_right_symmetry_s1002():
    wheel, rail = manchester_benchmark_profiles()
    ys = np.array([0.5e-3, 2e-3, 4.5e-3, 6e-3, 7e-3])
    t_pos = contact_table(wheel, rail, TrackLayout(), ys, cache=False)
    t_neg = contact_table(wheel, rail, TrackLayout(), -ys, cache=False)
    assert t_pos.phi == pytest.approx(-t_neg.phi, abs=1e-12)
    assert t_pos.z == pytest.approx(t_neg.z, abs=1e-12)
    assert t_pos.r_l == pytest.approx(t_neg.r_r, abs=1e-12)
    assert t_pos.delta_l == pytest.approx(t_neg.delta_r, abs=1e-10)
    assert t_pos.u_l == pytest.approx(t_neg.u_r, abs=1e-10)
    assert t_pos.Y_l == pytest.approx(-t_neg.Y_r, abs=1e-12)
    assert t_pos.delta_r_diff == pytest.approx(-t_neg.delta_r_diff, abs=1e-12)


def test_centred_wheelset_is_symmetric():
    wheel, rail = manchester_benchmark_profiles()
    c = wheelset_contact(wheel, rail, TrackLayout(), 0.0)
    assert c.phi == pytest.approx(0.0, abs=1e-15)
    assert c.delta_r == pytest.approx(0.0, abs=1e-15)
    assert c.left.delta == pytest.approx(c.right.delta, abs=1e-14)


# ------------------------------------------------------------------------------------------------
# S1002 on UIC60 1:40, gauge 1435, flange back 1360, r0 0.46 (Manchester benchmark case A)
# ------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def s1002_table():
    wheel, rail = manchester_benchmark_profiles()
    return contact_table(wheel, rail, TrackLayout(), np.linspace(-0.01, 0.01, 201))


def test_s1002_tread_contact_at_centre(s1002_table):
    t = s1002_table
    i0 = int(np.argmin(abs(t.y)))
    delta0 = math.degrees(t.delta_l[i0])
    # measured: 1.39 deg, contact 3.25 mm outwards of the tape circle, r = 459.906 mm
    assert 0.5 < delta0 < 3.0
    assert t.u_l[i0] == pytest.approx(3.25e-3, abs=0.05e-3)
    assert t.r_l[i0] == pytest.approx(0.459906, abs=2e-6)
    # two nearly equal minima at y = 0 (the contact jumps at |y| = 0.21 mm): reported as two-point
    assert t.two_point_l[i0] and t.two_point_r[i0]
    assert t.gap2_l[i0] < 2e-5


def test_s1002_flange_contact_and_jumps(s1002_table):
    t = s1002_table
    left = sorted(t.jumps_of(+1), key=lambda j: j.y)
    right = sorted(t.jumps_of(-1), key=lambda j: -j.y)
    assert len(left) == len(right) == 3
    for jl, jr in zip(left, right):
        assert jl.y == pytest.approx(-jr.y, abs=2e-9)
        assert jl.y_after - jl.y_before < 2e-9
    # tread jump near the centre, flange-root jump, then the jump onto the flange
    assert left[0].y == pytest.approx(0.2094e-3, abs=0.01e-3)
    assert left[1].y == pytest.approx(4.8485e-3, abs=0.01e-3)
    flange = left[2]
    assert flange.y == pytest.approx(6.2518e-3, abs=0.01e-3)
    assert math.degrees(flange.after.delta) > 60.0
    assert math.degrees(flange.before.delta) < 50.0
    # flange contact (> 60 deg) first reached in the table just after that jump
    y_flange = t.first(np.degrees(t.delta_l) > 60.0)
    assert 6.25e-3 < y_flange < 6.4e-3
    # the arrays are not smoothed across the jump: Delta r steps by > 5 mm within one 0.1 mm table step
    k = int(np.searchsorted(t.y, flange.y))
    assert t.delta_r_diff[k] - t.delta_r_diff[k - 1] > 0.005
    assert flange.after.r - flange.before.r > 0.004
    # no contact at the end of a searched range anywhere
    assert not any(c.left.edge or c.right.edge for c in t.contacts)


def test_s1002_gauge_placement():
    wheel, rail = manchester_benchmark_profiles()
    pc = ProfileContact(wheel, rail, TrackLayout())
    assert pc.rail.gauge_point[0] == pytest.approx(0.7175, abs=1e-12)
    assert pc.rail.gauge_point[1] == pytest.approx(-0.014, abs=1e-12)
    assert pc.rail.rotation == 0.0                      # file already canted 1:40
    assert pc.wheel.offset - 0.070 == pytest.approx(0.680, abs=1e-15)   # flange backs 1360 apart


# ------------------------------------------------------------------------------------------------
# Caching and runtime
# ------------------------------------------------------------------------------------------------

def test_contact_table_is_cached_and_read_only():
    clear_contact_cache()
    wheel, rail = manchester_benchmark_profiles()
    ys = np.linspace(0.0, 0.004, 5)
    t1 = contact_table(wheel, rail, TrackLayout(), ys)
    wheel2, rail2 = manchester_benchmark_profiles()        # new objects, same contents
    t2 = contact_table(wheel2, rail2, TrackLayout(), ys)
    assert t2 is t1
    t3 = contact_table(wheel, rail, TrackLayout(gauge=1.437), ys)
    assert t3 is not t1
    with pytest.raises(ValueError):
        t1.r_l[0] = 0.0


def test_table_runtime(s1002_table):
    wheel, rail = manchester_benchmark_profiles()
    t0 = time.perf_counter()
    contact_table(wheel, rail, TrackLayout(), np.linspace(-0.01, 0.01, 201), cache=False)
    elapsed = time.perf_counter() - t0
    print(f"201-entry S1002/UIC60 table: {elapsed:.2f} s")
    assert elapsed < 30.0
