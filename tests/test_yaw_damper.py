"""The Maxwell yaw damper (law A2) in both vehicle models (``docs/vehicle_model.md``, "Yaw dampers
(Maxwell elements)").

- The native element against the law entry by entry: points rotated with the bodies by hand
  (R_z R_y R_x, independent of the DeNOC chains), the law's force applied there and projected by
  the points' own Jacobians (virtual work), to 1e-10 of the force (complex-step Jacobians on both
  sides: rounding only).
- Its linearization (K, F, G, H, E) against the complex step of the whole residual and rates
  (1e-10 relative: rounding).
- Closed forms on a cone bogie with its dampers to the fixed body: the damper's K is the K of a
  parallel spring k along x at the same points (exact: at s = 0 the spring's law), and the
  eigenvalues go to those of that parallel spring as c -> infinity and to those without the
  damper as c -> 0, both to 1e-6 (the misfit is first order in k / (c |lambda|) and in c: it is
  measured to fall 100 times for a 100 times larger c, resp. smaller); c = 0 is no element.
- Native vs Exudyn (massless junction condensed into the state): the first-order blocks entry
  by entry (1e-4 of the largest entry: the Exudyn linearization is about its elastic-contact
  steady state, 1.9 mm back, and its Jacobians numerical), and the linear critical speed within
  0.1 % on a cone bogie with yaw dampers and on high_speed_car (what remains is the contact's
  1/k_n offset: measured 2e-5 on the cone bogie at 4e11 N/m, 1.6e-4 on high_speed_car at 1.6e11).
"""

from __future__ import annotations

import dataclasses
import tomllib
from importlib import resources

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import exudyn_models.vehicle as ev
import native_model.vehicle.linearization as nvl
from exudyn_models.wheelset import ContactSettings
from native_model.vehicle.equations_of_motion import damper_residual, residual, states
from native_model.vehicle.maxwell import damper_rates
from native_model.vehicle.model import vehicle_model
from railcore.case_file import case_from_mapping, load_case
from railcore.critical_speed import find_critical_speeds
from railcore.errors import ModelError
from railcore.vehicle_assembly import SpringDamper, maxwell_force, maxwell_rate

PAIR = ("w1.y", "w1.psi")
DAMPER = {"c_yd": 2.0e5, "k_yd": 8.82e6, "l_y_yd": 1.35}
_H = 1e-30


def cone_case(name: str, damper=DAMPER, f12: float = 1.5e4):
    """The built-in bogie or car on cones (gamma 0.15, a 0.75 m) with yaw dampers ``damper``
    (read from its TOML: loading the case would build its profile contact tables)."""
    tables = tomllib.loads((resources.files("railcore.cases") / f"{name}.toml").read_text(encoding="utf-8"))
    tables.pop("profiles")
    tables.pop("material")
    tables["wheelset"] = {**tables["wheelset"], "profile": "conical", "gamma": 0.15, "a": 0.75}
    tables["creep"] = {"f11": 1.06e7, "f12": f12, "f22": 0.0, "f33": 1.28e7}
    if damper is not None:
        tables["yaw_damper"] = dict(damper)
    return case_from_mapping(tables, f"cone {name} with yaw dampers")


def without_dampers(model):
    assembly = dataclasses.replace(model.assembly, dampers=())
    return dataclasses.replace(model, assembly=assembly)


def _complex_jacobian(f, x0):
    cols = []
    for k in range(x0.size):
        x = x0.astype(complex)
        x[k] += 1j * _H
        cols.append(np.imag(f(x)) / _H)
    return np.column_stack(cols)


# --------------------------------------------------------------------------------------------------
# The native element against law (A2)
# --------------------------------------------------------------------------------------------------

def _rotation(phi, chi, psi):
    c, s = np.cos, np.sin
    Rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    Ry = np.array([[c(chi), 0, s(chi)], [0, 1, 0], [-s(chi), 0, c(chi)]])
    Rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    return Rz @ Ry @ Rx


def _point_displacement(body, arm, q_body):
    """u of a body point by hand: (x, y, z) + R(phi, chi, psi) a - a, locked coordinates 0."""
    v = dict.fromkeys(("x", "y", "z", "phi", "chi", "psi"), 0.0)
    v.update(zip(body.coordinates, q_body))
    return np.array([v["x"], v["y"], v["z"]]) + _rotation(v["phi"], v["chi"], v["psi"]) @ arm - arm


def test_native_damper_follows_law_A2_entry_by_entry():
    model = vehicle_model(cone_case("manchester_car"))
    assert len(model.dampers) == 4 and all(d.upper == "c" for d in model.dampers)
    sl, n = model.slices(), model.n_dof
    rng = np.random.default_rng(3)
    q, q_dot = 2e-3 * rng.standard_normal(n), 0.05 * rng.standard_normal(n)
    s = 1e-3 * rng.standard_normal(len(model.dampers))
    sts = states(model, q, q_dot, 30.0)
    total = np.zeros(n)
    for i, d in enumerate(model.dampers):
        lo, up = model.assembly.body(d.lower), model.assembly.body(d.upper)

        def u(body, arm):
            return lambda x: _point_displacement(body, arm, x)

        u_l, u_u = u(lo, d.arm_lower)(q[sl[lo.name]]), u(up, d.arm_upper)(q[sl[up.name]])
        elongation = d.axis @ (u_l - u_u)
        f_l = maxwell_force(d, elongation, s[i])
        expected = np.zeros(n)
        # virtual work: Q = (du/dq)^T f at each point; the residual part is -Q
        expected[sl[lo.name]] -= _complex_jacobian(u(lo, d.arm_lower), q[sl[lo.name]]).T @ f_l
        expected[sl[up.name]] -= _complex_jacobian(u(up, d.arm_upper), q[sl[up.name]]).T @ (-f_l)
        r_l, r_u = damper_residual(model, i, (model.part(d.lower), sts[model.index(d.lower)]),
                                   (model.part(d.upper), sts[model.index(d.upper)]), s[i])
        got = np.zeros(n)
        got[sl[lo.name]] += r_l
        got[sl[up.name]] += r_u
        scale = np.max(np.abs(f_l))
        assert scale > 1e3  # the element is stretched well beyond round-off
        np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-10 * scale)
        assert damper_rates(model, sts, s)[i] == pytest.approx(maxwell_rate(d, elongation, s[i]), rel=1e-12)
        total += expected
    # the whole residual: the dampers' parts are what it adds to the vehicle without them
    z = np.zeros(n)
    added = residual(model, q, q_dot, z, 30.0, s=s) - residual(without_dampers(model), q, q_dot, z, 30.0)
    np.testing.assert_allclose(added, total, rtol=0.0, atol=1e-9 * np.max(np.abs(total)))


def test_native_first_order_blocks_are_the_derivatives_of_the_equations():
    """K, C (the dampers' part included), F = d(V2)/ds and G, H, E of the rates (Y3), against the
    complex step of the whole residual and of :func:`damper_rates`."""
    model = vehicle_model(cone_case("manchester_car"))
    V, n, m = 40.0, model.n_dof, len(model.dampers)
    lin = nvl.linearize(model, V)
    fo = lin.first_order
    assert fo.names == tuple(d.name for d in model.dampers) and lin.n_states == 2 * n + m
    z, zs = np.zeros(n), np.zeros(m)
    C, K = nvl.full_jacobians(model, V)
    F = _complex_jacobian(lambda s: residual(model, z, z, z, V, s=s), zs)
    G = _complex_jacobian(lambda q: damper_rates(model, states(model, q, z, V), zs), z)
    H = _complex_jacobian(lambda qd: damper_rates(model, states(model, z, qd, V), zs), z)
    E = _complex_jacobian(lambda s: damper_rates(model, states(model, z, z, V), s), zs)
    for name, got, want in (("K", lin.K, K), ("C", lin.C, C), ("F", fo.F, F), ("G", fo.G, G), ("E", fo.E, E)):
        np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-10 * np.max(np.abs(want)), err_msg=name)
    np.testing.assert_array_equal(fo.H, H)
    assert not np.any(H)  # the law has no velocity term
    d = model.dampers[0]
    np.testing.assert_allclose(np.diag(fo.E), -d.k / d.c, rtol=1e-14)


# --------------------------------------------------------------------------------------------------
# Closed forms: c -> infinity (a series spring), c -> 0 (no element)
# --------------------------------------------------------------------------------------------------

V_LIMIT = 60.0


def _bogie(c):
    return vehicle_model(cone_case("manchester_bogie", {**DAMPER, "c_yd": c}))


@pytest.fixture(scope="module")
def limits():
    damped = _bogie(1.0)
    assert all(d.upper is None for d in damped.dampers)  # to the fixed body
    plain = without_dampers(damped)
    springs = tuple(SpringDamper(d.name, d.upper, d.lower, d.arm_upper, d.arm_lower, d.k * d.axis, np.zeros(3),
                                 np.zeros(3)) for d in damped.dampers)
    assembly = dataclasses.replace(plain.assembly, elements=plain.assembly.elements + springs)
    parallel = dataclasses.replace(plain, assembly=assembly, elements=assembly.elements)
    return {"plain": nvl.linearize(plain, V_LIMIT), "parallel": nvl.linearize(parallel, V_LIMIT)}


def _misfit(system, reference, drop: str) -> float:
    """Worst |lambda - lambda_ref| / max(|lambda_ref|, 1 1/s) after dropping the dampers' own
    eigenvalues (the m smallest for a stiff dashpot, the m largest for a soft one)."""
    lam = np.linalg.eigvals(system.state_matrix())
    m = system.first_order.n_states
    order = np.argsort(np.abs(lam))
    lam = lam[order[m:]] if drop == "smallest" else lam[order[:-m]]
    ref = np.linalg.eigvals(reference.state_matrix())
    cost = np.abs(lam[:, None] - ref[None, :])
    i, j = linear_sum_assignment(cost)
    return float(np.max(cost[i, j] / np.maximum(np.abs(ref[j]), 1.0)))


def test_damper_stiffness_is_the_parallel_spring_at_any_c(limits):
    for c in (1e-2, 2e5, 1e14):
        np.testing.assert_array_equal(nvl.linearize(_bogie(c), V_LIMIT).K, limits["parallel"].K)


def test_stiff_dashpot_is_a_series_spring_and_soft_dashpot_no_element(limits):
    stiff = {c: _misfit(nvl.linearize(_bogie(c), V_LIMIT), limits["parallel"], "smallest") for c in (1e12, 1e14)}
    soft = {c: _misfit(nvl.linearize(_bogie(c), V_LIMIT), limits["plain"], "largest") for c in (1.0, 1e-2)}
    assert stiff[1e14] < 1e-6 and soft[1e-2] < 1e-6
    # first order in 1/c and in c: the misfit falls with the parameter, 100 times per factor 100
    assert 30.0 < stiff[1e12] / stiff[1e14] < 300.0
    assert 30.0 < soft[1.0] / soft[1e-2] < 300.0


def test_zero_damping_is_no_element(limits):
    model = _bogie(0.0)
    assert model.dampers == ()
    lin = nvl.linearize(model, V_LIMIT)
    assert lin.first_order is None
    np.testing.assert_array_equal(lin.K, limits["plain"].K)
    np.testing.assert_array_equal(lin.C, limits["plain"].C)


# --------------------------------------------------------------------------------------------------
# Native vs Exudyn
# --------------------------------------------------------------------------------------------------

def _critical(family, lo, hi, n_scan):
    r = find_critical_speeds(family, lo, hi, n_scan=n_scan, tol=1e-4, coordinate_pair=PAIR)
    assert r.critical_speed is not None
    return r.critical_speed.speed


def test_exudyn_first_order_blocks_equal_the_native():
    case = cone_case("manchester_bogie")
    native = nvl.linearize(vehicle_model(case), 60.0)
    exudyn = ev.linearize(case, 60.0, ContactSettings(k_n=4e11))
    n = native.n_dof
    assert exudyn.coordinates[:n] == native.coordinates and exudyn.first_order.names == native.first_order.names
    fn, fe = native.first_order, exudyn.first_order
    for name, a, b, extra in (("F", fn.F, fe.F[:n], fe.F[n:]), ("G", fn.G, fe.G[:, :n], fe.G[:, n:])):
        np.testing.assert_allclose(b, a, rtol=0.0, atol=1e-4 * np.max(np.abs(a)), err_msg=name)
        assert not np.any(extra), name  # nothing on the contact's z, phi
    np.testing.assert_allclose(fe.E, fn.E, rtol=1e-9)
    assert not np.any(fe.H)  # the condensation's state is the dashpot elongation


def test_cone_bogie_with_yaw_dampers_native_equals_exudyn():
    case = cone_case("manchester_bogie")
    native = _critical(nvl.speed_family(case), 150.0, 220.0, 4)
    exudyn = _critical(ev.ExudynVehicleSpeedFamily(case, ContactSettings(k_n=4e11)), 150.0, 220.0, 4)
    assert exudyn == pytest.approx(native, rel=1e-3)
    assert native > 1.5 * 97.05  # the dampers stabilize the 97.05 m/s bogie (test_vehicle_cross_validation)


def test_high_speed_car_native_equals_exudyn():
    case = load_case("high_speed_car")
    native = _critical(nvl.speed_family(case), 360.0, 390.0, 3)
    exudyn = _critical(ev.ExudynVehicleSpeedFamily(case, ContactSettings(k_n=1.6e11)), 360.0, 390.0, 3)
    assert exudyn == pytest.approx(native, rel=1e-3)

