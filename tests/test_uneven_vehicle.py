"""Uneven vehicles: the asymmetric wheelset's contact geometry, the Newton steady state of the whole
vehicle and the linearization about it, native and Exudyn (``docs/vehicle_model.md``, "Uneven
vehicles: the steady state"; ``docs/profile_contact.md``, "Different profiles per side").

The uneven case (tests/uneven_cases.py): the Manchester bogie on cones with its leading wheelset on
two tabulated cones on knife edges, the left 0.5 mm larger, the right contact's creep 5 % lower.
Cheap tables (knife edges: one root per side and entry) and closed forms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import native_model.vehicle.linearization as nvl
from native_model.vehicle.equations_of_motion import residual
from native_model.vehicle.model import vehicle_model
from native_model.vehicle.steady_state import _residual, speed_independent, steady_state
from railcore.contact_model import ContactForceModel
from railcore.critical_speed import find_critical_speeds
from railcore.errors import ModelError
from railcore.geometry.profile_contact import contact_table
from railcore.geometry.sided_contact import sided_contact_table
from railcore.profiles import Profile, TrackLayout, circular_arc_rail, knife_edge_rail
from railcore.vehicle import SidedWheelProfiles, VehicleCase, vehicle_of_suspended_wheelset
from railcore.case_file import load_case

from uneven_cases import A, LAYOUT, R_0, cone, cone_bogie_case, knife_pair, uneven_bogie, with_sided_wheelset

PAIR = ("w1.y", "w1.psi")
V = 50.0


@pytest.fixture(scope="module")
def uneven():
    case = uneven_bogie()
    return case, vehicle_model(case)


# --------------------------------------------------------------------------------------------------
# geometry of an asymmetric pair
# --------------------------------------------------------------------------------------------------

def _fields(table):
    return ("y", "phi", "z", "r_l", "r_r", "delta_l", "delta_r", "delta_wheel_l", "delta_wheel_r", "Y_l", "Z_l",
            "Y_r", "Z_r", "kappa_wheel_l", "kappa_wheel_r", "kappa_rail_l", "kappa_rail_r", "u_l", "u_r")


def test_identical_pair_through_the_sided_search_is_the_symmetric_table():
    # the sided search sends each side to its own solver; with equal pairs every step is the
    # symmetric search's, so the tables are equal bit for bit, jumps included (a wavy tread on a
    # crowned rail: the contact jumps from crest to crest, at +-4.75 mm on each side)
    layout = TrackLayout(r0=0.45, wheel_origin=0.75, rail_origin=0.75, rail_inclination=0.0)
    u = np.linspace(-0.03, 0.03, 301)
    wheel = Profile("wheel", u, 0.05 * u + 3e-4 * np.cos(2 * np.pi * u / 0.01), name="wavy")
    rail = circular_arc_rail(0.3, n=201, half_width=0.03)
    y = np.linspace(-6e-3, 6e-3, 17)
    # (jumps located to 0.1 um instead of 1 nm: half the bisection, the same comparison)
    sym = contact_table(wheel, rail, layout, y, y_resolution=1e-7, cache=False)
    sided = sided_contact_table(wheel, rail, wheel, rail, layout, y, refine=False, y_resolution=1e-7, cache=False)
    assert len(sym.jumps) == 4 and {j.side for j in sym.jumps} == {1, -1}
    for k in _fields(sym):
        np.testing.assert_array_equal(getattr(sided, k), getattr(sym, k), err_msg=k)
    assert [(j.side, j.y, j.hump) for j in sided.jumps] == [(j.side, j.y, j.hump) for j in sym.jumps]


def _closed_form(y, gl, el, gr, er, r0=R_0, a=A):
    """Cones r0 + e_s - gamma_s u on knife edges at q = a, tape circles at a (eq. S2): the wheel
    point above each knife edge is linear in u at a given roll, the roll is the root of equal
    heights, delta_L = phi + atan(gamma_L), delta_R = atan(gamma_R) - phi."""
    def sides(phi):
        c, s = math.cos(phi), math.sin(phi)
        ul = (a - y - a * c - (r0 + el) * s) / (c - gl * s)
        ur = (a + y - a * c + (r0 + er) * s) / (c + gr * s)
        rl, rr = r0 + el - gl * ul, r0 + er - gr * ur
        return rl * c - (a + ul) * s, rr * c + (a + ur) * s, rl, rr
    phi = brentq(lambda p: sides(p)[0] - sides(p)[1], -0.05, 0.05, xtol=1e-16, rtol=4 * np.finfo(float).eps)
    zl, zr, rl, rr = sides(phi)
    return phi, zl, rl, rr, phi + math.atan(gl), math.atan(gr) - phi


def test_mirrored_cones_of_different_conicity_against_the_closed_form():
    gl, el, gr, er = 0.15, 0.4e-3, 0.08, 0.0
    tab = sided_contact_table(cone(gl, el), knife_edge_rail(), cone(gr, er), knife_edge_rail(), LAYOUT,
                              np.linspace(-8e-3, 8e-3, 9), cache=False)
    for k, y in enumerate(tab.y):
        phi, z, rl, rr, dl, dr = _closed_form(y, gl, el, gr, er)
        # the search solves the roll by Brent to 1e-15 rad and each point by a root in u: rounding
        assert tab.phi[k] == pytest.approx(phi, abs=1e-13)
        assert tab.z[k] == pytest.approx(z, abs=1e-12)
        assert tab.r_l[k] == pytest.approx(rl, abs=1e-12) and tab.r_r[k] == pytest.approx(rr, abs=1e-12)
        assert tab.delta_r_diff[k] == pytest.approx(rl - rr, abs=1e-12)
        assert tab.delta_l[k] == pytest.approx(dl, abs=1e-11) and tab.delta_r[k] == pytest.approx(dr, abs=1e-11)
        assert tab.Y_l[k] == pytest.approx(A, abs=1e-12) and tab.Y_r[k] == pytest.approx(-A, abs=1e-12)
    # not the symmetric table: at y = 0 the larger left wheel rolls the axle (phi > 0 lifts the left)
    assert tab.phi[4] > 1e-4 and tab.r_l[4] - tab.r_r[4] > 3e-4


def test_free_yaw_wheelset_rests_where_the_radii_are_equal():
    # A suspended wheelset whose left wheel is e larger, with a yaw spring 2 k_x d^2 almost nil
    # (k_x = 1 kN/m) and no spin creep (f12 = f22 = 0): the yaw balance f33 a (xi_l - xi_r) = k_psi psi
    # leaves r_l(y) = r_r(y) to ~1e-11 m, so y_ss is the root of the table's Delta r(y) (closed
    # form, eq. S2), and to first order y_0 = -(r_L - r_R)(0) / (2 lambda), lambda = gamma.
    from dataclasses import replace

    from railcore.parameters import CreepCoefficients

    sw = load_case("suspended_wheelset_exact")
    creep = replace(sw.creep, coefficients=CreepCoefficients(1.0e7, 0.0, 0.0, 1.1e7))
    sw = replace(sw, creep=creep, primary=replace(sw.primary, k_x_p=1.0e3, c_x_p=0.0))
    case = VehicleCase(name="free_yaw", model="suspended_wheelset", vehicle=vehicle_of_suspended_wheelset(sw),
                       contact_forces=ContactForceModel(), speed=sw.speed)
    gamma, e = 0.15, 0.3e-3
    case = with_sided_wheelset(case, 1, cone(gamma, e, "big"), cone(gamma, 0.0, "small"))
    ss = steady_state(vehicle_model(case), V)
    y_root = brentq(lambda y: (lambda c: c[2] - c[3])(_closed_form(y, gamma, e, gamma, 0.0)), -5e-3, 5e-3,
                    xtol=1e-15)
    dr0 = (lambda c: c[2] - c[3])(_closed_form(0.0, gamma, e, gamma, 0.0))
    y_ss = ss.pose["w1.y"]
    # what the free-yaw limit leaves: the yaw spring's k_psi psi (0.08 N m) and the lateral creep
    # forces at contact points moved along the rail by the yaw (P2: ~1e3 N x a psi ~ 0.07 N m),
    # against f33 a / r_0 ~ 3.5e7 N m per m of Delta r: ~1e-5 of y_0 (measured 1.2e-5)
    assert y_ss == pytest.approx(y_root, rel=5e-5)
    # the mirror pose: at y = -e / (2 gamma) both wheels touch at radius r_0 + e/2 unrolled, so
    # the root is exact there; and to first order y_0 = -Delta r(0) / (2 lambda) with the rolling-
    # radius slope of cones on knife edges, roll included, lambda = gamma a / (a - r_0 gamma)
    assert y_root == pytest.approx(-e / (2.0 * gamma), rel=1e-9)
    lam = gamma * A / (A - R_0 * gamma)
    assert y_ss == pytest.approx(-dr0 / (2.0 * lam), rel=1e-3)
    assert ss.iterations >= 1 and not ss.centred


# --------------------------------------------------------------------------------------------------
# steady state
# --------------------------------------------------------------------------------------------------

def test_symmetric_vehicle_runs_centred_from_a_perturbed_start():
    # the limiting case: identical wheelsets on a symmetric vehicle give the centred steady state;
    # from the centred pose Newton stops before its first step; from 1 mm / 1 mrad it comes back
    # to it (to the tolerance's 1e-9 W, i.e. well under 1e-9 m)
    case = cone_bogie_case()
    model = vehicle_model(case)
    ss = steady_state(model, V)
    assert ss.iterations == 0 and ss.centred and np.all(ss.q == 0.0)
    start = {c: 1e-3 * (-1) ** i for i, c in enumerate(model.coordinates)}
    back = steady_state(model, V, start=start)
    assert back.iterations >= 2 and back.centred
    assert np.max(np.abs(back.q)) < 1e-10
    # the same wheelset given as a sided pair of two equal tabulated cones: centred too
    sided = with_sided_wheelset(case, 1, cone(0.15, 0.0, "same"), cone(0.15, 0.0, "same"))
    s2 = steady_state(vehicle_model(sided), V)
    assert s2.iterations == 0 and s2.centred


def test_run_steady_state_with_linear_creep_is_the_linearization_pose(uneven):
    # (U6) on the forward dynamics at rest and (U1) on the residual solve the same equations with
    # linear creep: the poses agree to 1e-12 m (Newton's tolerance is 1e-9 W; both end well below)
    from native_model.vehicle.steady_state import run_steady_state

    _, model = uneven
    a, b = steady_state(model, V), run_steady_state(model, V)
    assert np.max(np.abs(a.q - b.q)) < 1e-12
    assert run_steady_state(vehicle_model(cone_bogie_case()), V).iterations == 0


def test_run_steady_state_with_saturation_against_exudyn(uneven):
    # With the case's saturating law (Shen-Hedrick-Elkins, mu 0.3) the rest pose moves: the steady
    # creep forces of the 0.5 mm radius offset are a large fraction of mu N (w1.y -1.270 mm against
    # -1.342 mm with linear creep). The Exudyn vehicle's static equilibrium with the same law, an
    # independent formulation with elastic contact, tends to it as 1/k_n: measured differences up
    # to 1.4e-3 of each offset's largest value at 4e10 N/m and a quarter of that at 1.6e11;
    # Richardson-extrapolated, (4 q(1.6e11) - q(4e10)) / 3 agrees to 2e-5 of it (measured
    # <= 8.7e-7; 6.4e11 N/m does not converge with saturation).
    import exudyn_models.vehicle as ev
    from exudyn_models.wheelset import ContactSettings
    from native_model.vehicle.steady_state import run_steady_state

    case, linear = uneven
    native = run_steady_state(vehicle_model(case, forces=case.contact_forces), V).wheelset_offsets()
    lin = steady_state(linear, V).wheelset_offsets()
    assert native["w1"]["y"] > lin["w1"]["y"] + 5e-5  # saturation moves it by > 5 % of the offset
    ex = {kn: ev.steady_state(case, V, ContactSettings(k_n=kn), forces=case.contact_forces).wheelset_offsets()
          for kn in (4e10, 1.6e11)}
    for key in ("y", "psi", "phi"):
        scale = max(abs(native[w][key]) for w in native)
        for w in native:
            rigid = (4.0 * ex[1.6e11][w][key] - ex[4e10][w][key]) / 3.0
            assert abs(rigid - native[w][key]) <= 2e-5 * scale, (w, key)


def test_symmetric_linearization_is_bit_for_bit_the_centred_one():
    model = vehicle_model(cone_bogie_case())
    auto = nvl.linearize(model, V)
    centred = nvl.linearize(model, V, steady="centred")
    for k in ("M", "C", "K"):
        np.testing.assert_array_equal(getattr(auto, k), getattr(centred, k))


def test_uneven_steady_state_balances_and_is_speed_independent(uneven):
    case, model = uneven
    ss = steady_state(model, V)
    assert not ss.centred and 1 <= ss.iterations <= 4
    r, _ = _residual(model, ss.q, V)
    assert np.max(np.abs(r)) <= ss.tolerance
    # the wheelsets sit off centre (mm) and the whole bogie with them
    off = ss.wheelset_offsets()
    assert -2e-3 < off["w1"]["y"] < -0.5e-3 and abs(off["w1"]["psi"]) > 1e-5 and abs(off["w1"]["phi"]) > 1e-5
    # eq. U4: with linear creep the steady state does not depend on V (measured 3e-14 m)
    other = steady_state(model, 130.0)
    np.testing.assert_allclose(other.q, ss.q, rtol=0.0, atol=1e-12)
    assert speed_independent(model, ss, (10.0, 200.0)) <= ss.tolerance


def test_linearization_about_the_steady_state_against_differences(uneven):
    # part-by-part complex step at q_ss against central differences of the whole residual (V2)
    # (step 1e-7 m or rad: truncation ~1e-14 relative, rounding eps |r| / h ~ 1e-5 N/m against
    # K ~ 1e7: both far below the 1e-6 of ||K|| asserted) and against the complex step of the
    # whole residual (1e-10)
    case, model = uneven
    ss = steady_state(model, V)
    C, K = nvl.part_jacobians(model, V, q0=ss.q)
    n = model.n_dof
    z = np.zeros(n)
    h = 1e-7
    Kd = np.column_stack([(residual(model, ss.q + h * e, z, z, V) - residual(model, ss.q - h * e, z, z, V)) / (2 * h)
                          for e in np.eye(n)])
    Cd = np.column_stack([(residual(model, ss.q, h * e, z, V) - residual(model, ss.q, -h * e, z, V)) / (2 * h)
                          for e in np.eye(n)])
    assert np.max(np.abs(K - Kd)) <= 1e-6 * np.max(np.abs(K))
    assert np.max(np.abs(C - Cd)) <= 1e-6 * np.max(np.abs(C))
    Cf, Kf = nvl.full_jacobians(model, V, ss.q)
    assert np.max(np.abs(K - Kf)) <= 1e-10 * np.max(np.abs(K))
    assert np.max(np.abs(C - Cf)) <= 1e-10 * np.max(np.abs(C))
    # about q_ss, not about 0: the two differ where the pose enters (roll of the axlebox arms,
    # the contact table at y_ss)
    _, K0 = nvl.part_jacobians(model, V)
    assert np.max(np.abs(K - K0)) > 1e-5 * np.max(np.abs(K))
    # the mass matrix at q_ss and the speed family about it at a fourth speed
    lin = nvl.linearize(model, 83.0, steady=ss)
    fam = nvl.speed_family(case, steady=ss)
    np.testing.assert_allclose(fam.stiffness(83.0), lin.K, rtol=0, atol=1e-8 * np.max(np.abs(lin.K)))
    np.testing.assert_allclose(fam.damping(83.0), lin.C, rtol=0, atol=1e-8 * np.max(np.abs(lin.C)))


# --------------------------------------------------------------------------------------------------
# native vs Exudyn
# --------------------------------------------------------------------------------------------------

def test_native_and_exudyn_steady_state_and_critical_speed(uneven):
    # The Exudyn contact is elastic: its offsets approach the rigid native ones as 1/k_n (measured
    # w1.y 2.7e-7, 6.8e-8, 1.7e-8 m at 4e10, 1.6e11, 6.4e11 N/m). Extrapolated from the last two
    # (q_rigid ~ (4 q(4k) - q(k)) / 3) the lateral offset, roll and yaw of every wheelset agree to
    # 1e-5 of the largest of each (measured ~1e-7); the raw 6.4e11 values to 1e-4. With linear creep
    # (the linearization's law): the case's saturated [contact_forces] would move them by percent.
    import exudyn_models.vehicle as ev
    from exudyn_models.wheelset import ContactSettings

    case, model = uneven
    native = steady_state(model, V).wheelset_offsets()
    ex = {kn: ev.steady_state(case, V, ContactSettings(k_n=kn), forces=ContactForceModel()).wheelset_offsets()
          for kn in (1.6e11, 6.4e11)}
    for key in ("y", "psi", "phi"):
        scale = max(abs(native[w][key]) for w in native)
        for w in native:
            rigid = (4.0 * ex[6.4e11][w][key] - ex[1.6e11][w][key]) / 3.0
            assert abs(rigid - native[w][key]) <= 1e-5 * scale, (w, key)
            assert abs(ex[6.4e11][w][key] - native[w][key]) <= 1e-4 * scale, (w, key)
    n = find_critical_speeds(nvl.speed_family(case), 60.0, 130.0, n_scan=6, tol=1e-4, coordinate_pair=PAIR)
    e = find_critical_speeds(ev.ExudynVehicleSpeedFamily(case, ContactSettings(k_n=6.4e11)), 60.0, 130.0, n_scan=6,
                             tol=1e-4, coordinate_pair=PAIR)
    # the vehicle tolerance 0.1 % (measured 1.1e-5 at 6.4e11 N/m, 1.7e-4 at 4e10)
    assert e.critical_speed.speed == pytest.approx(n.critical_speed.speed, rel=1e-3)
    # and the unevenness is visible: the symmetric bogie hunts at 97.05 m/s
    assert n.critical_speed.speed == pytest.approx(97.76, abs=0.02)


# --------------------------------------------------------------------------------------------------
# output and errors
# --------------------------------------------------------------------------------------------------

def test_critical_speed_output_says_whether_the_steady_state_is_centred(uneven):
    from validation.vehicle_analysis import format_vehicle_table, vehicle_critical_speed, vehicle_summary

    case, _ = uneven
    a = vehicle_critical_speed(case, "native", family=nvl.speed_family(case))
    text, js = format_vehicle_table(case, a), vehicle_summary(case, a)
    assert "steady state NOT centred" in text and "  w1: y -1.34" in text and "mm, yaw" in text
    assert js["steady_state"]["centred"] is False
    assert js["steady_state"]["wheelsets"]["w1"]["y_m"] == pytest.approx(-1.3422e-3, rel=1e-3)
    assert js["linearized_about"].startswith("the non-centred steady state")
    sym = cone_bogie_case()
    b = vehicle_critical_speed(sym, "native", family=nvl.speed_family(sym))
    assert "steady state centred (Newton on the whole vehicle: 0 iterations" in format_vehicle_table(sym, b)
    assert vehicle_summary(sym, b)["steady_state"]["centred"] is True


def test_clear_errors(uneven):
    case, model = uneven
    with pytest.raises(ModelError, match=r"did not converge at V = 50 m/s: after 1 iterations the largest residual "
                                         r"is .* in \w+\.\w+ \(tolerance"):
        steady_state(model, V, max_iter=1)
    with pytest.raises(ModelError, match=r"left a contact table after 0 iterations .*y = 0.02 m is outside"):
        steady_state(model, V, start={"w1.y": 0.02})
    # the run's Newton (U6) shares the loop and words its failures as its own search
    from native_model.vehicle.steady_state import run_steady_state

    with pytest.raises(ModelError, match=r"the run's steady-state Newton search did not converge at V = 50 m/s: "
                                         r"after 0 iterations the largest residual is .* \(tolerance [^;]* N\)$"):
        run_steady_state(model, V, max_iter=0)
    with pytest.raises(ModelError, match=r"the run's steady-state Newton search at V = 50 m/s left a contact table "
                                         r"after 0 iterations \(.*y = 0.02 m is outside.*\)$"):
        run_steady_state(model, V, start={"w1.y": 0.02})
    # a direction along which the residual only grows (the Newton step reversed): the halving finds
    # no lower residual and says so, with where the tabulated wheelsets stand against their jumps
    # (these cone tables have none; on S1002 it names the jump the vehicle sits on, docs)
    from native_model.vehicle.steady_state import _damped_step

    r0, _ = _residual(model, np.zeros(model.n_dof), V)
    _, K = nvl.part_jacobians(model, V)
    with pytest.raises(ModelError, match=r"stalled at V = 50 m/s after 0 iterations: no step along the Newton "
                                         r"direction lowers .* No wheelset is near a contact jump"):
        _damped_step(model, V, np.zeros(model.n_dof), r0, np.linalg.solve(K, r0), 0)
    with pytest.raises(ModelError, match=r"start: unknown coordinate 'w3.y'"):
        steady_state(model, V, start={"w3.y": 0.0})
    # with linear creep r(q) has no V, so only a tolerance below its rounding (~1e-7 N) trips this
    from dataclasses import replace as _replace

    with pytest.raises(ModelError, match=r"is not one at V = 60 m/s .* depends on the speed"):
        speed_independent(model, _replace(steady_state(model, V), tolerance=1e-12), (60.0,))
    with pytest.raises(ModelError, match=r"steady state is found with linear creep"):
        steady_state(vehicle_model(case, forces=ContactForceModel("shen_hedrick_elkins", 0.3)), V)
    with pytest.raises(ModelError, match=r"not an equilibrium at V = 50 m/s.*in w1\.psi.*steady state"):
        nvl.linearize(model, V, steady="centred")
    from dataclasses import replace

    w = case.vehicle.wheelset(1)
    other = replace(w.profile.right, layout=replace(LAYOUT, gauge=1.5))
    bad = replace(case, vehicle=replace(case.vehicle, wheelsets=(replace(w, profile=SidedWheelProfiles(
        w.profile.left, other)),) + case.vehicle.wheelsets[1:]))
    with pytest.raises(ModelError, match=r"need one track layout and one table grid"):
        vehicle_model(bad)
    with pytest.raises(ModelError, match=r"are not built for a wheelset with a different profile per side; use the frozen"):
        vehicle_model(case, forces=ContactForceModel("shen_hedrick_elkins", 0.3, creep_coefficients="hertz"))
    assert knife_pair(cone(0.1)).a == pytest.approx(A, abs=1e-12)


def test_yaw_dampers_rest_at_the_steady_state_and_linearize_there():
    # (U5): at rest every dashpot sits at s = d(q_ss) and carries no force, so the dampers do not move
    # the steady state; their first-order blocks (Y4) at (q_ss, s_0) against the complex step of the
    # whole residual and rates (1e-10). (By hand, with k_n 6.4e11 N/m: native 189.489 m/s, Exudyn
    # 189.492 m/s, 1.4e-5; docs/vehicle_model.md.)
    import copy

    import uneven_cases as uc
    from native_model.vehicle.equations_of_motion import states
    from native_model.vehicle.maxwell import damper_elongations, damper_rates
    from railcore.case_file import case_from_mapping

    tables = copy.deepcopy(uc.MANCHESTER_CONE_BOGIE)
    tables["creep"] = dict(uc.CREEP)
    tables["primary"]["h_p"] = R_0
    tables["yaw_damper"] = {"c_yd": 2e5, "k_yd": 8.82e6, "l_y_yd": 1.35}
    case = with_sided_wheelset(case_from_mapping(tables, "damped"), 1, cone(0.15, 0.5e-3, "left"),
                               cone(0.15, 0.0, "right"), 0.95)
    model = vehicle_model(case)
    ss = steady_state(model, V)
    plain = steady_state(vehicle_model(uneven_bogie()), V)
    np.testing.assert_array_equal(ss.q, plain.q)
    n, z = model.n_dof, np.zeros(model.n_dof)
    np.testing.assert_array_equal(ss.s, damper_elongations(model, states(model, ss.q, z, V)))
    assert np.all(np.abs(ss.s) > 1e-5)  # the dashpots have moved with the frame: s_0 != 0
    C_d, K_d, fo = nvl.damper_jacobians(model, ss.q)
    h = 1e-30

    def rates(q, s):
        return damper_rates(model, states(model, q, z, V), s)

    m = len(model.dampers)
    F = np.column_stack([residual(model, ss.q, z, z, V, s=ss.s + 1j * h * e).imag / h for e in np.eye(m)])
    G = np.column_stack([rates(ss.q + 1j * h * e, ss.s).imag / h for e in np.eye(n)])
    E = np.column_stack([rates(ss.q, ss.s + 1j * h * e).imag / h for e in np.eye(m)])
    for got, want in ((fo.F, F), (fo.G, G), (fo.E, E)):
        assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want))
    # and the dampers' K: the whole residual's K with dampers minus without, at q_ss, s_0
    _, K_all = nvl.full_jacobians(model, V, ss.q, ss.s)
    _, K_parts = nvl.part_jacobians(model, V, q0=ss.q)
    assert np.max(np.abs(K_parts + K_d - K_all)) <= 1e-10 * np.max(np.abs(K_all))


def test_exudyn_simulator_runs_an_uneven_vehicle_about_its_steady_state():
    # The Exudyn vehicle simulator's y0 displaces w1 from its steady lateral position with the
    # run's saturating law (-1.26 mm here), and its history is measured from there: a run from
    # y0 = 0 starts at the equilibrium Exudyn's own Newton found, so it stays there (measured
    # 7.5e-14 m over 0.3 s; 1e-9 m allowed for the integrator), and reads 0 instead of the offset.
    # A symmetric bogie has y_ss = 0 exactly (its runs as before).
    from exudyn_models.nonlinear_simulator import exudyn_vehicle_simulator

    case = uneven_bogie()
    sim = exudyn_vehicle_simulator(case, case.contact_forces)
    y_ss = sim.steady_lateral(20.0)
    assert y_ss == pytest.approx(-1.2646e-3, rel=1e-3)
    h = sim.simulate(20.0, 0.0, 0.1)
    assert h.y[0] == 0.0 and np.max(np.abs(h.y)) < 1e-9 and h.stats["steady_lead_y"] == y_ss
    symmetric = cone_bogie_case()
    assert exudyn_vehicle_simulator(symmetric, symmetric.contact_forces).steady_lateral(20.0) == 0.0


def test_native_simulator_judges_an_uneven_bogie_about_its_steady_run():
    # Far below its critical speed (~98 m/s) the uneven bogie is stable. Its runs start at the rest
    # pose of the saturating law (w1.y -1.270 mm) and y is read from there: from y0 = 0 it stays
    # (measured 3e-12 m over 0.5 s; 1e-9 m allowed for the integrator), and a 3 mm disturbance at
    # 20 m/s decays below the 5 % floor. (Judged about 0, as before, this run read "persisting"
    # with an amplitude of 1.3 mm: the steady offset.) The symmetric bogie has no steady shift.
    from native_model.vehicle.simulation import vehicle_simulator
    from railcore.nonlinear_speed import run_speed

    case = uneven_bogie()
    sim = vehicle_simulator(vehicle_model(case, forces=case.contact_forces))
    assert sim.y_steady == pytest.approx(-1.2701e-3, rel=1e-3)
    h = sim.simulate(20.0, 0.0, 0.5)
    assert np.max(np.abs(h.y)) < 1e-9
    v = run_speed(sim, 20.0, 3e-3, 2.0, 0.5)
    assert v.verdict == "decaying" and v.amplitude < 0.05 * 3e-3
    symmetric = cone_bogie_case()
    assert vehicle_simulator(vehicle_model(symmetric, forces=symmetric.contact_forces)).steady is None
