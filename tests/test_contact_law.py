"""The one per-contact law (railcore.contact_law) against independent checks, and the copies that
cannot call it held to it entry by entry.

Independent checks (closed forms, tolerances stated per test): the linear regime equals Kalker's
linear law written out here; the saturation factor tends to 1 at small creep (|eps - 1| <= u/3)
and to mu N / |F_lin| at large creep (|F| = mu N to 1e-12 relative for u >= 3); the Coulomb bound
|F| <= mu N (1 + 1e-12) everywhere (hypothesis); mirror symmetry of the left and right contacts
(exact: equal to the last bit, the mirror only flips signs); the wrench about a point against the
definition (force, r x force + M_z n) to 1e-15 relative.

Entry by entry:
* the Exudyn symbolic user function (exudyn_models.symbolic_contact: Kalker's linear law and
  the wrench written out as Exudyn expressions, which cannot call Python) at 300 random contact
  states of the exact-cone case, every recorded entry of both sides: the creepages xi_x, xi_y,
  phi_sp (from the symbolic function's own geometry and the node velocities), F_x, F_y, M_z (from
  its creepages) and the six wrench components (from its forces): within 1e-12 of each group's
  scale (max |entry| of that group on that side); seen about 1e-15;
* the numba twins the compiled kernel calls (native_model.wheelset.compiled_kernels) equal the
  Python functions to the last bit, every law, at random inputs; and the kernels' cache stamp is
  the law file's hash.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from railcore.contact_law import (
    JOHNSON_VERMEULEN,
    LAW_IDS,
    LINEAR,
    SHEN_HEDRICK_ELKINS,
    contact_wrench,
    creep_forces,
    creepages,
    saturation_factor,
)

LAWS = (LINEAR, JOHNSON_VERMEULEN, SHEN_HEDRICK_ELKINS)
#: thesis-notation coefficients of the S1002 case's order of magnitude (N, N m, N m^2, N)
F = (8.0e6, 1.1e4, 3.0e3, 9.0e6)


def _rng_inputs(rng, scale=1e-3):
    xi = rng.normal(0.0, scale, 3) * np.array([1.0, 1.0, 1.0e2])  # phi_sp in 1/m
    N = rng.uniform(0.0, 1.2e5)
    mu = rng.uniform(0.05, 0.6)
    return xi, N, mu


def test_law_ids_are_the_saturation_registry():
    from railcore.creep.saturation import SATURATION_LAWS

    assert set(LAW_IDS) == set(SATURATION_LAWS)
    assert sorted(LAW_IDS.values()) == [0, 1, 2]


@pytest.mark.parametrize("law", LAWS)
def test_linear_regime_is_kalkers_linear_law(law):
    """u -> 0: the forces are Kalker's linear ones, F_x = -f33 xi_x, F_y = -f11 xi_y - f12 phi,
    M_z = f12 xi_y - f22 phi, within the cubic law's first-order term u/3 (relative)."""
    f11, f12, f22, f33 = F
    rng = np.random.default_rng(1)
    for _ in range(200):
        xi, _, mu = _rng_inputs(rng, 1e-9)
        N = 1e5
        lin = (-f33 * xi[0], -f11 * xi[1] - f12 * xi[2], f12 * xi[1] - f22 * xi[2])
        got = creep_forces(f11, f12, f22, f33, xi[0], xi[1], xi[2], N, mu, law)
        u = math.hypot(lin[0], lin[1]) / (mu * N)
        assert u < 1e-3
        for a, b in zip(got, lin):
            assert abs(a - b) <= (u / 3.0 * (1 + 1e-9) + 1e-15) * abs(b) + 1e-300
        if law == LINEAR:
            assert got == lin  # exactly the closed form


def test_saturation_factor_limits():
    """eps -> 1 as u -> 0 (|eps - 1| <= u/3); eps = 1/u (|F| = mu N) for u >= 3; C0 at u = 3;
    mu N = 0: eps 1 without force, 0 with."""
    muN = 2.5e4
    for u in (1e-12, 1e-8, 1e-4, 1e-2, 0.5):
        assert abs(saturation_factor(u * muN, muN) - 1.0) <= u / 3.0 + 2e-16  # + rounding of 1 - eps
    for u in (3.0, 3.5, 10.0, 1e3, 1e9):
        eps = saturation_factor(u * muN, muN)
        assert abs(eps * u * muN - muN) <= 1e-12 * muN
    below = saturation_factor((3.0 - 1e-9) * muN, muN) * (3.0 - 1e-9)
    assert abs(below - 1.0) < 1e-9
    assert saturation_factor(0.0, 0.0) == 1.0
    assert saturation_factor(1.0, 0.0) == 0.0


@pytest.mark.parametrize("law", (JOHNSON_VERMEULEN, SHEN_HEDRICK_ELKINS))
def test_large_creep_reaches_coulomb(law):
    """Gross sliding: |F| = mu N to 1e-12 relative, in the direction of the linear force; M_z
    scaled by the same factor (SHE) or left linear (JV)."""
    f11, f12, f22, f33 = F
    rng = np.random.default_rng(2)
    for _ in range(200):
        xi, N, mu = _rng_inputs(rng, 0.05)
        N = max(N, 1.0)
        lin = creep_forces(f11, f12, f22, f33, xi[0], xi[1], xi[2], N, mu, LINEAR)
        FL = math.hypot(lin[0], lin[1])
        if FL < 3.0 * mu * N:
            continue
        Fx, Fy, Mz = creep_forces(f11, f12, f22, f33, xi[0], xi[1], xi[2], N, mu, law)
        assert abs(math.hypot(Fx, Fy) - mu * N) <= 1e-12 * mu * N
        assert abs(Fx * lin[1] - Fy * lin[0]) <= 1e-12 * mu * N * FL  # parallel
        expected_Mz = lin[2] * mu * N / FL if law == SHEN_HEDRICK_ELKINS else lin[2]
        assert abs(Mz - expected_Mz) <= 1e-12 * abs(lin[2]) + 1e-300


_finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


@pytest.mark.filterwarnings("ignore:overflow encountered")  # mu N ~ 1e-320: u = inf, eps = 0
@settings(max_examples=300, deadline=None)
@given(xi_x=_finite, xi_y=_finite, phi=_finite, N=st.floats(0.0, 2e5), mu=st.floats(0.0, 1.0),
       scale=st.sampled_from([1e-9, 1e-5, 1e-3, 1e-2, 1.0]),
       law=st.sampled_from([JOHNSON_VERMEULEN, SHEN_HEDRICK_ELKINS]))
def test_coulomb_bound(xi_x, xi_y, phi, N, mu, scale, law):
    """|F| <= min(mu N, |F_lin|) (1 + 1e-12) for every creepage, load and friction coefficient
    (+ 1e-150 N absolute: below ~1e-154 N the square F^2 underflows to 0, the resultant is 0 and
    the factor 1, in every copy of the law; found by hypothesis at mu N = 0, F ~ 1e-177 N)."""
    f11, f12, f22, f33 = F
    args = (scale * xi_x, scale * xi_y, 100.0 * scale * phi)
    lin = creep_forces(f11, f12, f22, f33, *args, N, mu, LINEAR)
    Fx, Fy, _ = creep_forces(f11, f12, f22, f33, *args, N, mu, law)
    bound = min(mu * N, math.hypot(lin[0], lin[1]))
    assert math.hypot(Fx, Fy) <= bound * (1.0 + 1e-12) + 1e-150


def _frame(s, delta):
    """Track-aligned contact frame of side s (+1 left, -1 right) at contact angle delta."""
    sd, cd = math.sin(delta), math.cos(delta)
    return np.array([1.0, 0.0, 0.0]), np.array([0.0, cd, s * sd]), np.array([0.0, -s * sd, cd])


@pytest.mark.parametrize("law", LAWS)
def test_left_right_mirror_symmetry(law):
    """Mirror y -> -y (P = diag(1, -1, 1)): the right contact of the mirrored state gives
    F_x' = F_x, F_y' = -F_y, M_z' = -M_z, force' = P force, moment' = -P moment (a pseudovector),
    exactly (the mirror only flips signs)."""
    P = np.diag([1.0, -1.0, 1.0])
    f11, f12, f22, f33 = F
    rng = np.random.default_rng(3)
    for _ in range(200):
        delta = rng.uniform(0.0, 1.2)
        V = rng.uniform(5.0, 90.0)
        v = rng.normal(0.0, 0.05, 3)
        omega = rng.normal(0.0, 0.5, 3) + np.array([0.0, V / 0.46, 0.0])
        arm = np.array([rng.normal(0.0, 0.01), 0.75, -0.46]) + rng.normal(0.0, 0.01, 3)
        N, mu = rng.uniform(0.0, 1e5), rng.uniform(0.1, 0.5)
        res = []
        for s, vv, ww, rr in ((1, v, omega, arm), (-1, P @ v, -(P @ omega), P @ arm)):
            t_x, t_y, n = _frame(s, delta)
            xi = creepages(vv, ww, t_x, t_y, n, V)
            Fc = creep_forces(f11, f12, f22, f33, *xi, N, mu, law)
            res.append((xi, Fc, contact_wrench(rr, t_x, t_y, n, N, *Fc)))
        (xl, Fl, (fl, ml)), (xr, Fr, (fr, mr)) = res
        assert (xr[0], xr[1], xr[2]) == (xl[0], -xl[1], -xl[2])
        assert (Fr[0], Fr[1], Fr[2]) == (Fl[0], -Fl[1], -Fl[2])
        np.testing.assert_array_equal(fr, P @ fl)
        np.testing.assert_array_equal(mr, -(P @ ml))


def test_wrench_and_creepages_against_the_definitions():
    """force = N n + F_x t_x + F_y t_y, moment = r x force + M_z n (numpy's cross), creepages the
    projections / V (numpy's dot): 1e-15 relative."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        t_x, t_y, n = (rng.normal(size=3) for _ in range(3))
        arm, v, omega = (rng.normal(size=3) for _ in range(3))
        N, Fx, Fy, Mz, V = rng.normal(size=5) * np.array([1e5, 1e4, 1e4, 1e2, 1.0]) + np.array([0, 0, 0, 0, 40])
        force, moment = contact_wrench(arm, t_x, t_y, n, N, Fx, Fy, Mz)
        f_ref = N * n + Fx * t_x + Fy * t_y
        np.testing.assert_allclose(force, f_ref, rtol=0, atol=1e-15 * np.max(np.abs(f_ref)) * 4)
        m_ref = np.cross(arm, f_ref) + Mz * n
        np.testing.assert_allclose(moment, m_ref, rtol=0, atol=1e-15 * np.max(np.abs(m_ref)) * 8)
        xi = creepages(v, omega, t_x, t_y, n, V)
        ref = (np.dot(v, t_x) / V, np.dot(v, t_y) / V, np.dot(omega, n) / V)
        for a, b, scale in zip(xi, ref, (v, v, omega)):
            assert abs(a - b) <= 4e-16 * 3 * np.max(np.abs(scale)) * 3 / V


def test_complex_step_through_the_law():
    """The Python law takes complex steps (the reference path's linearization): the derivative
    of the SHE forces equals a central difference to 1e-6 relative."""
    f11, f12, f22, f33 = F
    xi = np.array([3e-4, -2e-4, 5e-3])
    N, mu, h = 6e4, 0.3, 1e-30
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        z = creep_forces(f11, f12, f22, f33, *(xi + 1j * h * e), N, mu, SHEN_HEDRICK_ELKINS)
        d = 1e-9
        up = creep_forces(f11, f12, f22, f33, *(xi + d * e), N, mu, SHEN_HEDRICK_ELKINS)
        dn = creep_forces(f11, f12, f22, f33, *(xi - d * e), N, mu, SHEN_HEDRICK_ELKINS)
        for zc, a, b in zip(z, up, dn):
            fd = (a - b) / (2 * d)
            assert abs(zc.imag / h - fd) <= 1e-6 * max(abs(fd), 1.0)


# ---------------------------------------------------------------------------------------------
# the compiled twins

def test_kernel_cache_stamp_is_the_law_source():
    from native_model.wheelset import compiled_kernels as ck

    assert ck.contact_law_source_hash() == ck.CONTACT_LAW_SHA256, (
        "railcore/contact_law.py changed: update CONTACT_LAW_SHA256 in compiled_kernels.py")
    assert ck.CACHE


@pytest.mark.parametrize("law", LAWS)
def test_compiled_twins_equal_the_law_bit_for_bit(law):
    from native_model.wheelset import compiled_kernels as ck

    rng = np.random.default_rng(5)
    for k in range(300):
        xi, N, mu = _rng_inputs(rng, [1e-6, 1e-3, 1e-2][k % 3])
        if k % 50 == 0:
            N = 0.0
        f = tuple(float(c) for c in np.array(F) * rng.uniform(0.5, 1.5, 4))
        a = creep_forces(*f, *xi, N, mu, law)
        b = ck._creep_forces(*f, *xi, N, mu, law)
        assert tuple(a) == tuple(b)
        t_x, t_y, n = _frame(1 if k % 2 else -1, rng.uniform(0, 1.2))
        v, w, arm = (rng.normal(size=3) for _ in range(3))
        V = rng.uniform(5.0, 90.0)
        assert tuple(creepages(v, w, t_x, t_y, n, V)) == tuple(ck._creepages(v, w, t_x, t_y, n, V))
        for x, y in zip(contact_wrench(arm, t_x, t_y, n, N, *a), ck._contact_wrench(arm, t_x, t_y, n, N, *a)):
            np.testing.assert_array_equal(x, y)


# ---------------------------------------------------------------------------------------------
# the symbolic Exudyn user function, entry by entry

@pytest.fixture(scope="module")
def symbolic_setup():
    from exudyn_models import ContactSettings
    from exudyn_models.symbolic_contact import record_contact_force
    from railcore.case_file import load_case

    case = load_case("suspended_wheelset_exact")
    contact = ContactSettings()
    V = 60.0
    return case, V, record_contact_force(case, contact, V)


def test_symbolic_contact_entry_by_entry(symbolic_setup):
    from exudyn_models.wheelset import node_pose

    case, V, sym = symbolic_setup
    c = case.creep.coefficients
    e_x = np.array([1.0, 0.0, 0.0])
    rng = np.random.default_rng(11)
    worst = {"creepage": 0.0, "force": 0.0, "wrench": 0.0}
    in_contact = 0
    for _ in range(300):
        q = np.array([2e-3, 6e-3, 1e-4, 3e-3, 6e-3, 3.0]) * rng.uniform(-1.0, 1.0, 6)
        q[2] = -abs(q[2]) - 5e-5
        qt = rng.uniform(-1.0, 1.0, 6) * np.array([0.02, 0.1, 0.02, 0.1, 0.1, 2.0])
        qt[5] += V / case.wheelset.r_0
        _, _, v_G, omega, _, _ = node_pose(case, q, qt)
        for side in sym.evaluate_sides(q, qt):
            if side["gap"] >= 0.0:
                continue
            in_contact += 1
            n, arm, N = side["n"], side["arm"], side["N"]
            t_y = np.cross(n, e_x)
            v_rel = v_G + np.cross(omega, arm) + V * e_x
            xi = creepages(v_rel, omega, e_x, t_y, n, V)
            sx = (side["xi_x"], side["xi_y"], side["phi_sp"])
            scale = max(abs(v) for v in sx)
            worst["creepage"] = max(worst["creepage"], max(abs(a - b) for a, b in zip(xi, sx)) / scale)
            Fc = creep_forces(c.f11, c.f12, c.f22, c.f33, *sx, N, 0.0, LINEAR)
            sF = (side["F_x"], side["F_y"], side["M_z"])
            scale = max(abs(v) for v in sF)
            worst["force"] = max(worst["force"], max(abs(a - b) for a, b in zip(Fc, sF)) / scale)
            force, moment = contact_wrench(arm, e_x, t_y, n, N, *sF)
            W = np.concatenate([force, moment])
            worst["wrench"] = max(worst["wrench"], float(np.max(np.abs(W - side["W"])) / np.max(np.abs(W))))
    assert in_contact > 250  # of 600 sides (the random roll lifts about half)
    print("symbolic vs the one law, worst relative differences:", worst)
    for k, v in worst.items():
        assert v < 1e-12, (k, v)
