"""The Exudyn vehicle (exudyn_models.vehicle) against railcore's law, the Exudyn wheelset and physics.

Tolerances
----------
* Element forces vs law (A1): 1e-9 relative to the largest force entry. The element is Exudyn's
  CartesianSpringDamper evaluated in double precision; the expected force is computed here from
  the node outputs; only round-off separates them (measured ~1e-13).
* One-wheelset vehicle vs exudyn_models.wheelset: 1e-9 relative (M, C, K and eigenvalues). Both
  build the same Exudyn body and contact function; the vehicle splits the dead load W into
  gravity and two axlebox preloads, so only the summation order differs, which Exudyn's
  numerical Jacobians (relative step ~1e-7) can amplify from 1e-16 to about 1e-9. Measured: 0.
* Static equilibrium: the preloads balance frames and carbody to round-off (1e-9 of the weight).
* Time response vs the linear system: 2 % of the initial offset over 0.6 s (generalized-alpha at
  2 ms has a period error ~(omega h)^2 / 12 ~ 3e-4 on the hunting mode and damps the stiff
  contact modes, which the linear solution keeps; a 0.1 mm offset keeps the creep linear).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

import exudyn as exu

from railcore.case_file import case_from_mapping, load_case
from railcore.contact_model import ContactForceModel
from railcore.critical_speed import find_critical_speeds
from railcore.vehicle_assembly import assemble, spring_damper_force

import exudyn_models.vehicle as ev
import exudyn_models.wheelset as ew
from exudyn_models.wheelset import angular_velocity_matrix


def cone_case(name: str, gamma: float = 0.15, a: float = 0.75):
    """The built-in vehicle with conical wheels on knife edges (linear creep coefficients given)."""
    case = load_case(name)
    tables = copy.deepcopy(dict(case.document.tables))
    tables.pop("profiles")
    tables.pop("material")
    tables["wheelset"] = {**tables["wheelset"], "profile": "conical", "gamma": gamma, "a": a}
    tables["creep"] = {"f11": 1.06e7, "f12": 0.0, "f22": 0.0, "f33": 1.28e7}
    return case_from_mapping(tables, f"cone {name}")


@pytest.fixture(scope="module")
def bogie():
    return load_case("manchester_bogie")


@pytest.fixture(scope="module")
def car():
    return load_case("manchester_car")


# --------------------------------------------------------------------------------------------------
# The spring-damper element
# --------------------------------------------------------------------------------------------------

def _point_state(model, body_name, arm, reference_rotation):
    """Position and velocity (vehicle axes) of the body point at ``arm`` (vehicle axes at the
    reference), from Exudyn's node outputs; and the node's G matrix (omega = G theta_t)."""
    node = model.nodes[body_name]
    mbs = model.mbs
    G = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.Position))
    R = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.RotationMatrix)).reshape(3, 3)
    v_G = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.Velocity))
    omega = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.AngularVelocity))
    r = R @ reference_rotation.T @ np.asarray(arm)
    i = mbs.GetNodeODE2Index(node)
    angles = np.asarray(mbs.systemData.GetODE2Coordinates()[i + 3:i + 6])
    if body_name.startswith("w"):
        angles = angles + np.array([-0.5 * math.pi, 0.0, 0.0])
    return G + r, v_G + np.cross(omega, r), r, angular_velocity_matrix(angles), i


@pytest.mark.parametrize("case_name, element_name", [
    ("manchester_bogie", "primary.w1.left"),     # wheelset (rotated node) below a frame
    ("manchester_bogie", "secondary.b1.right"),  # frame below the fixed body (ground)
    ("manchester_car", "secondary.b2.left"),     # frame below the carbody
])
def test_spring_damper_element_follows_law_A1_entry_by_entry(case_name, element_name):
    model = ev.build_vehicle(load_case(case_name), 30.0)
    e = next(x for x in model.assembly.elements if x.name == element_name)
    R_ref = {b: (ew.RotationMatrixX(-0.5 * math.pi) if b.startswith("w") else np.eye(3)) for b in model.nodes}
    n = model.n_ode2
    model.set_state(np.zeros(n), np.zeros(n))
    ref_l = _point_state(model, e.lower, e.arm_lower, R_ref[e.lower])[0]
    ref_u = _point_state(model, e.upper, e.arm_upper, R_ref[e.upper])[0] if e.upper else np.asarray(e.arm_upper)

    rng = np.random.default_rng(7)
    q, qt = 2e-3 * rng.standard_normal(n), 0.05 * rng.standard_normal(n)
    model.set_state(q, qt)
    *_, rhs_on = model.jacobians(q, qt)
    model.mbs.SetObjectParameter(model.connectors[e.name], "activeConnector", False)
    *_, rhs_off = model.jacobians(q, qt)
    generalized = rhs_on - rhs_off  # this element's generalized forces alone

    p_l, v_l, r_l, G_l, i_l = _point_state(model, e.lower, e.arm_lower, R_ref[e.lower])
    if e.upper is None:
        p_u, v_u = np.asarray(e.arm_upper), np.zeros(3)
    else:
        p_u, v_u, r_u, G_u, i_u = _point_state(model, e.upper, e.arm_upper, R_ref[e.upper])
    f_l = spring_damper_force(e, p_l - ref_l, p_u - ref_u, v_l, v_u)
    expected = np.zeros(n)
    expected[i_l:i_l + 3] += f_l
    expected[i_l + 3:i_l + 6] += G_l.T @ np.cross(r_l, f_l)
    if e.upper is not None:
        expected[i_u:i_u + 3] -= f_l
        expected[i_u + 3:i_u + 6] -= G_u.T @ np.cross(r_u, f_l)
    scale = np.max(np.abs(f_l))
    assert scale > 1e3  # the state stretches the element well beyond round-off
    np.testing.assert_allclose(generalized, expected, rtol=0.0, atol=1e-9 * scale)


def test_offset_carries_the_preload_and_leaves_unstiff_axes_to_loads(bogie):
    e = assemble(bogie.vehicle).elements[0]
    p_l, p_u = np.array([1.0, 2.0, 0.5]), np.array([0.0, 1.5, 0.8])
    offset, rest = ev.cartesian_offset(e, p_l, p_u)
    # Exudyn's force on marker 1 at the reference: -k (p_1 - p_0 - offset) = f_0
    np.testing.assert_allclose(-e.k * (p_l - p_u - offset), e.preload, rtol=1e-12)
    assert not np.any(rest)
    soft = dataclasses.replace(e, k=np.array([1e6, 1e6, 0.0]))
    offset, rest = ev.cartesian_offset(soft, p_l, p_u)
    np.testing.assert_array_equal(rest, e.preload)
    np.testing.assert_allclose(offset, p_l - p_u)


def test_suspension_sign_map_in_the_stiffness(bogie):
    """A frame yaw +psi moves the front axleboxes to +y: the lateral primary springs pull w1 to +y
    and w2 to -y. K (f = -K q) in the named coordinates must show it with the assembly's k_y."""
    lin = ev.linearize(bogie, 30.0)
    ix = {c: i for i, c in enumerate(lin.coordinates)}
    k_y, l_x = bogie.vehicle.primary[0].k_y_p, bogie.vehicle.bogies[0].l_x_b
    np.testing.assert_allclose(lin.K[ix["w1.y"], ix["b1.psi"]], -2 * k_y * l_x, rtol=1e-6)
    np.testing.assert_allclose(lin.K[ix["w2.y"], ix["b1.psi"]], 2 * k_y * l_x, rtol=1e-6)
    np.testing.assert_allclose(lin.K[ix["w1.y"], ix["b1.y"]], -2 * k_y, rtol=1e-6)
    # the wheelset yaw: +psi turns the axle's left end backwards; the longitudinal springs resist
    k_x, d = bogie.vehicle.primary[0].k_x_p, bogie.vehicle.primary[0].y
    np.testing.assert_allclose(lin.K[ix["w1.psi"], ix["b1.psi"]], -2 * k_x * d ** 2, rtol=1e-6)


# --------------------------------------------------------------------------------------------------
# The suspended wheelset as a one-wheelset vehicle
# --------------------------------------------------------------------------------------------------

def _hunting(system):
    lam = np.linalg.eigvals(system.state_matrix())
    lam = lam[np.abs(lam.imag) > 1.0]
    return lam[np.argmax(lam.real)]


# Exudyn linearizes the contact forces by finite differences about each assembly's own equilibrium
# (equal to rounding). On cones the two agree to 1e-14 (measured); on the S1002 table the differences
# turn the gaps' rounding (k_n x ~1e-17 m, the per-side law of railcore.gauge_pose.side_gap, which
# keeps the table's centred roll of 4e-18 rad) into 9.0e-8 of the largest damping entry and 1.07e-7
# of the hunting eigenvalue (measured): bound 1e-6, far below any modelling difference (a spring or
# a contact left out moves these by per cent).
@pytest.mark.parametrize("name, tol", [("suspended_wheelset_exact", 1e-9), ("s1002_uic60_wheelset", 1e-6)])
def test_one_wheelset_vehicle_is_the_suspended_wheelset(name, tol):
    case = load_case(name)
    V = 0.8 * case.speed.V_max
    a = ew.linearize(case, V)
    b = ev.linearize(case, V)
    assert b.coordinates == ("w1.x", "w1.y", "w1.psi", "w1.z", "w1.phi")
    order = [b.coordinates.index(f"w1.{c}") for c in a.coordinates]
    for A, B in ((a.M, b.M), (a.C, b.C), (a.K, b.K)):
        np.testing.assert_allclose(B[np.ix_(order, order)], A, rtol=0.0, atol=tol * np.max(np.abs(A)))
    la, lb = _hunting(a), _hunting(b)
    assert abs(lb - la) <= tol * abs(la)


def test_one_wheelset_vehicle_family_gives_the_wheelset_critical_speed():
    case = load_case("suspended_wheelset_exact")
    lo, hi = 0.5 * case.speed.V_max, case.speed.V_max
    wheelset = find_critical_speeds(ew.ExudynSpeedFamily(case), case.speed.V_min, hi, n_scan=6, tol=1e-4)
    vehicle = find_critical_speeds(ev.ExudynVehicleSpeedFamily(case), case.speed.V_min, hi, n_scan=6, tol=1e-4,
                                   coordinate_pair=("w1.y", "w1.psi"))
    assert wheelset.critical_speed is not None and lo > 0
    assert vehicle.critical_speed.speed == pytest.approx(wheelset.critical_speed.speed, rel=1e-6)


# --------------------------------------------------------------------------------------------------
# Static equilibrium
# --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["manchester_bogie", "manchester_car"])
def test_reference_pose_is_static_equilibrium(name):
    case = load_case(name)
    model = ev.build_vehicle(case, 40.0)
    _, _, _, rhs = model.jacobians(np.zeros(model.n_ode2), model.spin_rates())
    g = 9.81
    for b in model.assembly.bodies:
        i = model.mbs.GetNodeODE2Index(model.nodes[b.name])
        r = rhs[i:i + 6].copy()
        if b.kind == "wheelset":
            # no penetration yet, so no rail force: gravity + primary preloads = -W_j exactly
            W = case.vehicle.wheelset(b.index).W
            assert r[2] == pytest.approx(-W, rel=1e-12)
            r[2] = 0.0
            r[5] = 0.0  # the spin row: held by its constraint
        if b.kind == "carbody":
            r[0] = 0.0  # held by its constraint
        assert np.max(np.abs(r)) <= 1e-9 * b.mass * g, (b.name, r)

    steady = ev.steady_state(case, 40.0)
    total = float(np.sum(case.vehicle.axle_loads))
    assert steady.residual <= 1e-9 * total
    d = steady.displacement
    penetration = ew._nominal_penetration(model.wheelsets[0].case, model.contact, None,
                                          model.wheelsets[0].table.contact_angle)
    for c, v in d.items():
        body, q = c.split(".")
        if q in ("y", "phi", "psi"):
            assert abs(v) < 1e-12, c  # a symmetric vehicle stays centred
        elif q == "z":
            # the vehicle sinks by the contact penetration, nothing more (the preloads hold it)
            assert abs(v) < 10 * penetration, c


# --------------------------------------------------------------------------------------------------
# Linear critical speeds
# --------------------------------------------------------------------------------------------------

def test_cone_bogie_critical_speed_and_kinematic_wavelength():
    """Hunting of a cone bogie: its wavelength lies between the free wheelset's (Klingel,
    2 pi sqrt(r_0 a / gamma)) and the rigid bogie's (times sqrt(1 + (l_x / a)^2))."""
    case = cone_case("manchester_bogie")
    family = ev.ExudynVehicleSpeedFamily(case)
    r = find_critical_speeds(family, case.speed.V_min, case.speed.V_max, n_scan=8, tol=1e-3,
                             coordinate_pair=("w1.y", "w1.psi"))
    crit = r.critical_speed
    assert crit is not None
    w, l_x = case.vehicle.wheelsets[0], case.vehicle.bogies[0].l_x_b
    klingel = 2 * math.pi * math.sqrt(w.r_0 * w.a / w.profile.gamma)
    assert klingel < crit.wavelength_m < klingel * math.sqrt(1 + (l_x / w.a) ** 2)
    lam = [_hunting(family.at(crit.speed * f)).real for f in (0.98, 1.02)]
    assert lam[0] < 0.0 < lam[1]


def test_profile_bogie_and_car_critical_speeds():
    """manchester_bogie and manchester_car on S1002/UIC60: one hunting onset each in the case's
    range; the car's carbody, on soft secondary springs, moves it by a few per cent only."""
    speeds, timing = {}, {}
    for name in ("manchester_bogie", "manchester_car"):
        case = load_case(name)
        family = ev.ExudynVehicleSpeedFamily(case)
        r = find_critical_speeds(family, case.speed.V_min, case.speed.V_max, n_scan=8, tol=1e-2,
                                 coordinate_pair=("w1.y", "w1.psi"))
        assert r.critical_speed is not None, name
        speeds[name] = r.critical_speed.speed
        timing[name] = family.linearization_time / family.n_linearizations
        # the onset is a wheelset hunting mode: w1 moves laterally with yaw lagging
        mode = dict(zip(r.coordinates, r.critical_speed.mode))
        assert abs(mode["w1.psi"]) > 0.05 and abs(mode["w1.z"]) < 1e-3
    assert speeds["manchester_car"] == pytest.approx(speeds["manchester_bogie"], rel=0.05)
    print("Exudyn linear critical speeds (m/s):", speeds, "s per linearization:", timing)


# --------------------------------------------------------------------------------------------------
# Time response
# --------------------------------------------------------------------------------------------------

def test_small_offset_response_follows_the_linear_system():
    case = cone_case("manchester_bogie")
    V, y0, t_end = 40.0, 1e-4, 0.6
    linear = ContactForceModel()  # no saturation: the linearization's own law
    res = ev.simulate(case, V, y0, t_end, step=2e-3, output_period=1e-2, forces=linear)
    model = ev.build_vehicle(case, V, forces=linear)
    q_eq, M, K, C, _, _ = ev._solve_equilibrium(model)
    lin = model.reduce(M, C, K)
    x0 = np.zeros(2 * lin.n_dof)
    ix = {c: i for i, c in enumerate(lin.coordinates)}
    x0[ix["w1.y"]] = y0
    x0[ix["w1.z"]] = res.stats["initial"]["w1.z"] - model.wheelsets[0].z_ref - q_eq[model.index[ix["w1.z"]]]
    x0[ix["w1.phi"]] = res.stats["initial"]["w1.phi"]
    A = lin.state_matrix()
    for name in ("w1", "w2"):
        expected = np.array([(scipy.linalg.expm(A * t) @ x0)[ix[f"{name}.y"]] for t in res.t])
        np.testing.assert_allclose(res.y[name], expected, rtol=0.0, atol=0.02 * y0)
    assert np.max(np.abs(res.y["w2"])) > 0.2 * y0  # the bogie couples w2 in: a non-trivial check


def test_symbolic_contact_functions_give_the_python_linearization():
    """user_functions="symbolic" (cones, linear creep): the same law recorded as Exudyn expressions.
    1e-6 relative: both are differentiated numerically by Exudyn, from different round-off
    (measured 4e-8 on C, 1e-12 on K)."""
    case = cone_case("manchester_bogie")
    python = ev.linearize(case, 50.0, forces=ContactForceModel())
    symbolic = ev.linearize(case, 50.0, forces=ContactForceModel(), user_functions="symbolic")
    for A, B in ((python.M, symbolic.M), (python.C, symbolic.C), (python.K, symbolic.K)):
        np.testing.assert_allclose(B, A, rtol=0.0, atol=1e-6 * np.max(np.abs(A)))


def test_nonlinear_speed_command_runs_the_exudyn_bogie(tmp_path, capsys):
    """railhunt nonlinear-speed on a bogie case with --model exudyn: two short constant-speed
    runs from 5 mm on w1, well below the linear critical speed (98 m/s), both decay from the
    disturbance, the search says it did not bracket (exit 1), and the JSON names the model. The
    runs are 0.2 s long to keep the test to ~10 s: a verdict test, not a nonlinear speed."""
    import json

    from validation.cli import main

    code = main(["nonlinear-speed", "manchester_bogie", "--model", "exudyn", "--v-min", "40", "--v-max", "60",
                 "--t-end", "0.2", "--window", "0.1", "--max-speeds", "2", "--store", str(tmp_path / "s.json"),
                 "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == "exudyn" and out["status"] == "stable_at_V_max" and code == 1
    assert [v["verdict"] for v in out["verdicts"]] == ["decaying", "decaying"]


def test_newton_tolerance_scales_with_the_axle_load_and_clears_the_rounding_floor():
    """Newton's absolute tolerance of the time runs (ev.newton_tolerance: 1e-6 of the largest
    axle load, docs/vehicle_model.md, "Newton's tolerance in the time runs"). The cone car with its
    four yaw dampers at 100 m/s (below V_cr: the motion decays), 0.3 s at 1 ms from 0.5 mm, linear
    creep: the residual's rounding floor (~1e-5 N, k_n ulp(z) per wheel) lies at the former fixed
    tolerance 1e-5 N, where Newton fails after ~0.2 s and halves the step (measured 529 steps for
    300, 3.7 iterations per step, 5.5 s of CPU: not run here); at the scaled tolerance (0.11 N)
    every step is taken as given with <= 2.5 iterations (measured 1.87, 0.6 s), and the history
    equals a run at 1e-3 N (two orders tighter, still above the floor) to 1e-9 m (measured 9e-12
    m of 0.5 mm)."""
    from test_yaw_damper import cone_case as cone_case_with_dampers

    case = cone_case_with_dampers("manchester_car")
    assert ev.newton_tolerance(case) == pytest.approx(1e-6 * max(w.W for w in case.vehicle.wheelsets), rel=1e-15)

    def run(tol):
        return ev.simulate(case, 100.0, 5e-4, 0.3, ew.ContactSettings(k_n=4e10), step=1e-3, output_period=2e-3,
                           forces=ContactForceModel(), newton_abs_tol=tol)

    scaled, tight = run(None), run(1e-3)
    assert scaled.stats["newton_abs_tol"] == ev.newton_tolerance(case)
    assert scaled.stats["steps"] == tight.stats["steps"] == 301  # Exudyn counts the initial step
    assert scaled.stats["newton_iterations"] / scaled.stats["steps"] <= 2.5
    for w in scaled.y:
        np.testing.assert_allclose(scaled.y[w], tight.y[w], rtol=0.0, atol=1e-9)


def test_exudyn_bracket_runs_both_speeds_and_resumes_from_its_store(tmp_path, monkeypatch):
    """validation.vehicle_nonlinear_comparison.exudyn_bracket (the two Exudyn runs at V_nl,native
    -+ 1 % of any vehicle case) on a stand-in simulator whose fold is at 50 m/s: y = y0 e^(s t)
    sin(2 pi 7 t) with s = -2 below the fold (decays) and 0 above (persists). Both runs are made at
    exactly (1 -+ 0.01) V_nl, the verdicts bracket the fold, the store keeps both, a second call
    runs nothing, and a fold outside the +-1 % band is not bracketed."""
    from types import SimpleNamespace

    import validation.vehicle_nonlinear_comparison as vnc
    from railcore.nonlinear_speed import History

    calls, case = [], SimpleNamespace(name="stand-in case")

    class Standin:
        fingerprint = "stand-in"

        def simulate(self, V, y0, t_end, ramp=None, progress=None):
            calls.append(V)
            t = np.arange(0.0, t_end + 1e-9, 2e-3)
            y = y0 * np.exp((-2.0 if V < 50.0 else 0.0) * t) * np.sin(2 * np.pi * 7.0 * t + 0.5 * np.pi)
            return History(t=t, y=y, speed=np.full(t.shape, V), final_state=None, stopped=False)

    monkeypatch.setattr(vnc, "_simulators", lambda case: (None, Standin()))
    store = tmp_path / "store.json"
    out = vnc.exudyn_bracket(case, 50.2, store, progress=lambda *_: None)
    assert calls == [50.2 * 0.99, 50.2 * 1.01]
    assert out["bracketed"] and out["runs"]["lower"]["verdict"] == "decaying"
    assert out["runs"]["upper"]["verdict"] == "persisting"
    again = vnc.exudyn_bracket(case, 50.2, store, progress=lambda *_: None)
    assert len(calls) == 2 and again["bracketed"]
    assert not vnc.exudyn_bracket(case, 52.0, store, progress=lambda *_: None)["bracketed"]  # both persist
    with pytest.raises(ValueError, match="V_nl_native"):
        vnc.exudyn_bracket(case, -1.0, store)
