"""The native wheelset in textbook kinematics against the textbook equations.

Independent references: the textbook equations of docs/references.md (written out by
hand below, not taken from the model), the Routh-Hurwitz closed form
(validation.routh_hurwitz) and Klingel's kinematic wavelength.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from native_model.wheelset.equations_of_motion import residual, wheelset_model
from native_model.wheelset.linearization import linearize, speed_family
from railcore.case_file import case_from_mapping
from railcore.critical_speed import find_critical_speeds
from validation.routh_hurwitz import textbook_critical_speed


def textbook_case(m=1022.0, I_z=678.0, r0=0.4572, a=0.7163, gamma=0.05, W=133400.0,
                  f11=3.9544e6, f33=3.5584e6, kx=0.5e6, ky=1.0e6, d=0.62, V_min=5.0, V_max=150.0,
                  I_x=678.0, cx=0.0, cy=0.0):
    return case_from_mapping({
        "case": {"name": "t", "model": "suspended_wheelset", "kinematics": "textbook"},
        "wheelset": {"m_w": m, "I_x_w": I_x, "I_y_w": 0.0, "I_z_w": I_z, "r_0": r0, "a": a, "W": W,
                     "profile": "conical", "gamma": gamma},
        "creep": {"f11": f11, "f12": 0.0, "f22": 0.0, "f33": f33},
        "primary": {"k_x_p": kx, "k_y_p": ky, "c_x_p": cx, "c_y_p": cy, "d_p": d},
        "speed": {"V_min": V_min, "V_max": V_max},
    })


def textbook_equations(p, V):
    """docs/references.md, 'The textbook suspended wheelset', in (y, psi)."""
    M = np.diag([p["m"], p["I_z"]])
    C = np.diag([2 * p["f11"] / V, 2 * p["f33"] * p["a"] ** 2 / V])
    K = np.array([[2 * p["ky"] + p["W"] * p["gamma"] / p["a"], -2 * p["f11"]],
                  [2 * p["f33"] * p["a"] * p["gamma"] / p["r0"], 2 * p["kx"] * p["d"] ** 2]])
    return M, C, K


params = st.fixed_dictionaries({
    "m": st.floats(500, 3000), "I_z": st.floats(300, 2000), "I_x": st.floats(300, 2000),
    "r0": st.floats(0.4, 0.55), "a": st.floats(0.7, 0.8), "gamma": st.floats(0.01, 0.4),
    "W": st.floats(5e4, 2e5), "f11": st.floats(1e6, 1e7), "f33": st.floats(1e6, 1e7),
    "kx": st.floats(1e5, 3e6), "ky": st.floats(1e5, 3e6), "d": st.floats(0.8, 1.1),
    "V": st.floats(5.0, 150.0),
})


@settings(max_examples=40, deadline=None)
@given(params)
def test_linear_matrices_equal_textbook_equations(p):
    # The complex-step linearization is exact to rounding, so 1e-9 relative leaves
    # six orders of margin; the roll inertia I_x must not appear (parallelogram linkage).
    case = textbook_case(m=p["m"], I_z=p["I_z"], I_x=p["I_x"], r0=p["r0"], a=p["a"], gamma=p["gamma"],
                         W=p["W"], f11=p["f11"], f33=p["f33"], kx=p["kx"], ky=p["ky"], d=p["d"])
    lin = linearize(wheelset_model(case), p["V"])
    assert lin.coordinates == ("x", "y", "psi")
    yp = [1, 2]
    M, C, K = textbook_equations(p, p["V"])
    for got, want in ((lin.M, M), (lin.C, C), (lin.K, K)):
        block = got[np.ix_(yp, yp)]
        np.testing.assert_allclose(block, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))
        # the longitudinal coordinate decouples from (y, psi) in the linear textbook model
        assert np.max(np.abs(got[0, yp])) <= 1e-9 * np.max(np.abs(want))
        assert np.max(np.abs(got[yp, 0])) <= 1e-9 * np.max(np.abs(want))
    # longitudinal: m x'' + (2 f33 / V) x' + 2 k_x x = 0 (prescribed spin)
    np.testing.assert_allclose([lin.M[0, 0], lin.C[0, 0], lin.K[0, 0]],
                               [p["m"], 2 * p["f33"] / p["V"], 2 * p["kx"]], rtol=1e-9)


def test_centred_run_is_an_equilibrium():
    model = wheelset_model(textbook_case())
    r = residual(model, np.zeros(3), np.zeros(3), np.zeros(3), 40.0)
    assert np.max(np.abs(r)) == 0.0


rh_params = st.fixed_dictionaries({
    "m": st.floats(500, 3000), "I_z": st.floats(300, 2000), "r0": st.floats(0.4, 0.55),
    "a": st.floats(0.7, 0.8), "gamma": st.floats(0.02, 0.4), "W": st.floats(5e4, 2e5),
    "f11": st.floats(1e6, 1e7), "f33": st.floats(1e6, 1e7), "kx": st.floats(1e5, 2e6),
    "ky": st.floats(1e5, 2e6), "d": st.floats(0.8, 1.1),
})


@settings(max_examples=25, deadline=None)
@given(rh_params)
def test_critical_speed_equals_routh_hurwitz(p):
    ref = textbook_critical_speed(m=p["m"], I_z=p["I_z"], f11=p["f11"], f33=p["f33"], a=p["a"],
                                  r0=p["r0"], gamma=p["gamma"], W=p["W"], k_y=2 * p["ky"],
                                  k_psi=2 * p["kx"] * p["d"] ** 2)
    assume(ref.regime == "critical" and ref.speed < 2000.0)
    V_min, V_max = 0.3 * ref.speed, 3.0 * ref.speed
    case = textbook_case(m=p["m"], I_z=p["I_z"], r0=p["r0"], a=p["a"], gamma=p["gamma"], W=p["W"],
                         f11=p["f11"], f33=p["f33"], kx=p["kx"], ky=p["ky"], d=p["d"],
                         V_min=V_min, V_max=V_max)
    result = find_critical_speeds(speed_family(case), V_min, V_max)
    crit = result.critical_speed
    assert crit is not None
    # brentq refines to 1e-6 m/s and V_cr >= ~10 m/s here, so 1e-6 relative holds with margin
    assert crit.speed == pytest.approx(ref.speed, rel=1e-6)
    assert crit.frequency_hz == pytest.approx(ref.frequency_hz, rel=1e-6)


def test_unsuspended_wheelset_has_klingel_wavelength():
    # Klingel: L = 2 pi sqrt(r0 a / gamma). The textbook equations give it as V -> 0, where the
    # creep forces dominate the inertia; required: |L/L_K - 1| < 1e-3 at V = 10 m/s.
    case = textbook_case(kx=0.0, ky=0.0)
    w = case.wheelset
    L_K = 2 * math.pi * math.sqrt(w.r_0 * w.a / w.gamma)
    errors = []
    for V in (40.0, 20.0, 10.0):
        lam = np.linalg.eigvals(linearize(wheelset_model(case), V).state_matrix())
        osc = lam[np.abs(lam.imag) > 1e-6]
        L = 2 * math.pi * V / np.max(np.abs(osc.imag))
        errors.append(abs(L / L_K - 1.0))
    assert errors[-1] < 1e-3
    assert errors[0] > errors[1] > errors[2]  # converges as V decreases
