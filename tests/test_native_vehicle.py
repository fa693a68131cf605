"""The native DeNOC vehicle model (native_model.vehicle): bogies and cars as a forest of chains.

References, each independent of the model's assembly of the equations:
- the suspended wheelset's own linearization (native_model.wheelset) for the one-wheelset vehicle;
- the complex-step Jacobian of the whole residual for the part-by-part linearization;
- the textbook lateral equations of a bogie and a car, a sympy Lagrangian written out below;
- limiting cases: a car on a carbody of huge inertia is its bogies under a fixed body, a bogie on
  a frame of huge inertia is its wheelsets suspended from a fixed frame.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from vehicle_cases import CONE_BOGIE, CONE_CAR
import sympy as sp

from native_model.vehicle.equations_of_motion import accelerations, residual
from native_model.vehicle.floating_chain import floating_chain
from native_model.vehicle.linearization import (
    check_reference_equilibrium,
    full_jacobians,
    linearize,
    speed_family,
)
from native_model.vehicle.model import vehicle_model
from native_model.wheelset.equations_of_motion import wheelset_model
from native_model.wheelset.linearization import linearize as wheelset_linearize
from native_model.wheelset.linearization import speed_family as wheelset_speed_family
from railcore.case_file import case_from_mapping, load_case
from railcore.critical_speed import find_critical_speeds
from railcore.errors import ModelError
from railcore.parameters import GRAVITY

#: The shared conical car and bogie (tests/vehicle_cases.py); this file searches up to 100 m/s.
CAR = {**copy.deepcopy(CONE_CAR), "speed": {"V_min": 5.0, "V_max": 100.0}}
BOGIE = {**copy.deepcopy(CONE_BOGIE), "speed": {"V_min": 5.0, "V_max": 100.0}}

SUSPENDED = ("suspended_wheelset_textbook", "suspended_wheelset_exact", "s1002_uic60_wheelset")


def case_of(base, kinematics="exact", **changes):
    data = copy.deepcopy(base)
    data["case"]["kinematics"] = kinematics
    for path, value in changes.items():
        table, key = path.split(".")
        data[table][key] = value
    return case_from_mapping(data, f"{data['case']['name']}.toml")


def assert_matrix_close(got, want, rtol, what=""):
    """Entry-wise |got - want| <= rtol max|want| (the matrices mix units; the scale is the largest)."""
    scale = np.max(np.abs(want))
    err = np.max(np.abs(got - want))
    assert err <= rtol * scale, f"{what}: max error {err:.3g} > {rtol:g} x {scale:.3g}"


# --------------------------------------------------------------------------------------------------
# the one-wheelset vehicle is the suspended wheelset
# --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", SUSPENDED)
def test_one_wheelset_vehicle_equals_the_suspended_wheelset(name):
    # The vehicle path puts m_w g at the centre and (W - m_w g)/2 at each axlebox where the
    # wheelset puts W at the centre: equal to rounding (the axlebox moments cancel pairwise), and
    # both linearizations are complex-step exact, so 1e-9 relative is rounding with a wide margin.
    case = load_case(name)
    model = vehicle_model(case)
    reference = wheelset_model(case)
    for V in (20.0, 70.0):
        lin = linearize(model, V)
        ref = wheelset_linearize(reference, V)
        cols = [("x", "y", "psi").index(c.split(".")[1]) for c in lin.coordinates]
        for m in "MCK":
            assert_matrix_close(getattr(lin, m), getattr(ref, m)[np.ix_(cols, cols)], 1e-9, f"{name} {m}")
    # the textbook vehicle has no wheelset x (locked); its critical speed is that of (y, psi)
    s = case.speed
    got = find_critical_speeds(speed_family(model), s.V_min, s.V_max, n_scan=s.n_scan).critical_speed
    want = find_critical_speeds(wheelset_speed_family(reference), s.V_min, s.V_max, n_scan=s.n_scan).critical_speed
    assert got is not None and want is not None
    # brentq refines each to 1e-6 m/s
    assert got.speed == pytest.approx(want.speed, abs=3e-6)


# --------------------------------------------------------------------------------------------------
# part-by-part linearization against the whole residual
# --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("base,kinematics", [(BOGIE, "exact"), (CAR, "exact"), (CAR, "textbook"),
                                             ("manchester_bogie", "exact")])
def test_part_linearization_equals_full_complex_step(base, kinematics):
    # Both are complex-step derivatives of the same sums, in a different order: they agree to
    # rounding (~1e-16 of the largest entry); 1e-10 relative is the required bound.
    case = load_case(base) if isinstance(base, str) else case_of(base, kinematics)
    model = vehicle_model(case)
    lin = linearize(model, 45.0)
    C, K = full_jacobians(model, 45.0)
    assert_matrix_close(lin.C, C, 1e-10, "C")
    assert_matrix_close(lin.K, K, 1e-10, "K")
    # the mass matrix is block diagonal, one block per chain of the forest
    sl = model.slices()
    for a in sl.values():
        for b in sl.values():
            if a != b:
                assert np.all(lin.M[a, b] == 0.0)


def test_uneven_symmetric_vehicle_centred_pose_is_an_equilibrium():
    # CG offsets along x keep the lateral symmetry: the preloads balance the weights and the
    # centred contact has no creepage. Residual scale: the axle load ~1e5 N; rounding ~1e-11.
    model = vehicle_model(case_of(CAR))
    assert check_reference_equilibrium(model, 30.0) <= 1e-12 * np.max(model.assembly.vehicle.axle_loads) * 10
    n = model.n_dof
    # the longitudinal creep at the centred run is f33 (1e7 N) times a rounding-level creepage
    # (1e-16): 1e-9 N on 1500 kg, ~1e-12 m/s^2
    assert np.max(np.abs(accelerations(model, np.zeros(n), np.zeros(n), 30.0))) <= 1e-10


def test_non_equilibrium_reference_is_refused_naming_the_coordinate():
    model = vehicle_model(case_of(BOGIE))
    e = model.elements[-1]  # secondary.b1.right: a lateral preload pushes the frame sideways
    wrong = dataclasses.replace(e, preload=e.preload + np.array([0.0, 500.0, 0.0]))
    model = dataclasses.replace(model, elements=model.elements[:-1] + (wrong,))
    with pytest.raises(ModelError, match=r"not an equilibrium .* in b1\.y\. .*Newton search"):
        linearize(model, 30.0, steady="centred")


def test_accelerations_solve_the_residual():
    # block-diagonal solve against the residual with the wheelsets' S_dot q_dot; rounding only
    model = vehicle_model(case_of(CAR))
    rng = np.random.default_rng(3)
    n = model.n_dof
    q = 1e-3 * rng.standard_normal(n)
    qd = 1e-2 * rng.standard_normal(n)
    qdd = accelerations(model, q, qd, 40.0)
    r = residual(model, q, qd, qdd, 40.0, convective=True)
    assert np.max(np.abs(r)) <= 1e-8 * np.max(model.assembly.vehicle.axle_loads)


# --------------------------------------------------------------------------------------------------
# the textbook twin: the classical lateral equations, written out
# --------------------------------------------------------------------------------------------------

def _rz(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def _rx(a):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def textbook_lateral_equations(vehicle, V):
    """M, C, K of the textbook lateral model of ``vehicle`` (railcore.vehicle.Vehicle) at V (m/s).

    Coordinates: wheelsets (y, psi), frames and carbody (y, phi, psi), in that order. Small-motion
    kinetic energy with the inertias about the CGs; potential energy of the springs, -f_0 . du +
    k du^2 / 2 per axis with du the relative displacement of the attachment points (exact
    rotations R_z(psi) R_x(phi) about each CG, z held), which carries the preloads' geometric
    roll stiffness; the textbook wheelset's gravitational stiffness W gamma / a; Rayleigh
    dissipation c du_dot^2 / 2; the textbook wheelset's linear creep forces.
    """
    g = GRAVITY
    q, mass, bodies = [], [], {}

    def coords(name, *names):
        s = [sp.Symbol(f"{name}.{c}") for c in names]
        q.extend(s)
        return s

    for j, (w, x) in enumerate(zip(vehicle.wheelsets, vehicle.wheelset_x), start=1):
        y, psi = coords(f"w{j}", "y", "psi")
        ref = sp.Matrix([x, 0, w.r_0])
        bodies[f"w{j}"] = (ref, ref + sp.Matrix([0, y, 0]), _rz(psi))
        mass += [w.m_w, w.I_z_w]
    for b in vehicle.bogies:
        y, phi, psi = coords(b.name, "y", "phi", "psi")
        ref = sp.Matrix([b.x + b.dx_b, 0, b.h_b])
        bodies[b.name] = (ref, ref + sp.Matrix([0, y, 0]), _rz(psi) * _rx(phi))
        mass += [b.m_b, b.I_x_b, b.I_z_b]
    c = vehicle.carbody
    if c is not None:
        y, phi, psi = coords("c", "y", "phi", "psi")
        ref = sp.Matrix([c.dx_c, 0, c.h_c])
        bodies["c"] = (ref, ref + sp.Matrix([0, y, 0]), _rz(psi) * _rx(phi))
        mass += [c.m_c, c.I_x_c, c.I_z_c]

    def displacement(name, point):
        if name is None:
            return sp.zeros(3, 1)
        ref, pos, R = bodies[name]
        arm = sp.Matrix(point) - ref
        return pos - ref + (R - sp.eye(3)) * arm

    springs = []  # (lower, upper, point, k, c, vertical preload on the lower body)
    for p in vehicle.primary:
        w = vehicle.wheelset(p.wheelset)
        load = 0.5 * (w.W - w.m_w * g)
        springs.append((f"w{p.wheelset}", None if p.bogie is None else f"b{p.bogie}",
                        [vehicle.wheelset_x[p.wheelset - 1], p.y, p.h_p],
                        (p.k_x_p, p.k_y_p, p.k_z_p), (p.c_x_p, p.c_y_p, p.c_z_p), load))
    for s in vehicle.secondary:
        b = vehicle.bogie(s.bogie)
        if c is not None:
            share = c.m_c * g * (c.l_x_c + (1 if s.bogie == 1 else -1) * c.dx_c) / (2 * c.l_x_c)
        else:
            share = vehicle.fixed_body.W_c
        springs.append((b.name, "c" if c is not None else None, [b.x, s.y, s.h_s],
                        (s.k_x_s, s.k_y_s, s.k_z_s), (s.c_x_s, s.c_y_s, s.c_z_s), 0.5 * share))

    U = 0
    C = sp.zeros(len(q), len(q))
    zero = {s: 0 for s in q}
    for lower, upper, point, k, cc, load in springs:
        du = displacement(lower, point) - displacement(upper, point)
        U += load * du[2] + sum(ki * di ** 2 for ki, di in zip(k, du)) / 2
        J = du.jacobian(q).subs(zero)
        C += J.T * sp.diag(*cc) * J
    for j, w in enumerate(vehicle.wheelsets, start=1):
        U += w.W * w.gamma / w.a * sp.Symbol(f"w{j}.y") ** 2 / 2
    K = sp.hessian(U, q).subs(zero)

    # creep: Q_y = -2 f11 (y'/V - psi) - 2 f12 psi'/V,
    #        Q_psi = -2 f33 a (a psi'/V + gamma y / r0) + 2 f12 (y'/V - psi) - 2 f22 psi'/V
    n = len(q)
    K_cr, C_cr = np.zeros((n, n)), np.zeros((n, n))
    for j, w in enumerate(vehicle.wheelsets, start=1):
        f = vehicle.creep[j - 1].left.coefficients
        iy, ip = q.index(sp.Symbol(f"w{j}.y")), q.index(sp.Symbol(f"w{j}.psi"))
        C_cr[iy, iy] += 2 * f.f11 / V
        K_cr[iy, ip] += -2 * f.f11
        C_cr[iy, ip] += 2 * f.f12 / V
        C_cr[ip, ip] += 2 * f.f33 * w.a ** 2 / V + 2 * f.f22 / V
        K_cr[ip, iy] += 2 * f.f33 * w.a * w.gamma / w.r_0
        C_cr[ip, iy] += -2 * f.f12 / V
        K_cr[ip, ip] += 2 * f.f12
    names = tuple(str(s) for s in q)
    return (np.diag(mass), np.array(C, dtype=float) + C_cr, np.array(K, dtype=float) + K_cr, names)


@pytest.mark.parametrize("base", [BOGIE, CAR])
def test_textbook_twin_equals_the_textbook_lateral_equations(base):
    # Both sides are exact linearizations of the same model (complex step; sympy in floats), so
    # they agree to rounding of the largest entries (~1e7 N/m): 1e-9 relative is ample.
    case = case_of(base, "textbook")
    model = vehicle_model(case)
    V = 37.0
    lin = linearize(model, V)
    M, C, K, names = textbook_lateral_equations(case.vehicle, V)
    assert lin.coordinates == names
    for got, want, what in ((lin.M, M, "M"), (lin.C, C, "C"), (lin.K, K, "K")):
        assert_matrix_close(got, want, 1e-9, what)


# --------------------------------------------------------------------------------------------------
# limiting cases
# --------------------------------------------------------------------------------------------------

def heavy(model, body, factor=1e6):
    """``model`` with the inertia (mass and moments) of ``body`` times ``factor``, its weight kept.

    The limit meant is dynamic: a body 1e6 times heavier would also load the suspension with 1e6
    times its weight, tipping the frames over on the springs below them (an inverted pendulum)
    and changing the axle loads. The chain's mass is the inertia; gravity reads the body's mass.
    """
    parts = []
    for p in model.parts:
        if p.body.name == body:
            b = p.body
            p = dataclasses.replace(p, chain=floating_chain(b.name, factor * b.mass,
                                                            tuple(factor * i for i in b.inertia), b.position))
        parts.append(p)
    return dataclasses.replace(model, parts=tuple(parts))


def critical(family, V_min=5.0, V_max=150.0):
    result = find_critical_speeds(family, V_min, V_max, n_scan=60)
    assert result.critical_speed is not None, result.status
    return result.critical_speed.speed


def test_car_on_a_carbody_of_huge_inertia_hunts_as_its_bogie_under_a_fixed_body():
    # A laterally and longitudinally symmetric car: both bogies equal, each loaded by half the
    # carbody's weight. The carbody's motion scales with 1/1e6 of its inertia, and so the coupling
    # of the bogies through it: 1e-4 relative leaves two orders of margin.
    car_data = copy.deepcopy(CAR)
    car_data["bogie"] = {k: v for k, v in car_data["bogie"].items() if k not in ("b2", "dx_b")}
    car_data["wheelset"] = {k: v for k, v in car_data["wheelset"].items() if k != "w3"}
    car_data["carbody"]["dx_c"] = 0.0
    car = case_of(car_data)
    c = car.vehicle.carbody
    bogie_data = copy.deepcopy(car_data)
    bogie_data["case"]["model"] = "bogie"
    bogie_data["carbody"] = {"l_y_c": c.l_y_c, "W_c": 0.5 * c.m_c * GRAVITY}
    bogie = case_of(bogie_data)
    np.testing.assert_allclose(bogie.vehicle.axle_loads, car.vehicle.axle_loads[:2], rtol=1e-14)
    speeds = (20.0, 40.0, 80.0)
    V_car = critical(speed_family(heavy(vehicle_model(car), "c"), speeds))
    V_bogie = critical(speed_family(vehicle_model(bogie), speeds))
    assert V_car == pytest.approx(V_bogie, rel=1e-4)


def test_bogie_on_a_frame_of_huge_inertia_hunts_as_a_suspended_wheelset():
    # The frame hardly moves, so each wheelset hunts on its two axleboxes tied to a fixed frame:
    # the suspended wheelset with the same wheelset, primary per axlebox, d_p = l_y_b and
    # W = the axle load (primary at the axle height, as the suspended wheelset's). The heavy
    # frame keeps slow modes of its own (~0.07 rad/s, the frame carried by the creep forces
    # through the stiff primary; unstable at every speed for this frame, Re ~ 0.03 1/s), so the
    # comparison is on the spectrum: each eigenvalue of the suspended wheelset appears twice (two
    # equal wheelsets), and at the suspended wheelset's critical speed the bogie has its marginal
    # pair there too.
    data = copy.deepcopy(BOGIE)
    data["bogie"] = {k: v for k, v in data["bogie"].items() if k != "dx_b"}
    data["primary"] = {k: v for k, v in data["primary"].items() if k != "h_p"}
    # the suspended wheelset of suspended_wheelset_exact's primary stiffness hunts in the range
    data["primary"].update(k_x_p=0.5e6, k_y_p=1.0e6)
    bogie = case_of(data)
    v = bogie.vehicle
    w, p = v.wheelset(1), v.primary_of(1, "left")
    wheelset = case_from_mapping({
        "case": {"name": "sw", "model": "suspended_wheelset", "kinematics": "exact"},
        "wheelset": {"m_w": w.m_w, "I_x_w": w.I_x_w, "I_y_w": w.I_y_w, "I_z_w": w.I_z_w, "r_0": w.r_0,
                     "a": w.a, "W": w.W, "profile": "conical", "gamma": w.gamma},
        "creep": {k: data["creep"][k] for k in ("f11", "f12", "f22", "f33")},
        "primary": {"k_x_p": p.k_x_p, "k_y_p": p.k_y_p, "k_z_p": p.k_z_p, "c_x_p": p.c_x_p, "c_y_p": p.c_y_p,
                    "c_z_p": p.c_z_p, "d_p": v.bogie(1).l_y_b},
        "speed": {"V_min": 5.0, "V_max": 150.0},
    })
    assert v.axle_loads == pytest.approx([wheelset.wheelset.W] * 2, rel=1e-15)
    family = wheelset_speed_family(wheelset)
    V_cr = critical(family)
    heavy_bogie = heavy(vehicle_model(bogie), "b1")
    for V in (20.0, 60.0, V_cr, 120.0):
        lam_b = np.linalg.eigvals(linearize(heavy_bogie, V).state_matrix())
        for lam in np.linalg.eigvals(family.state_matrix(V)):
            d = np.sort(np.abs(lam_b - lam))
            # the coupling grows as a mode's rate nears the frame's 0.07 rad/s: the hunting and
            # creep-damped modes (|lambda| > 5 1/s) within 1e-5 (measured <= 2.3e-6), the slow
            # overdamped yaw-lateral mode (~1 1/s) within 1e-2 (measured 1e-3)
            tol = 1e-5 if abs(lam) > 5.0 else 1e-2
            assert d[1] <= tol * abs(lam), (V, lam, d[:2])
        if V == V_cr:
            hunting = lam_b[np.abs(lam_b.imag) > 1.0]
            assert np.min(np.abs(hunting.real)) <= 1e-5 * np.max(np.abs(hunting))


# --------------------------------------------------------------------------------------------------
# the built-in bogie and car
# --------------------------------------------------------------------------------------------------

def test_manchester_bogie_and_car_hunt_in_their_speed_range():
    # Values as measured are in docs/vehicle_model.md (not pinned here). What must hold: both
    # lose stability inside the case's range, and the car, whose 32 t carbody hardly moves in a
    # 5 Hz bogie mode, within a few per cent of its bogie under a fixed body (measured 1.5 %).
    out = {}
    for name in ("manchester_bogie", "manchester_car"):
        case = load_case(name)
        s = case.speed
        result = find_critical_speeds(speed_family(case), s.V_min, s.V_max, n_scan=s.n_scan)
        crit = result.critical_speed
        assert crit is not None and s.V_min < crit.speed < s.V_max
        out[name] = crit
    assert out["manchester_car"].speed == pytest.approx(out["manchester_bogie"].speed, rel=0.05)
    assert out["manchester_car"].frequency_hz == pytest.approx(out["manchester_bogie"].frequency_hz, rel=0.05)
