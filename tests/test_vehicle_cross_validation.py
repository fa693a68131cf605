"""Native DeNOC vehicle vs Exudyn vehicle: linear critical speeds of bogies and cars
(``docs/vehicle_model.md``, "Cross-validation").

Both linearize about the centred run with Kalker's linear law and the case's creep coefficients.
The case files' ``[contact_forces]`` (Shen-Hedrick-Elkins saturation, mu 0.3, flange) are for the
time simulation: at the centred run every contact of a coned or profiled wheel carries the spin
creep force F_y = -f12 phi_sp (an opposite pair), where the saturated law's tangent is below the
linear one. The Exudyn vehicle used to linearize that law by default, 8.3 % (cone bogie, f12
1.5e4 N m) and 2.1 % (Manchester bogie and car) below the native critical speed; with f12 = 0
(no creep force at the centred run, saturation tangent 1) and for the suspended wheelset cases
(no ``[contact_forces]``) the difference was invisible.

Tolerance 0.1 % (the issue's): what remains is the elastic contact's 1/k_n offset from the
native rigid contact (measured 1.7e-5 on the cone bogie at k_n = 4e11 N/m, 1.1e-4 on the
Manchester bogie at 4e10 N/m, extrapolating to 2e-6 in the rigid limit) plus the search's
tolerance (1e-4 m/s); the bug was 20-80 times the tolerance.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from railcore.case_file import case_from_mapping, load_case
from railcore.contact_model import ContactForceModel
from railcore.critical_speed import find_critical_speeds
from railcore.vehicle_assembly import assemble

import exudyn_models.vehicle as ev
from exudyn_models.wheelset import ContactSettings
import native_model.vehicle.linearization as nvl

PAIR = ("w1.y", "w1.psi")
CREEP = {"f11": 1.06e7, "f12": 1.5e4, "f22": 0.0, "f33": 1.28e7}


def cone_bogie(creep=CREEP):
    """manchester_bogie on cones (gamma 0.15, a 0.75 m) with the given linear creep coefficients;
    it keeps the case's [contact_forces] (saturation), which the linearization must not use."""
    case = load_case("manchester_bogie")
    tables = copy.deepcopy(dict(case.document.tables))
    tables.pop("profiles")
    tables.pop("material")
    tables["wheelset"] = {**tables["wheelset"], "profile": "conical", "gamma": 0.15, "a": 0.75}
    tables["creep"] = dict(creep)
    return case_from_mapping(tables, "cone manchester_bogie")


def _critical(family, lo, hi, n_scan):
    r = find_critical_speeds(family, lo, hi, n_scan=n_scan, tol=1e-4, coordinate_pair=PAIR)
    assert r.critical_speed is not None
    return r.critical_speed.speed


def test_cone_bogie_with_spin_creep_native_equals_exudyn():
    case = cone_bogie()
    assert case.contact_forces.saturation != "linear"  # the trap: the case saturates
    native = _critical(nvl.speed_family(case), 60.0, 130.0, 6)
    exudyn = _critical(ev.ExudynVehicleSpeedFamily(case, ContactSettings(k_n=4e11)), 60.0, 130.0, 6)
    assert exudyn == pytest.approx(native, rel=1e-3)
    assert native == pytest.approx(97.05, abs=0.05)


def test_saturated_tangent_is_the_hand_computed_factor():
    """The independent check of the cause: with the case's saturated law, Exudyn's longitudinal
    creep damping is the linear one times eps(u), u = f12 sin(gamma) / r_0 / (mu N),
    N = W / (2 cos gamma), by hand; the default (linear) gives exactly 2 f33 / V."""
    case = cone_bogie()
    V = 60.0
    w = case.vehicle.wheelsets[0]
    contact = ContactSettings(k_n=4e11)
    linear = ev.linearize(case, V, contact)
    saturated = ev.linearize(case, V, contact, forces=case.contact_forces)
    explicit = ev.linearize(case, V, contact, forces=ContactForceModel())
    i = linear.coordinates.index("w1.x")
    np.testing.assert_array_equal(linear.C, explicit.C)
    c_x = sum(e.c[0] for e in assemble(case.vehicle, "exact").elements if e.lower == "w1")
    creep_lin = linear.C[i, i] - c_x
    assert creep_lin == pytest.approx(2 * CREEP["f33"] / V, rel=1e-5)
    gamma, mu = 0.15, case.contact_forces.mu
    u = CREEP["f12"] * math.sin(gamma) / w.r_0 / (mu * w.W / (2 * math.cos(gamma)))
    eps = 1 - u / 3 + u * u / 27
    assert (saturated.C[i, i] - c_x) / creep_lin == pytest.approx(eps, abs=2e-3)


@pytest.mark.parametrize("name", ["manchester_bogie", "manchester_car"])
def test_profile_vehicle_native_equals_exudyn(name):
    case = load_case(name)
    lo, hi = 85.0, 110.0
    native = _critical(nvl.speed_family(case), lo, hi, 3)
    exudyn = _critical(ev.ExudynVehicleSpeedFamily(case, ContactSettings(k_n=4e10)), lo, hi, 3)
    assert exudyn == pytest.approx(native, rel=1e-3)


def test_a_suspended_wheelset_with_contact_forces_has_the_linear_critical_speed_of_linear_creep():
    """A case's [contact_forces] (here Shen-Hedrick-Elkins, mu 0.3) are for the time simulations:
    both models linearize with Kalker's linear law, so the critical speed is the one of the case
    without the table (native: identical matrices, so equal to rounding; Exudyn: the same
    linearization, equal to the search tolerance 1e-6 m/s)."""
    import railhunt as rh
    from railcore.case_file import load_case, with_parameters

    base = load_case("s1002_uic60_wheelset")
    saturated = with_parameters(base, {"contact_forces.saturation": "shen_hedrick_elkins", "contact_forces.mu": 0.3})
    assert saturated.contact_forces.needs_normal_loads
    for model in ("native", "exudyn"):
        v0 = rh.critical_speed(base, model=model).critical_speed.speed
        v1 = rh.critical_speed(saturated, model=model).critical_speed.speed
        assert abs(v1 - v0) < 2e-6, (model, v0, v1)


def test_time_responses_of_a_cone_bogie_native_vs_exudyn():
    """The issue's time-response check on a bogie: the cone bogie (linear creep, f12 = f22 = 0) at
    0.9 of its critical speed from 0.5 mm on w1, 1 s, both models; NRMS of w1.y and w2.y on a
    common 2 ms grid within 3 % (the suspended wheelset's tolerance: what remains is the elastic
    contact, the Exudyn model's fixed-step generalized-alpha at 1 ms, and the native rtol 1e-8)."""
    import copy

    import exudyn_models.vehicle as ev
    from exudyn_models.wheelset import ContactSettings
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.simulation import simulate
    from railcore.case_file import case_from_mapping, load_case
    from railcore.contact_model import ContactForceModel
    from validation.compare import nrms

    base = load_case("manchester_bogie")
    tables = copy.deepcopy(dict(base.document.tables))
    tables.pop("profiles")
    tables.pop("material")
    tables.pop("contact_forces")
    tables["wheelset"] = {**tables["wheelset"], "profile": "conical", "gamma": 0.15, "a": 0.75}
    tables["creep"] = {"f11": 1.06e7, "f12": 0.0, "f22": 0.0, "f33": 1.28e7}
    case = case_from_mapping(tables, "cone bogie")
    V, y0 = 0.9 * 96.99, 5e-4
    # the compiled engine: the same equations as the reference path (tests/test_vehicle_compiled.py)
    rn = simulate(vehicle_model(case, forces=ContactForceModel()), V, y0=y0, t_end=1.0, rtol=1e-8, atol=1e-12,
                  engine="compiled")
    # k_n of the validation (4e10 N/m): 1e-4 of the bogie's critical speed from the rigid limit; at
    # 4e11 the implicit solver's Newton needs ~500 times longer per step
    re = ev.simulate(case, V, y0, 1.0, ContactSettings(k_n=4e10), step=1e-3, output_period=2e-3,
                     forces=ContactForceModel())
    for w in ("w1", "w2"):
        yn = rn.q[rn.coordinates.index(f"{w}.y")]
        err = nrms(rn.t, yn, re.t, re.y[w])
        assert err < 0.03, (w, err)
