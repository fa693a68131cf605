"""The component-based vehicle description (railcore.vehicle, the bogie and car case files).

Defaults and overrides per component and side, errors naming the component path, parameters by
component path (with_parameters changes that component only), the static axle loads against the
hand formula and the equilibrium, the built-in bogie and car cases, the contact-force table, and
the old suspended-wheelset files unchanged.
"""

from __future__ import annotations

import copy
import dataclasses
import shutil

import numpy as np
import pytest

from railcore.case_file import (
    builtin_case_names,
    case_from_mapping,
    get_parameter,
    load_case,
    parameter_paths,
    require_model_implementation,
    with_parameters,
)
from railcore.errors import CaseError, ModelError
from railcore.parameters import GRAVITY, SuspendedWheelsetCase
from railcore.vehicle import (
    SidedWheelProfiles,
    SuspendedWheelsetCaseWithForces,
    Vehicle,
    VehicleCase,
    static_axle_loads,
    vehicle_of_suspended_wheelset,
    wheelset_positions,
)

M_W, M_B, M_C = 1500.0, 2500.0, 30000.0

#: A conical car (no contact tables: quick), the shape of the built-in one.
CAR = {
    "case": {"name": "car", "model": "car", "kinematics": "exact"},
    "wheelset": {"m_w": M_W, "I_x_w": 800.0, "I_y_w": 100.0, "I_z_w": 800.0, "r_0": 0.45,
                 "profile": "conical", "a": 0.75, "gamma": 0.1},
    "bogie": {"m_b": M_B, "I_x_b": 1700.0, "I_y_b": 1500.0, "I_z_b": 3000.0, "l_x_b": 1.25, "l_y_b": 1.0,
              "h_b": 0.6},
    "carbody": {"m_c": M_C, "I_x_c": 5e4, "I_y_c": 2e6, "I_z_c": 2e6, "l_x_c": 9.5, "l_y_c": 1.1, "h_c": 1.8},
    "primary": {"k_x_p": 30e6, "k_y_p": 4e6, "k_z_p": 1.2e6, "c_z_p": 4e3},
    "secondary": {"k_x_s": 160e3, "k_y_s": 160e3, "k_z_s": 430e3, "c_y_s": 32e3, "h_s": 0.9},
    "yaw_damper": {"c_yd": 250e3, "k_yd": 8e6, "l_y_yd": 1.3},
    "creep": {"f11": 1e7, "f12": 0.0, "f22": 0.0, "f33": 1e7},
    "speed": {"V_min": 5.0, "V_max": 100.0},
}

BOGIE = {**copy.deepcopy(CAR), "case": {"name": "bogie", "model": "bogie"},
         "carbody": {"l_y_c": 1.1, "W_c": 150e3}}


def mapping(base=CAR, **changes):
    """A deep copy of ``base`` with ``{"table.sub.key": value}`` set (value None: removed)."""
    data = copy.deepcopy(base)
    for path, value in changes.items():
        *tables, key = path.split(".")
        node = data
        for t in tables:
            node = node.setdefault(t, {})
        if value is None:
            node.pop(key, None)
        else:
            node[key] = value
    return data


def car(**changes) -> VehicleCase:
    return case_from_mapping(mapping(CAR, **{k.replace("__", "."): v for k, v in changes.items()}), "car.toml")


# --------------------------------------------------------------------------------------------------
# defaults and overrides
# --------------------------------------------------------------------------------------------------

def test_defaults_apply_to_every_component_in_order():
    c = car()
    v = c.vehicle
    assert isinstance(c, VehicleCase) and isinstance(v, Vehicle) and c.model == "car"
    assert len(v.wheelsets) == 4 and len(v.bogies) == 2 and len(v.primary) == 8 and len(v.secondary) == 4
    assert len(v.yaw_dampers) == 4 and v.carbody.m_c == M_C and v.fixed_body is None
    assert all(w.m_w == M_W and w.gamma == 0.1 for w in v.wheelsets)
    assert v.wheelset_bogie == (1, 1, 2, 2)
    assert v.wheelset_x == pytest.approx((10.75, 8.25, -8.25, -10.75))
    assert [b.x for b in v.bogies] == [9.5, -9.5] and v.bogies[1].wheelsets == (3, 4)
    assert [(p.wheelset, p.side) for p in v.primary][:3] == [(1, "left"), (1, "right"), (2, "left")]
    p = v.primary_of(3, "right")
    assert (p.y, p.h_p, p.bogie, p.k_x_p, p.c_x_p, p.c_z_p) == (-1.0, 0.45, 2, 30e6, 0.0, 4e3)
    s = v.secondary_of(2, "left")
    assert (s.y, s.h_s, s.k_y_s, s.c_y_s) == (1.1, 0.9, 160e3, 32e3)
    d = v.yaw_dampers[0]
    assert (d.bogie, d.side, d.y, d.h_yd, d.c_yd, d.k_yd) == (1, "left", 1.3, 0.9, 250e3, 8e6)
    assert v.creep[0].left.coefficients.f11 == 1e7


def test_component_override_changes_that_component_only():
    base = car().vehicle
    v = car(wheelset__w3={"gamma": 0.2, "m_w": 1600.0}, bogie__b2={"I_z_b": 3500.0}).vehicle
    assert v.wheelset(3).gamma == 0.2 and v.wheelset(3).m_w == 1600.0
    for j in (1, 2, 4):
        assert v.wheelset(j).gamma == 0.1 and v.wheelset(j).m_w == M_W
    assert v.bogie(2).I_z_b == 3500.0 and v.bogie(1) == base.bogie(1)


def test_left_right_overrides():
    v = car(primary__w2={"k_x_p": 20e6, "left": {"k_x_p": 1e6}},
            secondary__b1__right={"k_y_s": 200e3}, yaw_damper__b2__left={"c_yd": 0.0}).vehicle
    assert v.primary_of(2, "left").k_x_p == 1e6  # side over component over kind
    assert v.primary_of(2, "right").k_x_p == 20e6
    assert v.primary_of(1, "left").k_x_p == 30e6
    assert v.secondary_of(1, "right").k_y_s == 200e3 and v.secondary_of(1, "left").k_y_s == 160e3
    assert [d.c_yd for d in v.yaw_dampers] == [250e3, 250e3, 0.0, 250e3]


def test_wheel_profile_per_side(tmp_path):
    from railcore.profiles import PROFILE_DIR

    shutil.copy(f"{PROFILE_DIR}/MBench_S1002_v3.prw", tmp_path / "other.prw")
    data = mapping(CAR, **{"wheelset.profile": "profiles", "wheelset.a": None, "wheelset.gamma": None,
                           "wheelset.r_0": 0.46, "wheelset.w1.left.wheel": "other.prw", "creep": None,
                           "material.E": 210e9, "material.nu": 0.25,
                           "profiles.wheel": "MBench_S1002_v3", "profiles.rail": "MBench_UIC60_v3"})
    v = case_from_mapping(data, "p.toml", base_dir=tmp_path).vehicle
    w1 = v.wheelset(1)
    assert isinstance(w1.profile, SidedWheelProfiles)
    assert w1.profile.left.wheel_name == "other.prw" and w1.profile.right.wheel_name == "MBench_S1002_v3"
    assert not isinstance(v.wheelset(2).profile, SidedWheelProfiles)
    assert v.wheelset(2).profile.wheel_name == "MBench_S1002_v3"
    # the same profile data both sides (the file is a copy): the same creep on both contacts
    assert v.creep[0].left.coefficients.f11 == pytest.approx(v.creep[0].right.coefficients.f11, rel=1e-12)
    with pytest.raises(ModelError, match="no single conicity"):
        w1.gamma


def test_bogie_topology_and_fixed_body():
    b = case_from_mapping(BOGIE, "b.toml")
    v = b.vehicle
    assert b.model == "bogie" and len(v.wheelsets) == 2 and len(v.bogies) == 1 and v.carbody is None
    assert v.fixed_body.W_c == 150e3 and v.wheelset_x == (1.25, -1.25) and v.bogies[0].x == 0.0
    assert len(v.secondary) == 2 and len(v.primary) == 4
    with pytest.raises(CaseError, match=r"b.toml: carbody.m_c: unknown key; allowed keys in \[carbody\]: l_y_c, W_c"):
        case_from_mapping(mapping(BOGIE, **{"carbody.m_c": 1.0}), "b.toml")


def test_suspended_wheelset_is_the_one_wheelset_vehicle():
    case = load_case("suspended_wheelset_exact")
    v = vehicle_of_suspended_wheelset(case)
    assert v.wheelsets == (case.wheelset,) and v.bogies == () and v.carbody is None
    assert [(p.side, p.y, p.k_x_p, p.bogie) for p in v.primary] == [
        ("left", case.primary.d_p, case.primary.k_x_p, None), ("right", -case.primary.d_p, case.primary.k_x_p, None)]


# --------------------------------------------------------------------------------------------------
# errors name the component path
# --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("changes,message", [
    ({"wheelset.w3.gamma": -1}, r"car.toml: wheelset.w3.gamma: got -1, expected a finite number with 0 < value < 0.5 \(-\)"),
    ({"primary.w2.left.k_x_p": -5.0}, r"car.toml: primary.w2.left.k_x_p: got -5.0, expected a finite number with 0 <= value"),
    ({"bogie.b2.l_x_b": 0.0}, r"car.toml: bogie.b2.l_x_b: got 0.0, expected a finite number with 0 < value \(m\)"),
    ({"wheelset.w5.gamma": 0.1}, r"car.toml: wheelset.w5: unknown component; this car has \[wheelset.w1\], "
                                 r"\[wheelset.w2\], \[wheelset.w3\], \[wheelset.w4\], numbered from the front"),
    ({"bogie.b3.m_b": 1.0}, r"car.toml: bogie.b3: unknown component; this car has \[bogie.b1\], \[bogie.b2\]"),
    ({"primary.w2.middle.k_x_p": 1.0}, r"car.toml: primary.w2.middle: unknown side \[primary.w2.middle\]; allowed sides: left, right \(left at \+y\)"),
    ({"primary.w2.left.k_xp": 1.0}, r"car.toml: primary.w2.left.k_xp: unknown key; allowed keys in "
                                    r"\[primary.w2.left\]: k_x_p"),
    ({"wheelset.w1.left.gamma": 0.1}, r"car.toml: wheelset.w1.left.gamma: unknown key; allowed keys in "
                                      r"\[wheelset.w1.left\]: wheel, hollow_depth, hollow_half_width, hollow_shoulder$"),
    ({"wheelset.m_w": None}, r"car.toml: wheelset.w1.m_w: missing required key .*give it in \[wheelset\] or "
                             r"\[wheelset.w1\]"),
    ({"wheelset.W": 1e5}, r"car.toml: wheelset.W: got 100000.0, but W is not given for a vehicle"),
    ({"wheelset.w2.a": 0.01}, r"car.toml: wheelset.w2.gamma: got 0.1: the contact normals must meet above the axle"),
    ({"carbody.l_x_c": 1.0}, r"car.toml: carbody.l_x_c: got 1.0: the bogies overlap"),
    ({"carbody.dx_c": 20.0}, r"car.toml: carbody.dx_c: the carbody's loads .* beyond its supports"),
    ({"bogie.b2.dx_b": 20.0}, r"car.toml: bogie.b2.dx_b: bogie b2's loads .* beyond its supports"),
    ({"contact_forces.mu": 0.0}, r"car.toml: contact_forces.mu: got 0.0, expected a finite number with 0 < value"),
    ({"contact_forces.flange": "none", "contact_forces.flange_stiffness": 1e6},
     r"car.toml: contact_forces.flange_stiffness: got 1000000.0, but there is no flange spring"),
    ({"couplers.k": 1.0}, r"car.toml: couplers: unknown table \[couplers\]; allowed tables for model 'car': case, "
                          r"wheelset, bogie"),
])
def test_errors_name_the_component_path(changes, message):
    with pytest.raises(CaseError, match=message) as info:
        case_from_mapping(mapping(CAR, **changes), "car.toml")
    assert "\n" not in str(info.value)


def test_a_vehicle_model_on_a_suspended_wheelset_file_names_case_model():
    data = {"case": {"name": "x", "model": "car"}, "wheelset": {}, "primary": {}, "speed": {}}
    with pytest.raises(CaseError, match=r"x.toml: case.model: got 'car', but the file has no \[bogie\] table"):
        case_from_mapping(data, "x.toml")


# --------------------------------------------------------------------------------------------------
# parameters by component path
# --------------------------------------------------------------------------------------------------

def test_with_parameters_changes_only_that_component_and_revalidates():
    c = car()
    changed = with_parameters(c, {"wheelset.w3.gamma": 0.25, "primary.w2.left.k_x_p": 1e6})
    v0, v1 = c.vehicle, changed.vehicle
    assert v1.wheelset(3).gamma == 0.25 and v1.primary_of(2, "left").k_x_p == 1e6
    assert [v1.wheelset(j) for j in (1, 2, 4)] == [v0.wheelset(j) for j in (1, 2, 4)]
    assert [p for p in v1.primary if p.path != "primary.w2.left"] == \
           [p for p in v0.primary if p.path != "primary.w2.left"]
    assert (v1.bogies, v1.carbody, v1.secondary, v1.yaw_dampers, v1.creep) == \
           (v0.bogies, v0.carbody, v0.secondary, v0.yaw_dampers, v0.creep)
    assert c.vehicle.wheelset(3).gamma == 0.1  # the original is unchanged
    assert "with_parameters(wheelset.w3.gamma, primary.w2.left.k_x_p)" in changed.origin
    with pytest.raises(CaseError, match=r"wheelset.w3.gamma: got -1, expected a finite number with 0 < value < 0.5"):
        with_parameters(c, {"wheelset.w3.gamma": -1})
    with pytest.raises(CaseError, match=r"wheelset.w5.gamma: unknown component \[wheelset.w5\]; this car has "
                                        r"\[wheelset.w1\], .*\[wheelset.w4\], numbered from the front"):
        with_parameters(c, {"wheelset.w5.gamma": 0.2})
    # the kind table changes every component; a derived load follows a mass
    heavier = with_parameters(c, {"wheelset.gamma": 0.15, "bogie.b1.m_b": 3000.0})
    assert all(w.gamma == 0.15 for w in heavier.vehicle.wheelsets)
    assert heavier.vehicle.axle_loads[0] == pytest.approx(c.vehicle.axle_loads[0] + 250.0 * GRAVITY)
    assert heavier.vehicle.axle_loads[2] == c.vehicle.axle_loads[2]


def test_get_parameter_inherits_and_paths_list_components():
    c = car(wheelset__w3={"gamma": 0.2})
    assert get_parameter(c, "wheelset.w3.gamma") == 0.2
    assert get_parameter(c, "wheelset.w2.gamma") == 0.1  # from [wheelset]
    assert get_parameter(c, "primary.w4.right.c_x_p") == 0.0  # the key's default
    assert get_parameter(c, "primary.w4.right.k_y_p") == 4e6
    paths = parameter_paths(c)
    assert {"wheelset.w3.gamma", "primary.w2.left.k_x_p", "wheelset.w1.left.wheel", "secondary.b2.right.k_y_s",
            "carbody.l_x_c", "contact_forces.mu"} <= set(paths)
    assert "wheelset.w5.gamma" not in paths and "bogie.b2.m_b" not in parameter_paths("bogie")
    assert parameter_paths() == parameter_paths("suspended_wheelset")  # unchanged default
    for p in ("wheelset.w3.gamma", "bogie.b2.l_x_b", "primary.w1.left.k_z_p"):
        assert with_parameters(c, {p: get_parameter(c, p)}).vehicle == c.vehicle


# --------------------------------------------------------------------------------------------------
# static loads
# --------------------------------------------------------------------------------------------------

def test_static_loads_of_a_symmetric_car_equal_the_hand_formula():
    loads = static_axle_loads([M_W] * 4, [M_B] * 2, [1.25] * 2, m_c=M_C, l_x_c=9.5)
    assert loads == pytest.approx([GRAVITY * (M_W + M_B / 2 + M_C / 4)] * 4, rel=1e-15)
    assert car().vehicle.axle_loads == pytest.approx(loads, rel=1e-15)
    # the bogie under a fixed body and the suspended wheelset
    assert static_axle_loads([M_W] * 2, [M_B], [1.25], W_c=1e5) == pytest.approx(
        [1e5 / 2 + GRAVITY * (M_W + M_B / 2)] * 2)
    assert static_axle_loads([M_W]) == pytest.approx([M_W * GRAVITY])


def test_static_loads_of_an_uneven_car_balance_force_and_moment():
    m_w = np.array([1500.0, 1650.0, 1450.0, 1600.0])
    m_b, l_x_b, dx_b = [2500.0, 2900.0], [1.25, 1.4], [0.1, -0.05]
    m_c, l_x_c, dx_c = 31000.0, 9.0, 0.8
    W = static_axle_loads(m_w, m_b, l_x_b, dx_b, m_c=m_c, l_x_c=l_x_c, dx_c=dx_c)
    x = wheelset_positions(l_x_b, l_x_c)
    x_b = np.array([l_x_c, -l_x_c]) + np.array(dx_b)
    total = m_c + sum(m_b) + m_w.sum()
    assert W.sum() == pytest.approx(GRAVITY * total, rel=1e-14)
    moment = GRAVITY * (m_c * dx_c + np.dot(m_b, x_b) + np.dot(m_w, x))
    assert np.dot(W, x) == pytest.approx(moment, rel=1e-13)
    # each body alone: the carbody on the bogie centres, each bogie on its axles
    R = np.array([W[0] + W[1] - GRAVITY * (m_w[0] + m_w[1] + m_b[0]), W[2] + W[3] - GRAVITY * (m_w[2] + m_w[3] + m_b[1])])
    assert R.sum() == pytest.approx(m_c * GRAVITY) and R[0] * l_x_c - R[1] * l_x_c == pytest.approx(m_c * GRAVITY * dx_c)
    assert W[0] != W[1] != W[2] != W[3]
    # the same through the case file
    c = car(wheelset__w2={"m_w": 1700.0}, bogie__b1={"dx_b": 0.1}, carbody={**CAR["carbody"], "dx_c": 0.8})
    hand = static_axle_loads([M_W, 1700.0, M_W, M_W], [M_B, M_B], [1.25, 1.25], [0.1, 0.0], m_c=M_C, l_x_c=9.5,
                             dx_c=0.8)
    assert c.vehicle.axle_loads == pytest.approx(hand, rel=1e-15)
    with pytest.raises(ValueError, match="beyond its supports"):
        static_axle_loads([M_W] * 4, [M_B] * 2, [1.25] * 2, m_c=M_C, l_x_c=9.5, dx_c=10.0)


def test_creep_from_material_follows_each_wheelsets_load():
    data = mapping(CAR, **{"creep": None, "material.E": 210e9, "material.nu": 0.25, "material.R_r": 0.3,
                           "carbody.dx_c": 2.0})
    v = case_from_mapping(data, "m.toml").vehicle
    f11 = [cr.left.coefficients.f11 for cr in v.creep]
    assert f11[0] > f11[3] and v.axle_loads[0] > v.axle_loads[3]  # more load ahead: larger ellipse


# --------------------------------------------------------------------------------------------------
# contact forces
# --------------------------------------------------------------------------------------------------

def test_contact_forces_table():
    from railcore.contact_model import ContactForceModel
    from railcore.flange import FlangeContact

    assert car().contact_forces == ContactForceModel("shen_hedrick_elkins", 0.3, FlangeContact())  # defaults, cones
    c = car(contact_forces={"saturation": "johnson_vermeulen", "mu": 0.15, "flange_clearance": 0.008})
    assert c.contact_forces.saturation == "johnson_vermeulen" and c.contact_forces.mu == 0.15
    assert c.contact_forces.flange.clearance == 0.008
    assert car(contact_forces={"flange": "none"}).contact_forces.flange is None


def test_suspended_wheelset_contact_forces_table_is_optional():
    from validation.nonlinear_cli import contact_forces_of

    plain = load_case("suspended_wheelset_exact")
    assert type(plain) is SuspendedWheelsetCase and not hasattr(plain, "contact_forces")
    assert contact_forces_of(plain).saturation == "shen_hedrick_elkins"  # today's CLI default
    given = with_parameters(plain, {"contact_forces.saturation": "linear"})
    assert isinstance(given, SuspendedWheelsetCaseWithForces) and isinstance(given, SuspendedWheelsetCase)
    assert given.contact_forces.saturation == "linear" and contact_forces_of(given) is given.contact_forces
    assert dataclasses.replace(given, contact_forces=None).wheelset == plain.wheelset
    profile = with_parameters(load_case("s1002_uic60_wheelset"), {"contact_forces.mu": 0.2})
    assert profile.contact_forces.flange is None and profile.contact_forces.mu == 0.2


# --------------------------------------------------------------------------------------------------
# built-in cases
# --------------------------------------------------------------------------------------------------

def test_builtin_bogie_and_car_load_and_the_commands_say_what_runs_them():
    names = builtin_case_names(include_profile_cases=True, include_vehicle_cases=True)
    assert {"manchester_bogie", "manchester_car", "high_speed_car"} <= set(names)
    c = load_case("manchester_car")
    v = c.vehicle
    assert c.model == "car" and len(v.wheelsets) == 4
    assert v.axle_loads == pytest.approx([GRAVITY * (1813.0 + 2615.0 / 2 + 32000.0 / 4)] * 4, rel=1e-15)
    assert v.wheelset(1).a == pytest.approx(0.75325, abs=1e-5)
    assert c.contact_forces.saturation == "shen_hedrick_elkins" and c.contact_forces.flange is None
    b = load_case("manchester_bogie")
    assert b.model == "bogie" and b.vehicle.axle_loads == pytest.approx(v.axle_loads[:2], rel=1e-12)
    for case in (c, b):
        assert require_model_implementation(case) is case  # the linear analysis runs them
        with pytest.raises(ModelError, match=rf"model '{case.model}': nonlinear-speed runs suspended wheelsets only"):
            require_model_implementation(case, "nonlinear-speed")
    assert require_model_implementation(load_case("suspended_wheelset_textbook"), "bifurcation") is not None


def test_python_api_runs_vehicles():
    import railhunt as rh

    result = rh.critical_speed("manchester_bogie")
    assert result.status == "crossings" and result.coordinates[:3] == ("w1.x", "w1.y", "w1.psi")


def test_cli_runs_a_bogie_and_refuses_what_it_cannot_in_one_line(capsys):
    import json

    from validation.cli import main

    assert main(["critical-speed", "manchester_bogie", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["vehicle"] == "bogie" and out["labels"][0] == "bogie hunting"
    assert out["crossings"][0]["classification"]["groups"]
    assert main(["nonlinear-speed", "manchester_bogie", "--creep-coefficients", "hertz"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("railhunt: error: --creep-coefficients hertz: bogies and cars run with frozen")
    assert "\n" not in err
    assert main(["cases"]) == 0
    out = capsys.readouterr().out
    assert "manchester_car" in out and "manchester_bogie" in out


def test_old_suspended_wheelset_files_load_unchanged():
    for name in builtin_case_names(include_profile_cases=True):
        case = load_case(name)
        assert type(case) is SuspendedWheelsetCase and case.model == "suspended_wheelset"
    textbook = load_case("suspended_wheelset_textbook")
    assert (textbook.wheelset.W, textbook.primary.d_p, textbook.wheelset.gamma) == (133400.0, 0.62, 0.05)
    assert "wheelset.w1.gamma" not in parameter_paths()
