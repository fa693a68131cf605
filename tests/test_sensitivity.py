"""railcore.sensitivity: dV_cr/dp from eigenvalue derivatives, against recomputed critical speeds.

The references and their tolerances:

* Finite differences of the recomputed critical speed (find_critical_speeds on the case changed
  with with_parameters, brentq to 1e-11 m/s), central with the relative step 1e-4. Their truncation
  error is (h/p)^2 V'''/(6 V') relative: measured 2e-6 at h/p = 1e-3 and 2e-8 at 1e-4 (scaling
  as h^2) for the worst parameter (W), and the V_cr rounding adds < 3e-7 for the least sensitive
  parameter (W of the textbook case: the two speeds differ by 4e-5 m/s). The sensitivity itself is
  good to ~1e-9 (rel_step 1e-5, module notes). So 1e-6 relative: 3x above the worst sum of
  reference errors, far below any formula error (a missing zeta_min term or a wrong dA/dV is O(1)).
* The closed-form Routh-Hurwitz critical speed of the textbook wheelset (the same equations as
  the native textbook model): its derivative exactly for k_psi, by central differences of the
  closed form (exact to rounding, step 1e-6: error ~1e-10) for the others; 1e-6 relative.
* Euler's theorem: scaling every mass, inertia, stiffness, force and creep coefficient by one
  factor scales M, C and K alike and leaves the eigenvalues and V_cr unchanged, so the
  elasticities of all of them sum to 0; measured 6e-11, asserted below 1e-8.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg

from railcore.case_file import load_case, with_parameters
from railcore.critical_speed import find_critical_speeds
from railcore.errors import CaseError
from railcore.linear_system import LaurentSpeedFamily
from railcore.sensitivity import (
    case_family_of,
    case_parameters,
    case_sensitivities,
    critical_speed_sensitivities,
    crossing_eigenpair,
    eigenvalue_derivative,
    state_matrix_speed_derivative,
)
from native_model.wheelset.linearization import speed_family
from validation.routh_hurwitz import textbook_critical_speed

PATHS = ["wheelset.gamma", "primary.k_x_p", "primary.k_y_p", "wheelset.m_w", "wheelset.W",
         "wheelset.I_z_w", "wheelset.a", "wheelset.r_0", "primary.d_p"]
CASES = ["suspended_wheelset_exact", "suspended_wheelset_textbook"]
FD_REL_STEP = 1e-4
RTOL = 1e-6


def _critical_speed(case, zeta_min=0.0) -> float:
    s = case.speed
    crit = find_critical_speeds(speed_family(case), s.V_min, s.V_max, n_scan=s.n_scan, tol=1e-11,
                                zeta_min=zeta_min).critical_speed
    return crit.speed


def _fd_of_critical_speed(case, path, value, zeta_min=0.0) -> float:
    h = FD_REL_STEP * abs(value)
    up = _critical_speed(with_parameters(case, {path: value + h}), zeta_min)
    down = _critical_speed(with_parameters(case, {path: value - h}), zeta_min)
    return (up - down) / (2.0 * h)


@pytest.fixture(scope="module", params=CASES)
def case_table(request):
    case = load_case(request.param)
    return case, case_sensitivities(case, PATHS, speed_family, V_cr=_critical_speed(case))


# ------------------------------------------------------------------------------- the formulae
def test_eigenvalue_derivative_of_a_matrix_pencil():
    # A(p) = A0 + p B with a random non-normal A0: the derivative of every simple eigenvalue
    # against central differences of the eigenvalues (step 1e-6: truncation ~1e-12, rounding
    # eps |A| / h ~ 1e-9 relative), asserted to 1e-7.
    rng = np.random.default_rng(7)
    A0, B = rng.normal(size=(6, 6)), rng.normal(size=(6, 6))
    lam, vl, vr = scipy.linalg.eig(A0, left=True, right=True)
    h = 1e-6
    up, down = np.linalg.eigvals(A0 + h * B), np.linalg.eigvals(A0 - h * B)
    for k in range(lam.size):
        fd = (up[np.argmin(abs(up - lam[k]))] - down[np.argmin(abs(down - lam[k]))]) / (2 * h)
        d = eigenvalue_derivative(B, vr[:, k], vl[:, k])
        assert abs(d - fd) <= 1e-7 * abs(fd)
        # any scaling of either eigenvector
        assert eigenvalue_derivative(B, (2 - 1j) * vr[:, k], 1e3j * vl[:, k]) == pytest.approx(d, rel=1e-12)


class _Wrapped:
    """A SpeedFamily that is not a LaurentSpeedFamily (forces the finite-difference dA/dV)."""

    def __init__(self, family):
        self._family, self.coordinates = family, family.coordinates

    def at(self, V):
        return self._family.at(V)

    def state_matrix(self, V):
        return self._family.state_matrix(V)


def test_speed_derivative_exact_and_by_differences():
    family = speed_family(load_case("suspended_wheelset_exact"))
    V = 93.5
    exact = state_matrix_speed_derivative(family, V)
    fd = state_matrix_speed_derivative(_Wrapped(family), V)
    # step V eps^(1/3): truncation and rounding both ~ eps^(2/3) ~ 4e-11 of |A| / V
    scale = np.max(np.abs(family.state_matrix(V))) / V
    assert np.max(np.abs(exact - fd)) <= 1e-8 * scale
    assert np.max(np.abs(exact)) > 1e-3 * scale  # the speed dependence is not trivially absent
    # the wheelset has no K_inv and no K_lin: a family with all six Laurent terms
    rng = np.random.default_rng(5)
    parts = {name: rng.normal(size=(3, 3)) for name in ("C0", "C_inv", "C_lin", "K0", "K_inv", "K_lin")}
    full = LaurentSpeedFamily(M=np.diag([2.0, 3.0, 5.0]), coordinates=("y", "psi", "x"), **parts)
    V = 7.0
    diff = state_matrix_speed_derivative(full, V) - state_matrix_speed_derivative(_Wrapped(full), V)
    assert np.max(np.abs(diff)) <= 1e-8 * np.max(np.abs(full.state_matrix(V))) / V


# ---------------------------------------------------------------- against recomputed speeds
@pytest.mark.parametrize("path", PATHS)
def test_sensitivity_matches_differences_of_the_recomputed_critical_speed(case_table, path):
    case, table = case_table
    row = table.row(path)
    fd = _fd_of_critical_speed(case, path, row.value)
    assert row.dV_dp == pytest.approx(fd, rel=RTOL)
    assert row.elasticity == pytest.approx(row.value / table.speed * fd, rel=RTOL)


@pytest.mark.parametrize("path", ["wheelset.gamma", "primary.k_y_p", "wheelset.W"])
def test_sensitivity_at_a_damping_limit(path):
    # zeta_min > 0: the boundary Re lambda + zeta |lambda| = 0 moves with |lambda| too, so g_p and
    # g_V carry the zeta term; not the zeta = 0 check again: the elasticity to W of the exact case
    # is -0.14 here against -0.005 at zeta = 0.
    case = load_case("suspended_wheelset_exact")
    zeta = 0.05
    table = case_sensitivities(case, [path], speed_family, zeta_min=zeta, V_cr=_critical_speed(case, zeta))
    assert table.zeta_min == zeta
    assert table.speed < _critical_speed(case)  # the damping limit is reached before the crossing
    assert table.rows[0].dV_dp == pytest.approx(_fd_of_critical_speed(case, path, table.rows[0].value, zeta),
                                                rel=RTOL)


def test_table_is_ranked_and_json_ready(case_table):
    _, table = case_table
    elasticities = [abs(r.elasticity) for r in table.rows]
    assert elasticities == sorted(elasticities, reverse=True)
    assert sorted(r.path for r in table.rows) == sorted(PATHS)
    assert table.dg_dV > 0.0  # destabilising with speed
    assert abs(table.eigenvalue.real) < 1e-6 and table.eigenvalue.imag > 0
    data = json.loads(json.dumps(table.to_dict()))
    assert [r["path"] for r in data["rows"]] == [r.path for r in table.rows]
    assert data["rows"][0]["dV_dp"] == table.rows[0].dV_dp
    text = table.format()
    assert all(p in text for p in PATHS)


# ------------------------------------------------------------------------------ the closed form
def _routh_hurwitz(case, **changes):
    w, p, c = case.wheelset, case.primary, case.creep.coefficients
    args = dict(m=w.m_w, I_z=w.I_z_w, f11=c.f11, f33=c.f33, a=w.a, r0=w.r_0, gamma=w.gamma, W=w.W,
                k_y=2 * p.k_y_p, k_psi=2 * p.k_x_p * p.d_p**2)
    args.update(changes)
    return args


def test_textbook_sensitivities_match_the_closed_form():
    case = load_case("suspended_wheelset_textbook")
    table = case_sensitivities(case, ["wheelset.gamma", "primary.k_x_p", "primary.k_y_p", "wheelset.m_w",
                                      "wheelset.W", "creep.f11"], speed_family)
    base = _routh_hurwitz(case)
    ref = textbook_critical_speed(**base)
    assert table.speed == pytest.approx(ref.speed, rel=1e-8)
    assert table.frequency_hz == pytest.approx(ref.frequency_hz, rel=1e-8)

    # k_x_p exactly: V^2 = A1 A3 / D with A1 = alpha k_psi + beta k11, D = A3^2/l^2 - Delta^2,
    # Delta = m k_psi - I_z k11, so d(V^2)/dk_psi = alpha A3 / D + 2 m Delta A1 A3 / D^2 and
    # dk_psi/dk_x_p = 2 d^2.
    m, I_z, gamma, a, r0 = base["m"], base["I_z"], base["gamma"], base["a"], base["r0"]
    alpha, beta = 2 * base["f11"], 2 * base["f33"] * a**2
    k11 = base["k_y"] + base["W"] * gamma / a
    A3, A1 = m * beta + I_z * alpha, alpha * base["k_psi"] + beta * k11
    delta = m * base["k_psi"] - I_z * k11
    D = A3**2 * gamma / (a * r0) - delta**2
    dV2 = alpha * A3 / D + 2 * m * delta * A1 * A3 / D**2
    exact = dV2 / (2 * ref.speed) * 2 * case.primary.d_p**2
    assert table.row("primary.k_x_p").dV_dp == pytest.approx(exact, rel=RTOL)

    # the others by central differences of the closed form
    d2 = 2 * case.primary.d_p**2
    for path, key, factor in (("wheelset.gamma", "gamma", 1.0), ("primary.k_y_p", "k_y", 2.0),
                              ("wheelset.m_w", "m", 1.0), ("wheelset.W", "W", 1.0), ("creep.f11", "f11", 1.0),
                              ("primary.k_x_p", "k_psi", d2)):
        h = 1e-6 * base[key]
        fd = (textbook_critical_speed(**_routh_hurwitz(case, **{key: base[key] + h})).speed
              - textbook_critical_speed(**_routh_hurwitz(case, **{key: base[key] - h})).speed) / (2 * h)
        assert table.row(path).dV_dp == pytest.approx(fd * factor, rel=RTOL), path


# ------------------------------------------------------------------------------- an identity
@pytest.mark.parametrize("name, paths", [
    ("suspended_wheelset_textbook", ["wheelset.m_w", "wheelset.I_x_w", "wheelset.I_z_w", "wheelset.W",
                                     "primary.k_x_p", "primary.k_y_p", "creep.f11", "creep.f33"]),
    # creep from Hertz-Kalker: f ~ E^(1/3) W^(2/3), so scaling E with W scales the creep coefficients
    ("suspended_wheelset_exact", ["wheelset.m_w", "wheelset.I_x_w", "wheelset.I_y_w", "wheelset.I_z_w",
                                  "wheelset.W", "primary.k_x_p", "primary.k_y_p", "material.E"]),
])
def test_force_scale_elasticities_sum_to_zero(name, paths):
    table = case_sensitivities(load_case(name), paths, speed_family)
    assert abs(sum(r.elasticity for r in table.rows)) < 1e-8
    assert max(abs(r.elasticity) for r in table.rows) > 0.1  # not trivially zero


# ------------------------------------------------------------------------------------ failures
def test_eigenvalue_matching_and_failures():
    case = load_case("suspended_wheelset_exact")
    family = speed_family(case)
    V_cr = _critical_speed(case)
    lam, v, w = crossing_eigenpair(family, V_cr)
    lam_f, _, _ = crossing_eigenpair(family, V_cr, frequency_hz=lam.imag / (2 * math.pi) * 1.01)
    assert lam_f == lam
    A = family.state_matrix(V_cr)
    assert np.linalg.norm(A @ v - lam * v) < 1e-10 * np.linalg.norm(A) * np.linalg.norm(v)
    assert np.linalg.norm(w.conj() @ A - lam * w.conj()) < 1e-10 * np.linalg.norm(A) * np.linalg.norm(w)
    with pytest.raises(ValueError, match="not a crossing"):
        crossing_eigenpair(family, 0.7 * V_cr)
    # another mode's frequency: that mode is not on the boundary
    others = np.linalg.eigvals(A)
    other = others[(others.imag > 0) & (abs(others - lam) > 1.0)][0]
    with pytest.raises(ValueError, match="not a crossing"):
        crossing_eigenpair(family, V_cr, frequency_hz=other.imag / (2 * math.pi))

    family_of = case_family_of(case, speed_family)
    base = case_parameters(case, ["wheelset.gamma", "primary.c_x_p"])
    with pytest.raises(ValueError, match="absolute step"):
        critical_speed_sensitivities(family_of, base, V_cr, paths=["primary.c_x_p"])
    with pytest.raises(ValueError, match="not among"):
        critical_speed_sensitivities(family_of, base, V_cr, paths=["wheelset.a"])
    with pytest.raises(CaseError):  # a step that leaves the valid range: with_parameters says so
        critical_speed_sensitivities(family_of, base, V_cr, paths=["primary.c_x_p"], steps={"primary.c_x_p": 10.0})


def test_derived_parameter_must_be_written():
    case = with_parameters(load_case("suspended_wheelset_textbook"), {"wheelset.W": None})  # W = m_w g
    with pytest.raises(ValueError, match="derived"):
        case_parameters(case, ["wheelset.W"])


def test_generic_family_of():
    # critical_speed_sensitivities needs nothing of a case: a two-parameter family of the textbook
    # equations (railcore only), checked against the closed form's differences.
    from validation.routh_hurwitz import textbook_matrices

    base = dict(m=1022.0, I_z=678.0, f11=3.9544e6, f33=3.5584e6, a=0.7163, r0=0.4572, gamma=0.05,
                W=133400.0, k_y=2e6, k_psi=2 * 0.5e6 * 0.62**2)

    def family_of(params: dict) -> LaurentSpeedFamily:
        return textbook_matrices(**{**base, **params})

    ref = textbook_critical_speed(**base)
    table = critical_speed_sensitivities(family_of, {"gamma": 0.05, "k_y": 2e6}, ref.speed,
                                         frequency_hz=ref.frequency_hz)
    for key in ("gamma", "k_y"):
        h = 1e-6 * base[key]
        fd = (textbook_critical_speed(**{**base, key: base[key] + h}).speed
              - textbook_critical_speed(**{**base, key: base[key] - h}).speed) / (2 * h)
        assert table.row(key).dV_dp == pytest.approx(fd, rel=RTOL)
