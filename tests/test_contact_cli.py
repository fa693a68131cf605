"""``railhunt contact``: contact functions, jumps and equivalent conicity of a case."""

from __future__ import annotations

import copy
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from railcore.conicity import klingel_wavelength
from validation.cli import main
from validation.contact_cli import contact_summary, print_summary


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def s1002():
    from railcore.case_file import load_case

    return contact_summary(load_case("s1002_uic60_wheelset"))


def test_s1002_json_tread_contact_and_flange_jump(capsys):
    code, out, err = run(capsys, "contact", "s1002_uic60_wheelset", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    assert d["profile"] == "profiles" and d["wheel"] == "MBench_S1002_v3" and d["rail"] == "MBench_UIC60_v3"
    # centred: tread contact (docs/profile_contact.md: delta 1.39 deg, r 459.906 mm)
    c = d["centred"]
    assert math.degrees(c["contact_angle_rad"]) == pytest.approx(1.39, abs=0.005)
    assert c["rolling_radius_m"] == pytest.approx(0.459906, abs=1e-6) and c["a_m"] == pytest.approx(0.75325, abs=5e-6)
    t = d["table"]
    y = np.array(t["y_m"])
    mid = y.size // 2
    assert y.size == 201 and y[mid] == 0.0 and t["rolling_radius_difference_m"][mid] == 0.0
    assert math.degrees(t["contact_angle_l_rad"][mid]) < 5.0
    # the flange jump at y = 6.2518 mm on the left wheel, mirrored on the right
    flange = [j for j in d["jumps"] if math.degrees(j["after"]["contact_angle_rad"]) > 60.0
              or math.degrees(j["before"]["contact_angle_rad"]) > 60.0]
    assert len(flange) == 2
    left = next(j for j in flange if j["side"] == "left")
    right = next(j for j in flange if j["side"] == "right")
    assert left["y_m"] == pytest.approx(6.2518e-3, abs=1e-7) and right["y_m"] == pytest.approx(-left["y_m"], abs=1e-9)
    assert left["y_after_m"] - left["y_before_m"] <= 2e-9
    assert math.degrees(left["before"]["contact_angle_rad"]) == pytest.approx(43.94, abs=0.01)
    assert math.degrees(left["after"]["contact_angle_rad"]) == pytest.approx(69.68, abs=0.01)
    # all six jumps (tread 0.2094 mm, flange root 4.8485 mm, flange 6.2518 mm), symmetric, sorted by y
    ys = [j["y_m"] * 1e3 for j in d["jumps"]]
    assert ys == sorted(ys) and np.allclose(ys, [-6.2518, -4.8485, -0.2094, 0.2094, 4.8485, 6.2518], atol=1e-4)
    # rows about every 1 mm, through y = 0
    assert np.allclose(np.diff(y[d["printed_rows"]]), 1e-3, rtol=0, atol=1e-12) and mid in d["printed_rows"]


def test_s1002_equivalent_conicity(s1002):
    ec = s1002["equivalent_conicity"]
    res = ec["results"]
    assert [r["amplitude_m"] for r in res] == pytest.approx([1e-3 * k for k in range(1, 11)])
    assert all(r["status"] == "ok" for r in res)   # the table is symmetric and reaches 10 mm
    g = {round(r["amplitude_m"] * 1e3): r["equivalent_conicity"] for r in res}
    # regression on this table (Delta r read piecewise linear between 0.1 mm entries, jumps included):
    # 0.368, 0.229, 0.184, 0.165 at 1-4 mm, then the flange-root and flange jumps raise it
    assert g[1] == pytest.approx(0.3684, abs=1e-3) and g[3] == pytest.approx(0.1835, abs=1e-3)
    assert g[4] == pytest.approx(0.1649, abs=1e-3) and g[10] == pytest.approx(1.1015, abs=1e-3)
    assert min(g.values()) == g[4] and g[10] > 1.0
    for r in res:
        assert r["wavelength_m"] == pytest.approx(klingel_wavelength(r["equivalent_conicity"], ec["r0_m"], ec["e_m"]),
                                                  rel=1e-12)


def test_s1002_text_and_plots(capsys, tmp_path):
    code, out, err = run(capsys, "contact", "s1002_uic60_wheelset", "--plot", str(tmp_path))
    assert code == 0 and err == ""
    assert "centred     a = 0.753255 m, delta0 = 1.3913 deg" in out
    assert "jumps       6" in out and "y =   +6.2518 mm, left  wheel" in out and "43.94 ->  69.68 deg" in out
    assert "   0.000   459.9063   459.9063    0.0000" in out
    assert "equivalent conicity (EN 15302" in out and "plots written to" in out
    for name in ("delta_r", "contact_angles", "roll", "equivalent_conicity"):
        assert (tmp_path / f"s1002_uic60_wheelset_{name}.png").read_bytes()[:4] == b"\x89PNG"


def test_conical_case_exact_cone_geometry(capsys):
    """Cone (gamma 0.05) on knife edges at +-a, tape circle at r0 = 0.4572 m, a = 0.7163 m.

    In the exact geometry the roll of the wheelset moves both contacts along the cones, so
    Delta r = 2 gamma y / (1 - r0 gamma / a) to first order (3.3 % above the textbook 2 gamma y;
    docs/profile_contact.md checks the same limit against cone_knife_edge), and the small-amplitude
    equivalent conicity is gamma / (1 - r0 gamma / a). The next term of the odd function Delta r is
    cubic: measured |Delta r / (2 k y) - 1| = 2.7e-7 at 10 mm and 2.8e-11 at 0.1 mm (k = gamma / (1 -
    r0 gamma/a)), so gamma_e/k - 1 grows as A^2: measured 2.0e-9 at 1 mm, 2.0e-7 at 10 mm. The
    tolerances (1e-9 at 0.1 mm, 3e-7 over the table; 5e-9 at 1 mm, 3e-7 up to 10 mm) bound these
    measurements with a little margin; the EN 15302 integration itself is exact for a
    piecewise-linear Delta r (test_conicity: 1e-11).
    """
    code, out, err = run(capsys, "contact", "suspended_wheelset_exact", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    gamma, a, r0 = 0.05, 0.7163, 0.4572
    k = gamma / (1.0 - r0 * gamma / a)
    assert d["profile"] == "conical" and d["gamma"] == gamma and d["a_m"] == a
    t = d["table"]
    y = np.array(t["y_m"])
    dr = np.array(t["rolling_radius_difference_m"])
    nz = y != 0.0
    ratio = dr[nz] / (2.0 * k * y[nz])
    assert np.max(np.abs(ratio - 1.0)) < 3e-7
    i = int(np.argmin(np.abs(y - 1e-4)))
    assert abs(dr[i] / (2 * k * y[i]) - 1.0) < 1e-9
    assert dr[i] / (2 * gamma * y[i]) == pytest.approx(1.0 / (1.0 - r0 * gamma / a), rel=1e-9)  # not 1
    assert d["jumps"] == [] and not any(t["two_point_l"]) and not any(t["two_point_r"])
    assert math.degrees(d["centred"]["contact_angle_rad"]) == pytest.approx(math.degrees(math.atan(gamma)), abs=1e-12)
    res = d["equivalent_conicity"]["results"]
    assert all(r["status"] == "ok" for r in res)
    assert res[0]["amplitude_m"] == pytest.approx(1e-3) and abs(res[0]["equivalent_conicity"] / k - 1) < 5e-9
    assert max(abs(r["equivalent_conicity"] / k - 1) for r in res) < 3e-7


def test_textbook_case_text_output(capsys):
    code, out, _ = run(capsys, "contact", "suspended_wheelset_textbook")
    assert code == 0
    assert "(exact cone on knife edges)" in out and "jumps       0 (the contact point moves continuously)" in out
    assert "0.05165" in out


def test_beyond_table_amplitudes_are_reported_not_extrapolated(capsys, s1002):
    s = copy.deepcopy(s1002)
    s["equivalent_conicity"]["results"].append({"amplitude_m": 0.012, "equivalent_conicity": None,
                                                "wavelength_m": None, "status": "beyond_table"})
    print_summary(s)
    out = capsys.readouterr().out
    assert "12.000            -               -  beyond_table (not extrapolated)" in out


@pytest.mark.parametrize("argv,fragment", [
    (["contact", "no_such_case"], "no such file and no built-in case"),
    (["contact", "CASE.toml"], "profiles.gauge: got 0.0"),
])
def test_bad_input_one_line_exit_2(capsys, tmp_path, argv, fragment):
    from importlib import resources

    text = (resources.files("railcore.cases") / "s1002_uic60_wheelset.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("gauge = 1.435", "gauge = 0.0"))
    argv = [str(bad) if a == "CASE.toml" else a for a in argv]
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.startswith("railhunt: error: ") and fragment in err and err.count("\n") == 1


def test_contact_summary_lists_the_creep_coefficients_that_follow_the_contact():
    from railcore.case_file import load_case
    from validation.contact_cli import contact_summary

    case = load_case("s1002_uic60_wheelset")
    s = contact_summary(case)
    cc = s["creep_coefficients"]
    y = s["table"]["y_m"]
    assert len(cc["f11_l_N"]) == len(cc["f22_r_Nm2"]) == len(y)
    i = min(range(len(y)), key=lambda k: abs(y[k]))
    c = case.creep.coefficients
    assert cc["f11_l_N"][i] == pytest.approx(c.f11, rel=1e-10)
    assert cc["f22_r_Nm2"][i] == pytest.approx(c.f22, rel=1e-10)
    assert cc["c33_clamped"] and all(abs(e["y_m"]) > 6.25e-3 for e in cc["c33_clamped"])
    assert contact_summary(load_case("suspended_wheelset_exact"))["creep_coefficients"] is None


def test_vehicle_contact_per_distinct_wheelset(capsys, tmp_path):
    """A car's four equal wheelsets give one summary standing for w1 .. w4. Its geometry is the
    suspended S1002 case's (same profiles, layout and r_0: the tables must be equal, 1e-12 m), and
    its creep coefficients are at the car's own static wheel load, W / (2 cos delta0) with
    W = g (m_w + m_b / 2 + m_c / 4) = 109 092 N from the masses (not the suspended case's 133.4 kN)."""
    code, out, _ = run(capsys, "contact", "manchester_car", "--json")
    assert code == 0
    s = json.loads(out)
    assert s["model"] == "car" and [g["wheelsets"] for g in s["wheelsets"]] == [["w1", "w2", "w3", "w4"]]
    g = s["wheelsets"][0]
    ref = contact_summary(__import__("railcore.case_file", fromlist=["load_case"]).load_case("s1002_uic60_wheelset"))
    for key in ("r_l_m", "r_r_m", "contact_angle_l_rad", "roll_rad", "height_m"):
        np.testing.assert_allclose(g["table"][key], ref["table"][key], rtol=0, atol=1e-12)
    W = 9.81 * (1813.0 + 2615.0 / 2 + 32000.0 / 4)
    assert g["creep_coefficients"]["normal_load_N"] == pytest.approx(
        W / (2 * math.cos(g["centred"]["contact_angle_rad"])), rel=1e-3)
    code, out, _ = run(capsys, "contact", "manchester_car", "--plot", str(tmp_path))
    assert code == 0 and "== manchester_car: wheelsets w1, w2, w3, w4" in out
    assert any(p.name.startswith("manchester_car.w1") for p in tmp_path.iterdir())


def test_vehicle_contact_groups_and_sided_cone_kinematic_centre():
    """A cone bogie: one conical group for w1, w2. With w1's left cone E = 0.5 mm larger it is a
    group of its own, summarized on its asymmetric table: the radii are equal, r_0 + E/2 on both
    sides with no roll, where the wheelset stands at y_0 = -E / (2 gamma) (cones on knife edges:
    r_l = r_0 + E + gamma y, r_r = r_0 - gamma y), so Delta r = 0 there: the kinematic centre to
    1e-9 m (Delta r is linear to 1e-6 of its value over a 0.4 mm table step: the chord's root is
    exact to far below that). The equivalent conicity of the oscillation about it is the symmetric
    cones' gamma / (1 - r_0 gamma / a) (the offset moves the centre, not the slope) to 1e-4."""
    from tests.uneven_cases import A, GAMMA, R_0, cone_bogie_case, uneven_bogie
    from validation.contact_cli import vehicle_wheelset_groups

    groups = vehicle_wheelset_groups(cone_bogie_case())
    assert [names for names, _ in groups] == [("w1", "w2")]
    s = contact_summary(groups[0][1])
    assert s["profile"] == "conical" and s["gamma"] == pytest.approx(0.15) and s["case"] == "uneven_cone_bogie.w1"
    assert s["centred"]["kinematic_centre_m"] == 0.0
    E = 0.5e-3
    groups = vehicle_wheelset_groups(uneven_bogie(e_left=E))
    assert [names for names, _ in groups] == [("w1",), ("w2",)]
    s = contact_summary(groups[0][1])
    assert s["sided"] and s["wheel"] == "left (left), right (right)"
    assert s["centred"]["kinematic_centre_m"] == pytest.approx(-E / (2 * GAMMA), abs=1e-9)
    i = s["table"]["y_m"].index(0.0)
    assert s["table"]["rolling_radius_difference_m"][i] > 0.0  # the larger left wheel
    ok = [r for r in s["equivalent_conicity"]["results"] if r["status"] == "ok"]
    assert len(ok) >= 9
    for r in ok:
        assert r["equivalent_conicity"] == pytest.approx(GAMMA / (1 - R_0 * GAMMA / A), rel=1e-4)


@pytest.fixture(scope="module")
def s1002_car():
    from railcore.case_file import load_case

    return load_case("manchester_car")


def _sided_view(car, left, right, creep_right=None):
    from railcore.vehicle import SidedWheelProfiles
    from validation.contact_cli import WheelsetView

    w = car.vehicle.wheelsets[0]
    profile = SidedWheelProfiles(left, right)
    return WheelsetView("sided.w1", car.origin, replace(w, profile=profile, a=profile.a),
                        car.vehicle.creep[0].left, creep_right)


def test_sided_summary_of_two_equal_wheels_is_the_symmetric_one():
    """The same cone pair on both sides as a sided wheelset: the asymmetric search gives the
    symmetric summary (the sided search is the symmetric one step for step: the tables to 1e-15 m
    on the entries both hold, the kinematic centre 0 and the conicity to 1e-12 relative)."""
    from tests.uneven_cases import GAMMA, cone, knife_pair, uneven_bogie
    from validation.contact_cli import vehicle_wheelset_groups

    case = uneven_bogie(e_left=0.0, right_creep_factor=1.0)
    (names, view), _ = vehicle_wheelset_groups(case)  # w1 sided (equal cones), w2 conical
    assert names == ("w1",)
    sym = knife_pair(cone(GAMMA, 0.0, "cone"))
    ref = contact_summary(replace(view, wheelset=replace(view.wheelset, profile=sym, a=sym.a)))
    s = contact_summary(view)
    assert s["sided"] and ref.get("sided") is None
    y, y_ref = np.asarray(s["table"]["y_m"]), np.asarray(ref["table"]["y_m"])
    common = np.intersect1d(y, y_ref)
    assert common.size == y_ref.size
    i, k = np.searchsorted(y, common), np.searchsorted(y_ref, common)
    for key in ("r_l_m", "r_r_m", "contact_angle_l_rad", "contact_angle_r_rad", "roll_rad", "height_m"):
        np.testing.assert_allclose(np.asarray(s["table"][key])[i], np.asarray(ref["table"][key])[k], rtol=0, atol=1e-15)
    assert s["centred"]["kinematic_centre_m"] == pytest.approx(0.0, abs=1e-15)
    for r, q in zip(s["equivalent_conicity"]["results"], ref["equivalent_conicity"]["results"]):
        assert r["status"] == q["status"]
        if r["status"] == "ok":
            assert r["equivalent_conicity"] == pytest.approx(q["equivalent_conicity"], rel=1e-12)


def _tread_cone(gamma: float, e: float, name: str):
    """A cone of conicity gamma, radius r0 + e at the tape circle, 70 mm from its flange back
    (placed like S1002)."""
    from railcore.profiles import Profile

    u = np.linspace(-0.06, 0.06, 241)
    return Profile("wheel", u, gamma * u - e, name=name, source="test_contact_cli", flange_back=-0.07)


def test_sided_summary_mirrors_when_the_wheels_swap(s1002_car):
    """Cones (gamma 0.05) on the car's UIC60 rails, the right one 0.3 mm larger (its creep
    reduction 10 % lower), then the two swapped: the second wheelset is the mirror of the first,
    so its table at y is the first's at -y with the sides exchanged (Delta r(y) -> -Delta r(-y),
    roll -> -roll, the kinematic centre -> -y_0) and its creep coefficients (Hertz on the rail's
    crown, each side's own reduction) swap sides likewise: an independent check of every per-side
    index in the summary, to 1e-9 relative (separate searches, tolerances far below that). The
    kinematic centre is the cones' +E / (2 gamma) = 3 mm to 1e-6 m (the rail crown moves the
    contact a little as the axle rolls)."""
    rails = replace(s1002_car.vehicle.wheelsets[0].profile, n_table=21, y_max=0.005)
    pair = replace(rails, wheel=_tread_cone(0.05, 0.0, "cone"), wheel_name="cone")
    worn = replace(rails, wheel=_tread_cone(0.05, 0.3e-3, "cone +0.3 mm"), wheel_name="cone +0.3 mm")
    c = s1002_car.vehicle.creep[0].left
    lower = replace(c, reduction=0.9 * c.reduction)
    a = contact_summary(_sided_view(s1002_car, pair, worn, creep_right=lower))
    b_view = _sided_view(s1002_car, worn, pair)
    b = contact_summary(replace(b_view, creep=lower, creep_right=c))
    ta, tb = a["table"], b["table"]
    np.testing.assert_allclose(ta["y_m"], [-y for y in reversed(tb["y_m"])], rtol=0, atol=1e-15)
    rev = lambda v: np.asarray(v)[::-1]
    np.testing.assert_allclose(ta["r_l_m"], rev(tb["r_r_m"]), rtol=1e-9)
    np.testing.assert_allclose(ta["rolling_radius_difference_m"], -rev(tb["rolling_radius_difference_m"]),
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ta["roll_rad"], -rev(tb["roll_rad"]), rtol=1e-9, atol=1e-12)
    y0 = a["centred"]["kinematic_centre_m"]
    assert y0 == pytest.approx(0.3e-3 / (2 * 0.05), abs=1e-6)
    assert b["centred"]["kinematic_centre_m"] == pytest.approx(-y0, rel=1e-9)
    ca, cb = a["creep_coefficients"], b["creep_coefficients"]
    for key in ("f11", "f22", "f33"):
        unit = {"f11": "N", "f22": "Nm2", "f33": "N"}[key]
        np.testing.assert_allclose(ca[f"{key}_l_{unit}"], rev(cb[f"{key}_r_{unit}"]), rtol=1e-9)
        np.testing.assert_allclose(ca[f"{key}_r_{unit}"], rev(cb[f"{key}_l_{unit}"]), rtol=1e-9)
    i = ta["y_m"].index(0.0)
    assert ca["f33_r_N"][i] == pytest.approx(0.9 * ca["f33_l_N"][i], rel=0.01)  # the lower reduction; radii 0.07 % apart
