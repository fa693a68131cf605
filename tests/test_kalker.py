"""Tests of railcore.creep (Kalker coefficients, mapping to the thesis's f11..f33).

Sources: railcore/data/kalker_C11_C22_C23.csv (Kalker's Table E.3 as in CONTACT's
src/m_hertz.f90, linrol); docs/references.md, Kalker, for C33 at nu = 0.25 and the a/b = 1
cross-check.
"""

import math
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from railcore.contact import ElasticMaterials, HertzContact, hertz_contact
from railcore.creep import (
    CreepCoefficients,
    KalkerCoefficients,
    creep_coefficients_for_contact,
    creep_coefficients_from_hertz,
    kalker_C33,
    kalker_coefficients,
    kalker_table,
)

NUS = (0.0, 0.25, 0.5)


def _contact(a, b):
    """A HertzContact with prescribed semi-axes (other fields irrelevant to the mapping)."""
    return HertzContact(a_e=a, b_e=b, A=1.0, B=1.0, theta=1.0, m_e=1.0, n_e=1.0, normal_load=1.0,
                        approach=0.0, p0=0.0, E_star=1.0, swapped=False)


# --- table ---------------------------------------------------------------------------------------


def test_table_shape_and_a_known_row():
    t = kalker_table()
    assert t["a_le_b"].shape == (10, 3, 3) and t["a_gt_b"].shape == (10, 3, 3)
    # row a/b = 0.5, typed by hand from Kalker's table: C11 2.88 3.62 4.83, C22 2.88 3.01 3.14,
    # C23 .827 .929 1.07
    assert t["a_le_b"][4].tolist() == [[2.88, 3.62, 4.83], [2.88, 3.01, 3.14], [0.827, 0.929, 1.07]]


@pytest.mark.parametrize("irow", range(2, 11))  # g = 0.2 ... 1.0 (g = 0.1 uses asymptotes, below)
@pytest.mark.parametrize("case", ["a_le_b", "a_gt_b"])
@pytest.mark.parametrize("inu", range(3))
def test_table_reproduced_at_tabulated_points(irow, case, inu):
    g = irow / 10.0
    a, b = (g, 1.0) if case == "a_le_b" else (1.0, g)
    k = kalker_coefficients(a, b, NUS[inu])
    row = kalker_table()[case][irow - 1]
    # "exactly" up to the last bits: CONTACT's weight fac = 10 g - irow is 1 +- 4e-16 and 1/(1/C)
    # round-trips; rel 1e-12 is far below the table's 3 significant digits.
    assert k.C11 == pytest.approx(row[0, inu], rel=1e-12)
    assert k.C22 == pytest.approx(row[1, inu], rel=1e-12)
    assert k.C23 == pytest.approx(row[2, inu], rel=1e-12)


def test_circular_contact_nu_quarter_cross_check():
    k = kalker_coefficients(3e-3, 3e-3, 0.25)
    assert (k.C11, k.C22, k.C23, k.C33) == pytest.approx((4.12, 3.67, 1.47, 1.19), abs=1e-12)


def test_intermediate_nu_and_g_matches_contact_formula_by_hand():
    # a/b = 0.35 (a <= b), nu = 0.28: CONTACT interpolates linearly in g with fac = 0.5 between
    # rows g = 0.3 and 0.4, then 1/C quadratically in nu through 0, 0.25, 0.5.
    nu = 0.28
    rows = {  # (g=0.3, g=0.4) for nu = 0, 0.25, 0.5, typed from Kalker's table
        "C11": ((2.68, 2.78), (3.44, 3.53), (4.80, 4.82)),
        "C22": ((2.68, 2.78), (2.75, 2.88), (2.81, 2.98)),
        "C23": ((0.607, 0.720), (0.715, 0.823), (0.889, 0.977)),
    }
    L0 = (nu - 0.25) * (nu - 0.5) / ((0 - 0.25) * (0 - 0.5))
    L1 = (nu - 0.0) * (nu - 0.5) / ((0.25 - 0) * (0.25 - 0.5))
    L2 = (nu - 0.0) * (nu - 0.25) / ((0.5 - 0) * (0.5 - 0.25))
    k = kalker_coefficients(0.35, 1.0, nu)
    for name, ((c0a, c0b), (c1a, c1b), (c2a, c2b)) in rows.items():
        c0, c1, c2 = 0.5 * (c0a + c0b), 0.5 * (c1a + c1b), 0.5 * (c2a + c2b)
        expected = 1.0 / (L0 / c0 + L1 / c1 + L2 / c2)
        assert getattr(k, name) == pytest.approx(expected, rel=1e-12), name
    # and C11 at nu = 0.28 is not the linear interpolation in C (the formula matters):
    lin = 3.485 + (0.28 - 0.25) / 0.25 * (4.81 - 3.485)
    assert abs(k.C11 - lin) > 1e-3


def test_asymptotes_below_g_0101_case_a_le_b():
    g, nu = 0.05, 0.3
    k = kalker_coefficients(g, 1.0, nu)
    assert k.C11 == pytest.approx(math.pi**2 / (4 * (1 - nu)), rel=1e-14)
    assert k.C22 == pytest.approx(math.pi**2 / 4, rel=1e-14)
    assert k.C23 == pytest.approx(math.pi * math.sqrt(g) / (3 * (1 - nu)) * (1 + nu * (math.log(16 / g) - 5)), rel=1e-14)


def test_asymptotes_below_g_0101_case_a_gt_b():
    g, nu = 0.04, 0.2
    k = kalker_coefficients(1.0, g, nu)
    L = math.log(16 / g**2)
    c11 = 2 * math.pi / ((L - 2 * nu) * g) * (1 + (3 - math.log(4)) / (L - 2 * nu))
    D = (1 - nu) * L + 2 * nu
    c22 = 2 * math.pi / g * (1 + (1 - nu) * (3 - math.log(4)) / D) / D
    c23 = 2 * math.pi / (3 * g**1.5 * ((1 - nu) * L - 2 + 4 * nu))
    assert (k.C11, k.C22, k.C23) == pytest.approx((c11, c22, c23), rel=1e-14)


def test_g_0p1_uses_asymptote_like_contact_and_table_is_the_limit_from_above():
    # CONTACT switches at g < 0.101, so g = 0.1 itself is on the asymptote, not the table row.
    k = kalker_coefficients(0.1, 1.0, 0.25)
    assert k.C22 == pytest.approx(math.pi**2 / 4, rel=1e-14)
    k_above = kalker_coefficients(0.1010000001, 1.0, 0.25)
    row1, row2 = kalker_table()["a_le_b"][0], kalker_table()["a_le_b"][1]
    expected = 0.99 * row1[:, 1] + 0.01 * row2[:, 1]  # fac = 10 g - 1 = 0.01
    assert (k_above.C11, k_above.C22, k_above.C23) == pytest.approx(tuple(expected), rel=1e-8)


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=0.101, max_value=0.999), st.sampled_from([True, False]), st.floats(0.0, 0.5))
def test_continuity_in_g_within_table(g, a_le_b, nu):
    h = 1e-6
    def k(gg):
        return kalker_coefficients(gg, 1.0, nu) if a_le_b else kalker_coefficients(1.0, gg, nu)
    k1, k2 = k(g), k(g + h)
    # piecewise linear in g; the steepest table segment is C23, a > b, nu = 0.5, between
    # b/a = 0.1 and 0.2: (18.0 - 7.89) / 0.1 = 101.1 per unit g.  Bound 150 per unit g.
    for name in ("C11", "C22", "C23"):
        assert abs(getattr(k2, name) - getattr(k1, name)) <= 150 * h


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=0.101, max_value=9.9), st.floats(0.0, 0.5))
def test_inverse_is_quadratic_in_nu(aob, nu0):
    # 1/C is a quadratic polynomial in nu: third finite difference vanishes
    h = 0.05
    start = min(nu0, 0.5 - 3 * h)
    nus = [start + i * h for i in range(4)]
    for name in ("C11", "C22", "C23"):
        inv = [1.0 / getattr(kalker_coefficients(aob, 1.0, n), name) for n in nus]
        d3 = inv[3] - 3 * inv[2] + 3 * inv[1] - inv[0]
        assert abs(d3) < 1e-12


def test_a_over_b_one_is_continuous_between_cases():
    k1 = kalker_coefficients(1.0, 1.0, 0.3)
    k2 = kalker_coefficients(1.0 + 1e-9, 1.0, 0.3)
    for name in ("C11", "C22", "C23"):
        assert getattr(k2, name) == pytest.approx(getattr(k1, name), rel=1e-7)


# --- C33 -------------------------------------------------------------------------------------------


C33_REF = [8.28, 4.27, 2.96, 2.32, 1.93, 1.68, 1.50, 1.37, 1.27, 1.19,  # a/b = 0.1 .. 1.0
           1.11, 1.04, 0.97, 0.89, 0.82, 0.75, 0.67, 0.60, 0.53]        # b/a = 0.9 .. 0.1


@pytest.mark.parametrize("i", range(19))
def test_C33_at_nu_quarter_tabulated_points(i):
    if i < 10:
        a, b = (i + 1) / 10.0, 1.0
    else:
        a, b = 1.0, (19 - i) / 10.0
    assert kalker_C33(a, b, 0.25) == pytest.approx(C33_REF[i], rel=1e-12)
    assert kalker_coefficients(a, b, 0.25).C33 == pytest.approx(C33_REF[i], rel=1e-12)


def test_C33_interpolates_linearly_in_g():
    assert kalker_C33(0.15, 1.0, 0.25) == pytest.approx(0.5 * (8.28 + 4.27), rel=1e-12)
    assert kalker_C33(1.0, 0.15, 0.25) == pytest.approx(0.5 * (0.53 + 0.60), rel=1e-12)


@pytest.mark.parametrize("nu", [0.0, 0.28, 0.5])
def test_C33_unavailable_for_other_nu(nu):
    with pytest.raises(ValueError, match=r"C33 .*nu = 0.25"):
        kalker_C33(1.0, 1.0, nu)
    assert kalker_coefficients(1.0, 1.0, nu).C33 is None


def test_C33_unavailable_below_g_0p1():
    with pytest.raises(ValueError, match=r"\[0.1, 1\]"):
        kalker_C33(0.05, 1.0, 0.25)


# --- mapping to the thesis's f11..f33 ------------------------------------------------------------


def test_mapping_indices_with_a_over_b_half():
    # a/b = 0.5, nu = 0.25: C11 3.62 (longitudinal), C22 3.01 (lateral), C23 0.929, C33 1.93.
    # f33 (longitudinal) must use C11 and f11 (lateral) C22: swapping them fails this test.
    a, b, G = 4e-3, 8e-3, 80e9
    f = creep_coefficients_from_hertz(_contact(a, b), G, 0.25)
    ab = a * b
    assert f.f33 == pytest.approx(G * ab * 3.62, rel=1e-12)
    assert f.f11 == pytest.approx(G * ab * 3.01, rel=1e-12)
    assert f.f12 == pytest.approx(G * ab**1.5 * 0.929, rel=1e-12)
    assert f.f22 == pytest.approx(G * ab**2 * 1.93, rel=1e-12)
    assert f.f33 / f.f11 == pytest.approx(3.62 / 3.01, rel=1e-12)


def test_mapping_a_greater_than_b_uses_a_gt_b_rows():
    a, b, G = 8e-3, 4e-3, 80e9  # b/a = 0.5: C11 5.10, C22 4.90, C23 2.62, C33 0.82
    f = creep_coefficients_from_hertz(_contact(a, b), G, 0.25)
    ab = a * b
    assert (f.f33, f.f11, f.f12, f.f22) == pytest.approx(
        (G * ab * 5.10, G * ab * 4.90, G * ab**1.5 * 2.62, G * ab**2 * 0.82), rel=1e-12)


def test_creep_coefficients_for_contact_chain():
    mat = ElasticMaterials.equal(2 * 80e9 * 1.25, 0.25)  # G = 80 GPa, nu = 0.25
    N, A, B = 7e4, 1.087, 1.667
    c = hertz_contact(N, A, B, mat)
    k = kalker_coefficients(c.a_e, c.b_e, mat.nu)
    f = creep_coefficients_for_contact(N, A, B, mat)
    ab = c.a_e * c.b_e
    assert f == CreepCoefficients(f11=mat.G * ab * k.C22, f12=mat.G * ab**1.5 * k.C23,
                                  f22=mat.G * ab**2 * k.C33, f33=mat.G * ab * k.C11)
    assert f.f33 > f.f11 > 0  # here b/a = 0.75 (a > b rows): C11 > C22 there at nu = 0.25


def test_spin_required_by_default_at_other_nu():
    mat = ElasticMaterials.equal(210e9, 0.28)  # Manchester contact case nu
    with pytest.raises(ValueError, match="C33"):
        creep_coefficients_for_contact(1e4, 1.0, 1.7, mat)
    f = creep_coefficients_for_contact(1e4, 1.0, 1.7, mat, require_spin=False)
    assert f.f22 is None and f.f11 > 0 and f.f33 > 0 and f.f12 > 0


# --- scaling -----------------------------------------------------------------------------------------


def test_scaled_applies_factor_to_all_four():
    f = CreepCoefficients(f11=1.0e7, f12=2.0e4, f22=30.0, f33=1.2e7)
    s = f.scaled(0.6)
    assert (s.f11, s.f12, s.f22, s.f33) == pytest.approx((0.6e7, 1.2e4, 18.0, 0.72e7), rel=1e-15)
    assert f.f11 == 1.0e7  # original unchanged (frozen)
    assert CreepCoefficients(1.0, 2.0, None, 3.0).scaled(0.5).f22 is None


@pytest.mark.parametrize("factor", [-0.1, float("nan"), math.inf, "x"])
def test_scaled_errors(factor):
    with pytest.raises(ValueError, match="factor"):
        CreepCoefficients(1.0, 1.0, 1.0, 1.0).scaled(factor)


# --- errors --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "a, b, nu, name, rng",
    [
        (0.0, 1.0, 0.25, "a_e", r"\(0, inf\)"),
        (-1e-3, 1.0, 0.25, "a_e", r"\(0, inf\)"),
        (1.0, float("nan"), 0.25, "b_e", r"\(0, inf\)"),
        (1.0, math.inf, 0.25, "b_e", r"\(0, inf\)"),
        (1.0, 1.0, -0.01, "nu", r"\[0, 0.5\]"),
        (1.0, 1.0, 0.51, "nu", r"\[0, 0.5\]"),
        (1.0, 1.0, float("nan"), "nu", r"\[0, 0.5\]"),
    ],
)
def test_kalker_input_errors(a, b, nu, name, rng):
    with pytest.raises(ValueError, match=name) as exc:
        kalker_coefficients(a, b, nu)
    msg = str(exc.value)
    assert re.search(rng, msg), msg
    assert ("nan" in msg) or ("inf" in msg) or (repr(float(a if name == "a_e" else b if name == "b_e" else nu)) in msg)


def test_mapping_errors():
    with pytest.raises(ValueError, match="G"):
        creep_coefficients_from_hertz(_contact(1e-3, 1e-3), -1.0, 0.25)
    with pytest.raises(ValueError, match="contact"):
        creep_coefficients_from_hertz((1e-3, 1e-3), 80e9, 0.25)


def test_kalker_dataclass_frozen():
    k = kalker_coefficients(1.0, 1.0, 0.25)
    assert isinstance(k, KalkerCoefficients)
    with pytest.raises(Exception):
        k.C11 = 0.0
