"""Tests of railcore.contact.hertz.

Reference values: docs/references.md, Hertz (m, n at theta = 30, 60, 90 deg, given
there to 3 decimals, hence compared with abs tolerance 1e-3; sphere on flat).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.special import ellipe, ellipk

from railcore.contact import (
    ElasticMaterials,
    HertzContact,
    hertz_axis_ratio,
    hertz_coefficients,
    hertz_contact,
    principal_curvature_sums,
)

STEEL = ElasticMaterials.equal(210e9, 0.3)


# --- m_e, n_e -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "theta_deg, m_ref, n_ref",
    [(30.0, 2.731, 0.493), (60.0, 1.486, 0.717), (90.0, 1.0, 1.0)],
)
def test_hertz_coefficients_reference_values(theta_deg, m_ref, n_ref):
    # docs/references.md gives 3 decimals: compare to abs 1e-3 (half a unit of the last digit is
    # 5e-4; 1e-3 allows for the reference's own rounding).
    m, n = hertz_coefficients(math.radians(theta_deg))
    assert m == pytest.approx(m_ref, abs=1e-3)
    assert n == pytest.approx(n_ref, abs=1e-3)


def test_hertz_circle_exact():
    assert hertz_coefficients(math.pi / 2) == (1.0, 1.0)


def _quad_K_E(m):
    K = quad(lambda t: 1.0 / math.sqrt(1.0 - m * math.sin(t) ** 2), 0.0, math.pi / 2, epsabs=0.0, epsrel=1e-13, limit=200)[0]
    E = quad(lambda t: math.sqrt(1.0 - m * math.sin(t) ** 2), 0.0, math.pi / 2, epsabs=0.0, epsrel=1e-13, limit=200)[0]
    return K, E


@pytest.mark.parametrize("theta_deg", [5.0, 20.0, 30.0, 45.0, 60.0, 75.0, 85.0])
def test_solution_satisfies_hertz_equation_with_independent_integrals(theta_deg):
    """The solved axis ratio satisfies cos(theta) = (B-A)/(A+B) with K, E from quadrature of
    their definitions (independent of scipy.special and of the Carlson R_D form used inside)."""
    theta = math.radians(theta_deg)
    m_e, n_e = hertz_coefficients(theta)
    g = n_e / m_e
    mpar = 1.0 - g * g
    K, E = _quad_K_E(mpar)
    A_over_B = (K - E) / (E / g**2 - K)
    assert (1.0 - A_over_B) / (1.0 + A_over_B) == pytest.approx(math.cos(theta), rel=1e-9)
    assert m_e == pytest.approx((2.0 * E / (math.pi * g * g)) ** (1.0 / 3.0), rel=1e-10)


@pytest.mark.parametrize("g", [0.02, 0.1, 0.3, 0.5, 0.8, 0.95])
def test_carlson_form_matches_ellipk_ellipe(g):
    from railcore.contact.hertz import _curvature_ratio

    m = 1.0 - g * g
    K, E = ellipk(m), ellipe(m)
    assert _curvature_ratio(g) == pytest.approx((K - E) / (E / g**2 - K), rel=1e-12)
    assert hertz_axis_ratio(_curvature_ratio(g)) == pytest.approx(g, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=math.radians(1.0), max_value=math.pi / 2 - 1e-7))
def test_m_n_continuous_and_monotone_in_theta(theta):
    h = 1e-7
    m1, n1 = hertz_coefficients(theta)
    m2, n2 = hertz_coefficients(theta + h)
    assert m1 >= 1.0 >= n1 > 0.0
    # monotone: m decreases, n increases towards 1 at 90 deg (to rounding)
    assert m2 <= m1 * (1 + 1e-12)
    assert n2 >= n1 * (1 - 1e-12)
    # continuous (Lipschitz): on [1 deg, 90 deg], |d(m n)/dtheta| < 200 and |dm/dtheta| < 2500
    # (measured on a 2000-point grid: about 98 and 1480, both largest at 1 deg); a step h may
    # change them by at most that much
    assert abs(m2 * n2 - m1 * n1) <= 200.0 * h + 1e-12
    assert abs(m2 - m1) <= 2500.0 * h + 1e-12


# --- contact --------------------------------------------------------------------------------------


@pytest.mark.parametrize("R, N", [(0.46, 1e4), (0.01, 10.0), (2.0, 1e5)])
def test_sphere_on_flat(R, N):
    E, nu = 210e9, 0.3
    mat = ElasticMaterials.equal(E, nu)
    A = B = 1.0 / (2.0 * R)  # sphere of radius R on a flat: A + B = 1/R
    c = hertz_contact(N, A, B, mat)
    a_ref = (3.0 * N * R * (1.0 - nu**2) / (2.0 * E)) ** (1.0 / 3.0)
    assert c.a_e == pytest.approx(a_ref, rel=1e-10)
    assert c.b_e == pytest.approx(a_ref, rel=1e-10)
    assert c.approach == pytest.approx(a_ref**2 / R, rel=1e-10)  # Hertz: delta = a^2 / R
    assert c.p0 == pytest.approx(3.0 * N / (2.0 * math.pi * a_ref**2), rel=1e-10)
    assert c.m_e == c.n_e == 1.0 and not c.swapped


def test_equal_materials_c_formula_from_references():
    E, nu, N = 206e9, 0.28, 8e4
    A, B = 0.9, 2.5
    c = hertz_contact(N, A, B, ElasticMaterials.equal(E, nu))
    cref = (3.0 * N * (1.0 - nu**2) / (2.0 * E * (A + B))) ** (1.0 / 3.0)
    m, n = hertz_coefficients(math.acos(abs(B - A) / (A + B)))
    assert c.c == pytest.approx(cref, rel=1e-12)
    assert c.a_e == pytest.approx(m * cref, rel=1e-10)
    assert c.b_e == pytest.approx(n * cref, rel=1e-10)
    assert c.a_e > c.b_e  # A < B: long axis along rolling
    assert c.theta == pytest.approx(math.acos((B - A) / (A + B)), rel=1e-14)


def test_swapping_A_and_B_swaps_semi_axes():
    c1 = hertz_contact(5e4, 1.0, 3.0, STEEL)
    c2 = hertz_contact(5e4, 3.0, 1.0, STEEL)
    assert not c1.swapped and c2.swapped
    assert c2.a_e == pytest.approx(c1.b_e, rel=1e-14)
    assert c2.b_e == pytest.approx(c1.a_e, rel=1e-14)
    assert c2.m_e == c1.m_e and c2.n_e == c1.n_e
    assert c2.approach == pytest.approx(c1.approach, rel=1e-14)
    assert c2.a_e < c2.b_e


@settings(max_examples=100, deadline=None)
@given(
    st.floats(min_value=1.0, max_value=1e6),
    st.floats(min_value=1.001, max_value=100.0),
    st.floats(min_value=0.05, max_value=20.0),
    st.floats(min_value=0.05, max_value=20.0),
)
def test_area_scales_as_N_to_two_thirds(N, k, A, B):
    c1 = hertz_contact(N, A, B, STEEL)
    c2 = hertz_contact(k * N, A, B, STEEL)
    assert c2.a_e * c2.b_e > c1.a_e * c1.b_e
    assert (c2.a_e * c2.b_e) / (c1.a_e * c1.b_e) == pytest.approx(k ** (2.0 / 3.0), rel=1e-12)
    assert c2.a_e / c2.b_e == pytest.approx(c1.a_e / c1.b_e, rel=1e-13)
    # normal load recovered from the pressure distribution: N = 2/3 pi a b p0
    assert 2.0 / 3.0 * math.pi * c2.a_e * c2.b_e * c2.p0 == pytest.approx(k * N, rel=1e-12)


def test_hertz_contact_field_types():
    c = hertz_contact(1e4, 1.0, 2.0, STEEL)
    assert isinstance(c, HertzContact)
    with pytest.raises(Exception):
        c.a_e = 1.0  # frozen


# --- materials --------------------------------------------------------------------------------------


def test_equal_materials_combined_values():
    E, nu = 210e9, 0.3
    m = ElasticMaterials.equal(E, nu)
    assert m.G == pytest.approx(E / (2 * (1 + nu)), rel=1e-15)
    assert m.nu == pytest.approx(nu, rel=1e-15)
    assert m.E_star == pytest.approx(E / (2 * (1 - nu**2)), rel=1e-15)


def test_dissimilar_materials_kalker_combination():
    m = ElasticMaterials(E_w=210e9, nu_w=0.3, E_r=110e9, nu_r=0.22)
    Gw, Gr = 210e9 / 2.6, 110e9 / 2.44
    G = 2.0 / (1.0 / Gw + 1.0 / Gr)
    assert m.G == pytest.approx(G, rel=1e-14)
    assert m.nu == pytest.approx(G / 2 * (0.3 / Gw + 0.22 / Gr), rel=1e-14)
    assert m.E_star == pytest.approx(1.0 / ((1 - 0.09) / 210e9 + (1 - 0.22**2) / 110e9), rel=1e-14)
    # CONTACT's e_star = G / (1 - nu) coincides with E* for these definitions
    assert m.E_star == pytest.approx(m.G / (1.0 - m.nu), rel=1e-13)


@pytest.mark.parametrize("kw", [dict(E_w=-1.0), dict(nu_r=0.6), dict(nu_w=float("nan")), dict(E_r=math.inf)])
def test_material_errors(kw):
    args = dict(E_w=210e9, nu_w=0.3, E_r=210e9, nu_r=0.3)
    args.update(kw)
    with pytest.raises(ValueError, match=list(kw)[0]):
        ElasticMaterials(**args)


# --- curvatures ---------------------------------------------------------------------------------------


def test_principal_curvature_sums_cone_on_crowned_rail():
    r, delta = 0.46, math.radians(2.0)
    A, B = principal_curvature_sums(r, delta, math.inf, 0.3)
    assert A == pytest.approx(0.5 * math.cos(delta) / r, rel=1e-15)
    assert B == pytest.approx(0.5 / 0.3, rel=1e-15)


def test_principal_curvature_sums_concave_wheel():
    A, B = principal_curvature_sums(0.46, 0.0, -0.5, 0.3)
    assert B == pytest.approx(0.5 * (1.0 / 0.3 - 1.0 / 0.5), rel=1e-14)
    A2, B2 = principal_curvature_sums(0.46, 0.0, -0.2, 0.3)  # hollow tighter than crown
    assert B2 < 0
    with pytest.raises(ValueError, match="positive curvature"):
        hertz_contact(1e4, A2, B2, STEEL)


def test_flange_contact_angle_reduces_A():
    A0, _ = principal_curvature_sums(0.46, 0.0, math.inf, 0.3)
    A1, _ = principal_curvature_sums(0.46, math.radians(70.0), math.inf, 0.3)
    assert A1 == pytest.approx(A0 * math.cos(math.radians(70.0)), rel=1e-14)


# --- errors ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("theta", [0.0, -0.1, math.pi / 2 + 1e-9, float("nan"), math.inf])
def test_hertz_coefficients_errors(theta):
    with pytest.raises(ValueError, match="theta"):
        hertz_coefficients(theta)


@pytest.mark.parametrize(
    "N, A, B, name",
    [(0.0, 1.0, 1.0, "normal_load"), (-5.0, 1.0, 1.0, "normal_load"), (float("nan"), 1, 1, "normal_load"),
     (1e4, 0.0, 1.0, "A"), (1e4, 1.0, -1.0, "B"), (1e4, float("nan"), 1.0, "A")],
)
def test_hertz_contact_errors(N, A, B, name):
    with pytest.raises(ValueError, match=name):
        hertz_contact(N, A, B, STEEL)


def test_principal_curvature_sums_errors():
    with pytest.raises(ValueError, match="r "):
        principal_curvature_sums(0.0, 0.0, math.inf, 0.3)
    with pytest.raises(ValueError, match="R_ry"):
        principal_curvature_sums(0.46, 0.0, math.inf, 0.0)
    with pytest.raises(ValueError, match="delta"):
        principal_curvature_sums(0.46, 2.0, math.inf, 0.3)
