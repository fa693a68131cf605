"""Case files with real wheel/rail profiles ([wheelset] profile = "profiles" and [profiles]).

Every new error path gets one message naming the file and the key; conical cases are unchanged.
"""

from __future__ import annotations

import copy
import math
import shutil

import numpy as np
import pytest

from railcore.case_file import builtin_case_names, builtin_profile_names, case_from_mapping, load_case
from railcore.contact_loads import hertz_curvature_sums, static_creep_coefficients, static_normal_load
from railcore.errors import CaseError, ModelError
from railcore.parameters import ConicalProfile, WheelRailProfiles
from railcore.profiles import PROFILE_DIR

from profile_cases import GOOD


def changed(section, key, value=None, delete=False):
    data = copy.deepcopy(GOOD)
    if delete:
        del data[section][key]
    else:
        data.setdefault(section, {})[key] = value
    return data


def error(data, source="p.toml", **kw) -> str:
    with pytest.raises(CaseError) as info:
        case_from_mapping(data, source, **kw)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{source}: ")
    return msg


def test_builtin_s1002_case_centred_contact_and_creep():
    case = load_case("s1002_uic60_wheelset")
    w = case.wheelset
    prof = w.profile
    assert isinstance(prof, WheelRailProfiles) and not w.is_conical
    assert case.kinematics == "exact" and w.r_0 == 0.46 and prof.layout.r0 == 0.46
    assert prof.layout.rail_inclination == math.atan(1 / 40) and prof.rail.inclination == math.atan(1 / 40)
    # centred contact (docs/profile_contact.md): tape circle at 0.750 m, contact 3.25 mm outwards,
    # delta 1.39 deg, r 459.906 mm
    assert w.a == prof.a == pytest.approx(0.75325, abs=5e-6)
    assert math.degrees(prof.contact_angle) == pytest.approx(1.39, abs=0.005)
    assert prof.rolling_radius == pytest.approx(0.459906, abs=1e-6)
    table = prof.table()
    assert table.y.size == 201 and table.y[100] == 0.0 and table.y[0] == -0.010 and table.y[-1] == 0.010
    assert prof.centred is table.contacts[100]
    # Hertz: N0 = W / (2 cos delta0); curvatures from the table at y = 0
    assert static_normal_load(w) == pytest.approx(133400.0 / (2 * math.cos(prof.contact_angle)), rel=1e-15)
    A, B = hertz_curvature_sums(w, case.creep.material)
    c = prof.centred.left
    assert A == pytest.approx(0.5 * c.kappa_wheel_rolling, rel=1e-12)
    assert B == pytest.approx(0.5 * (c.kappa_wheel + c.kappa_rail), rel=1e-12)
    assert c.kappa_rail == pytest.approx(1 / 0.300, rel=2e-3)  # UIC60 crown radius 300 mm
    assert c.kappa_wheel < 0  # the S1002 tread is slightly concave there
    assert case.creep.source == "hertz-kalker" and case.creep.material.R_r is None
    assert case.creep.coefficients == static_creep_coefficients(w, case.creep.material)
    assert case.source


def test_profile_cases_are_hidden_from_the_conical_case_list_but_load_by_name():
    assert "s1002_uic60_wheelset" not in builtin_case_names()
    assert "s1002_uic60_wheelset" in builtin_case_names(include_profile_cases=True)
    assert {"MBench_S1002_v3", "MBench_UIC60_v3"} <= set(builtin_profile_names())


def test_gamma_raises_a_model_error_for_profile_cases_and_conical_cases_are_unchanged():
    w = case_from_mapping(GOOD, "p.toml").wheelset
    with pytest.raises(ModelError, match="the profile case has no single conicity; see railhunt contact"):
        w.gamma
    with pytest.raises(ModelError, match="no single conicity"):
        w.profile.gamma
    conical = load_case("suspended_wheelset_exact").wheelset
    assert isinstance(conical.profile, ConicalProfile) and conical.is_conical
    assert conical.gamma == 0.05 and conical.a == 0.7163


def test_mapping_table_settings_and_defaults():
    prof = case_from_mapping(GOOD, "p.toml").wheelset.profile
    assert prof.y_max == 0.002 and prof.n_table == 41
    assert prof.layout.gauge == 1.435 and prof.layout.gauge_depth == 0.014
    assert prof.layout.flange_back_distance == 1.360
    np.testing.assert_array_equal(prof.table().y, prof.y_values)
    assert prof.y_values[20] == 0.0
    assert prof.a == pytest.approx(load_case("s1002_uic60_wheelset").wheelset.a, rel=1e-12)


@pytest.mark.parametrize("key,value", [("gamma", 0.05), ("a", 0.75)])
def test_gamma_and_a_are_not_allowed_with_profiles(key, value):
    msg = error(changed("wheelset", key, value))
    assert msg.startswith(f"p.toml: wheelset.{key}: got {value!r}") and "follows from the profiles" in msg


def test_profiles_table_with_a_conical_case_is_an_error():
    data = copy.deepcopy(GOOD)
    data["wheelset"].update(profile="conical", gamma=0.05, a=0.7163)
    data["material"]["R_r"] = 0.3
    assert error(data).startswith("p.toml: profiles: a [profiles] table is given but wheelset.profile = 'conical'")


def test_profiles_case_needs_the_profiles_table():
    data = copy.deepcopy(GOOD)
    del data["profiles"]
    assert error(data).startswith("p.toml: profiles: missing required table [profiles]")


def test_conical_case_still_needs_gamma_a_and_r_r():
    data = copy.deepcopy(GOOD)
    del data["profiles"]
    data["wheelset"].update(profile="conical", gamma=0.05)
    assert "wheelset.a: missing required key" in error(data)
    data["wheelset"]["a"] = 0.7163
    assert error(data).startswith("p.toml: material.R_r: missing required key (rail crown radius")
    data["material"]["R_r"] = 0.3
    assert case_from_mapping(data, "p.toml").wheelset.gamma == 0.05


@pytest.mark.parametrize("key", ["wheel", "rail"])
def test_wheel_and_rail_are_required(key):
    assert error(changed("profiles", key, delete=True)).startswith(f"p.toml: profiles.{key}: missing required key")


@pytest.mark.parametrize("key,value,fragment", [
    ("n_table", 200, "expected an odd integer"),
    ("n_table", 2.5, "integer"),
    ("n_table", 1, "3 <= value"),
    ("y_max", 0.0, "0 < value <= 0.03"),
    ("y_max", 0.031, "0 < value <= 0.03"),
    ("gauge", -1.435, "0 < value"),
    ("rail_inclination", 0.2, "-0.1 <= value <= 0.1"),
    ("wheel", 1002, "a string"),
])
def test_profiles_key_ranges(key, value, fragment):
    msg = error(changed("profiles", key, value))
    assert msg.startswith(f"p.toml: profiles.{key}: got {value!r}") and fragment in msg


def test_unknown_profiles_key_is_rejected():
    msg = error(changed("profiles", "guage", 1.435))
    assert msg.startswith("p.toml: profiles.guage: unknown key; allowed keys in [profiles]: wheel, rail, gauge")


def test_missing_profile_file_names_the_key_and_the_path(tmp_path):
    msg = error(changed("profiles", "wheel", "no/such.prw"), base_dir=tmp_path)
    assert msg.startswith("p.toml: profiles.wheel: got 'no/such.prw': no such profile file")
    assert str(tmp_path / "no" / "such.prw") in msg and "MBench_S1002_v3" in msg


def test_profile_paths_are_relative_to_the_case_file(tmp_path):
    sub = tmp_path / "profiles"
    sub.mkdir()
    shutil.copy(f"{PROFILE_DIR}/MBench_S1002_v3.prw", sub / "s1002.prw")
    text = (tmp_path / "case.toml")
    lines = ["[case]", 'name = "rel"', 'model = "suspended_wheelset"', "[wheelset]", "m_w = 1022.0",
             "I_x_w = 678.0", "I_y_w = 120.0", "I_z_w = 678.0", "r_0 = 0.46", "W = 133400.0",
             'profile = "profiles"', "[profiles]", 'wheel = "profiles/s1002.prw"', 'rail = "MBench_UIC60_v3"',
             "y_max = 0.002", "n_table = 41", "[material]", "E = 210e9", "nu = 0.25", "[primary]",
             "k_x_p = 0.5e6", "k_y_p = 1.0e6", "c_x_p = 0.0", "c_y_p = 0.0", "d_p = 0.62", "[speed]",
             "V_min = 5.0", "V_max = 150.0"]
    text.write_text("\n".join(lines) + "\n")
    case = load_case(text)  # read from another working directory than the case's folder
    prof = case.wheelset.profile
    assert prof.wheel_path == str(sub / "s1002.prw") and prof.wheel_name == "profiles/s1002.prw"
    # a wheel file given by path gets the S1002 flange-back convention (-70 mm): same contact as built-in
    assert prof.a == pytest.approx(case_from_mapping(GOOD, "p.toml").wheelset.a, rel=1e-14)


def test_wrong_kind_and_unreadable_profile_files(tmp_path):
    msg = error(changed("profiles", "wheel", "MBench_UIC60_v3"))
    assert msg.startswith("p.toml: profiles.wheel: got 'MBench_UIC60_v3', a rail profile; expected a wheel")
    msg = error(changed("profiles", "rail", "MBench_S1002_v3"))
    assert msg.startswith("p.toml: profiles.rail: got 'MBench_S1002_v3', a wheel profile; expected a rail")
    (tmp_path / "junk.prr").write_text("spline.begin\n point.begin\n 1 2\n nonsense here\n")
    msg = error(changed("profiles", "rail", "junk.prr"), base_dir=tmp_path)
    assert msg.startswith(f"p.toml: profiles.rail: bad profile file {tmp_path / 'junk.prr'}: junk.prr: line 4")


@pytest.mark.parametrize("gauge,fragment", [
    (1.60, "at the end of the searched wheel profile"),   # the wheel rolls off the field side of the rail
    (2.00, "contact search failed"),                      # nothing under the wheel at all
])
def test_profiles_that_do_not_touch_the_rail(gauge, fragment):
    msg = error(changed("profiles", "gauge", gauge))
    assert msg.startswith("p.toml: profiles: the wheel does not touch the rail") and fragment in msg
    assert f"gauge ({gauge:g} m)" in msg


def test_textbook_kinematics_is_refused_for_profile_cases():
    msg = error(changed("case", "kinematics", "textbook"))
    assert msg.startswith("p.toml: case.kinematics: got 'textbook', expected 'exact' for wheelset.profile")
    assert "one conicity" in msg


def test_rail_crown_radius_is_not_allowed_with_profiles():
    msg = error(changed("material", "R_r", 0.3))
    assert msg.startswith("p.toml: material.R_r: got 0.3, but R_r is not allowed") and "rail profile" in msg


def test_non_hertzian_centred_contact_is_a_case_error(monkeypatch):
    import railcore.contact_loads as cl

    monkeypatch.setattr(cl, "hertz_curvature_sums", lambda w, m: (1.0, -0.1))
    msg = error(copy.deepcopy(GOOD))
    assert msg.startswith("p.toml: profiles: the centred contact is not Hertzian") and "give [creep]" in msg


def test_given_creep_coefficients_work_with_profiles():
    data = copy.deepcopy(GOOD)
    del data["material"]
    data["creep"] = {"f11": 1e7, "f12": 0.0, "f22": 0.0, "f33": 1e7}
    case = case_from_mapping(data, "p.toml")
    assert case.creep.source == "given" and case.creep.coefficients.f11 == 1e7
