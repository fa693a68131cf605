"""The exact cone-on-knife-edge linkage: geometry, mechanism synthesis, linearization.

Independent references: a brute-force minimisation of the tread-rail distance,
finite differences of the nonlinear model (loose tolerances, stated), the
numbers in docs/references.md ('Cones on knife edges: project reference values'),
and the closed-form links of the centred conical wheelset.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from native_model.wheelset.equations_of_motion import mechanism_state, residual, wheelset_model
from native_model.wheelset.linearization import linearize
from native_model.wheelset.mechanism import PHI, Z, rot_x, rot_z
from native_model.wheelset.roll_centre import conical_links, roll_centre_from_mechanism, virtual_links
from native_model.wheelset.static import centred_run
from railcore.case_file import case_from_mapping, load_case
from railcore.geometry.cone_knife_edge import cone_rail_contact


def exact_case(r0=0.45, a=0.75, gamma=0.05, W=100e3, I_y=0.0, f12=0.0, f22=0.0, kx=0.5e6, ky=1e6):
    return case_from_mapping({
        "case": {"name": "e", "model": "suspended_wheelset", "kinematics": "exact"},
        "wheelset": {"m_w": 1200.0, "I_x_w": 700.0, "I_y_w": I_y, "I_z_w": 700.0, "r_0": r0, "a": a,
                     "W": W, "profile": "conical", "gamma": gamma},
        "creep": {"f11": 5e6, "f12": f12, "f22": f22, "f33": 6e6},
        "primary": {"k_x_p": kx, "k_y_p": ky, "c_x_p": 0.0, "c_y_p": 0.0, "d_p": 1.0},
        "speed": {"V_min": 5.0, "V_max": 150.0},
    })


@pytest.mark.parametrize("pose", [(0.0, 0.0), (0.004, 0.0), (-0.006, 0.003), (0.002, -0.01)])
def test_contact_gap_matches_brute_force_minimum(pose):
    # The closed-form stationary point (cone_knife_edge eq. C3) against scipy's
    # bounded scalar minimisation of the same distance along the rail, tol 1e-12 m.
    y, psi = pose
    r0, a, g = 0.45, 0.75, 0.15
    G = np.array([0.01, y, r0 + 0.0007])
    R = rot_z(psi) @ rot_x(0.002)
    for side in (1, -1):
        c = cone_rail_contact(G, R, side, r0, a, g)

        def d(t):
            X = R.T @ (np.array([t, side * a, 0.0]) - G)
            return (math.hypot(X[0], X[2]) + side * g * X[1] - r0 - g * a) / math.sqrt(1 + g * g)

        best = minimize_scalar(d, bounds=(-0.2, 0.2), method="bounded", options={"xatol": 1e-12})
        assert c.gap == pytest.approx(best.fun, abs=1e-12)
        assert c.point[0] == pytest.approx(best.x, abs=1e-6)
        assert np.dot(c.normal, c.normal) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("y,psi", [(0.003, 0.0), (-0.005, 0.004), (0.008, -0.006)])
def test_manifold_keeps_both_wheels_on_the_rails(y, psi):
    model = wheelset_model(exact_case())
    st = mechanism_state(model, np.array([0.0, y, psi]), np.zeros(3), 30.0)
    R = rot_z(st.theta[3]) @ rot_x(st.theta[PHI])
    for side in (1, -1):
        gap = cone_rail_contact(st.theta[:3], R, side, 0.45, 0.75, 0.05).gap
        assert abs(gap) < 1e-13


def test_coupling_is_the_derivative_of_the_manifold():
    # S from the DeNOC body Jacobian and the contact normals, against central
    # differences of the Newton solution (h = 1e-6: truncation ~1e-12, rounding
    # ~1e-10 relative), tolerance 1e-7.
    model = wheelset_model(exact_case())
    q0 = np.array([0.0, 0.004, 0.003])
    S = mechanism_state(model, q0, np.zeros(3), 30.0).S
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        zp, pp = model.kinematics.dependent(q0 + e)
        zm, pm = model.kinematics.dependent(q0 - e)
        assert S[Z, k] == pytest.approx((zp - zm) / (2 * h), abs=1e-7)
        assert S[PHI, k] == pytest.approx((pp - pm) / (2 * h), abs=1e-7)


@pytest.mark.parametrize("y", [0.001, 0.004, -0.007])
def test_roll_centre_is_intersection_of_contact_normals(y):
    model = wheelset_model(exact_case())
    from_normals = virtual_links(model, y).roll_centre
    from_velocity_map = roll_centre_from_mechanism(model, y)
    np.testing.assert_allclose(from_velocity_map, from_normals, rtol=1e-9, atol=1e-9)


def test_centred_links_have_closed_form():
    model = wheelset_model(exact_case(gamma=0.12))
    got = virtual_links(model, 0.0)
    want = conical_links(0.45, 0.75, 0.12)
    np.testing.assert_allclose([got.l_1z, got.l_2z, got.l_3z], [want.l_1z, want.l_2z, want.l_3z], rtol=1e-12)


def test_exact_geometry_matches_reference_numbers():
    # docs/references.md, cones on knife edges (a = 0.75, r0 = 0.45, gamma = 0.05):
    # phi = 1.031 gamma y / a, h = r0 + 1.048 gamma y^2 / a, lateral gravitational stiffness
    # 2.10 W gamma / a;
    # quoted to 3-4 digits, so compared to half a unit of the last digit.
    case = exact_case()
    model = wheelset_model(case)
    g, a, r0, W = 0.05, 0.75, 0.45, case.wheelset.W
    st = mechanism_state(model, np.zeros(3), np.zeros(3), 30.0)
    assert st.S[PHI, 1] * a / g == pytest.approx(1.031, abs=5e-4)
    y = 1e-4
    z, _ = model.kinematics.dependent(np.array([0.0, y, 0.0]))
    assert (z - r0) * a / (g * y * y) == pytest.approx(1.048, abs=5e-4)
    lin = linearize(model, 30.0)
    k_grav = lin.K[1, 1] - 2 * case.primary.k_y_p
    assert k_grav / (W * g / a) == pytest.approx(2.10, abs=5e-3)
    # yaw gravitational stiffness 'about -W a gamma (1 - r0 gamma / a)': to 1 %
    k_yaw = lin.K[2, 2] - 2 * case.primary.k_x_p * case.primary.d_p ** 2
    assert k_yaw == pytest.approx(-W * a * g * (1 - r0 * g / a), rel=1e-2)
    # roll inertia adds I_x phi_y^2 to the lateral mass (docs/references.md: I_x gamma^2/(a - r0 gamma)^2)
    assert lin.M[1, 1] - case.wheelset.m_w == pytest.approx(700.0 * (g / (a - r0 * g)) ** 2, rel=2e-3)


def test_complex_step_agrees_with_finite_differences():
    # The complex-step K and C against central differences of the nonlinear residual
    # (h = 1e-6 m or rad; FD truncation and rounding limit agreement to ~1e-6 relative).
    case = exact_case(I_y=120.0, f12=2e4, f22=80.0)
    model = wheelset_model(case)
    V = 35.0
    lin = linearize(model, V)
    z = np.zeros(3)
    h = 1e-6
    K = np.zeros((3, 3))
    C = np.zeros((3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        K[:, k] = (residual(model, e, z, z, V) - residual(model, -e, z, z, V)) / (2 * h)
        C[:, k] = (residual(model, z, e, z, V) - residual(model, z, -e, z, V)) / (2 * h)
    np.testing.assert_allclose(lin.K, K, rtol=1e-6, atol=1e-6 * np.max(np.abs(K)))
    np.testing.assert_allclose(lin.C, C, rtol=1e-6, atol=1e-6 * np.max(np.abs(C)))


def test_gyroscopic_coupling_is_skew_and_proportional_to_spin():
    # The spinning rotor adds +-I_y Omega phi_y to C between y and psi (docs/references.md:
    # I_y V gamma / (r0 (a - r0 gamma)) reduced to (y, psi)); it is skew-symmetric.
    V = 40.0
    base = linearize(wheelset_model(exact_case(I_y=0.0)), V)
    spin = linearize(wheelset_model(exact_case(I_y=120.0)), V)
    G = spin.C - base.C
    np.testing.assert_allclose(G, -G.T, atol=1e-9 * np.max(np.abs(G)))
    r0, a, g = 0.45, 0.75, 0.05
    phi_y = mechanism_state(wheelset_model(exact_case()), np.zeros(3), np.zeros(3), V).S[PHI, 1]
    assert abs(G[1, 2]) == pytest.approx(120.0 * V / r0 * phi_y, rel=1e-9)
    assert abs(G[1, 2]) == pytest.approx(120.0 * V * g / (r0 * (a - r0 * g)), rel=2e-3)


def test_static_normal_loads_balance_the_axle_load():
    # Without spin creep the contact reactions are W / (2 cos delta0) each.
    case = exact_case(gamma=0.2)
    run = centred_run(wheelset_model(case), 30.0)
    want = case.wheelset.W / (2 * math.cos(math.atan(0.2)))
    assert run.normal_loads == pytest.approx((want, want), rel=1e-12)
    assert run.residual < 1e-9 * case.wheelset.W
    assert run.height == pytest.approx(0.45, abs=1e-15)


def test_spin_creep_preload_needs_spin_torque_and_unloads_nothing_asymmetrically():
    case = load_case("suspended_wheelset_exact")
    run = centred_run(wheelset_model(case), 50.0)
    left, right = run.normal_loads
    assert left == pytest.approx(right, rel=1e-12)
    assert run.residual < 1e-9 * case.wheelset.W
    # the spin moments -f22 phi_sp tilted by +-delta0 give a net moment about the axle
    c = case.creep.coefficients
    d0 = math.atan(case.wheelset.gamma)
    phi_sp = math.sin(d0) / case.wheelset.r_0
    assert abs(run.spin_torque) == pytest.approx(2 * c.f22 * phi_sp * math.sin(d0), rel=1e-6)
