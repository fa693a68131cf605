"""Tread hollowing per wheel (railcore/profile_wear.py, the case-file keys wheelset[.wJ[.side]].hollow_*):
the shape's smoothness, zero depth as the unworn contact, the closed form of the lowered band, the
equivalent conicity rising with depth, the case-file errors, and a study over a wheel's depth.

The contact tables are the costly part (several seconds each on S1002/UIC60): small grids, and the
disk cache (railcore.disk_cache) keeps them for the next run.
"""

import copy

import numpy as np
import pytest

from railcore.case_file import case_from_mapping, get_parameter, load_case, with_parameters
from railcore.errors import CaseError
from railcore.geometry.profile_contact import contact_table
from railcore.profiles import TrackLayout, manchester_benchmark_profiles
from railcore.profile_wear import DEFAULT_HALF_WIDTH, DEFAULT_SHOULDER, hollow_shape, hollowed_wheel, smootherstep
from railcore.vehicle import SidedWheelProfiles
from vehicle_cases import CONE_BOGIE

FIELDS = ("phi", "r_l", "r_r", "delta_l", "delta_r", "u_l", "u_r", "kappa_wheel_l", "kappa_wheel_r",
          "kappa_rail_l", "kappa_rail_r")


@pytest.fixture(scope="module")
def pair():
    """S1002 on UIC60 1:40 in the standard layout (that of the built-in s1002_uic60_wheelset), without
    building the case's whole table."""
    wheel, rail = manchester_benchmark_profiles()
    return wheel, rail, TrackLayout(r0=0.46)


def test_shape_is_c2_with_its_stated_ends():
    t = np.array([0.0, 1.0])
    assert smootherstep(t).tolist() == [0.0, 1.0]
    # S'(t) = 30 t^2 (1 - t)^2 and S''(t) = 60 t (1 - t) (1 - 2 t) vanish at both ends: the one-sided
    # difference quotients of the lift at the band's edge and at the shoulder's end go to 0 like h, h^2
    d, a, b = 3e-4, DEFAULT_HALF_WIDTH, DEFAULT_SHOULDER
    for edge in (a, a + b, -a, -a - b):
        for h in (1e-4, 1e-5):
            g = hollow_shape(np.array([edge - h, edge, edge + h]), d)
            slope_in, slope_out = (g[1] - g[0]) / h, (g[2] - g[1]) / h
            curv = (g[2] - 2 * g[1] + g[0]) / h ** 2
            assert abs(slope_in) < 40 * d / b * (h / b) ** 2 and abs(slope_out) < 40 * d / b * (h / b) ** 2
            assert abs(curv) < 100 * d / b ** 2 * (h / b)
    assert hollow_shape(np.array([0.0, a, a + b + 1e-6, -0.05]), d).tolist() == [d, d, 0.0, 0.0]
    assert hollow_shape(np.array([a + 0.5 * b]), d)[0] == pytest.approx(0.5 * d, abs=1e-18)  # S(1/2) = 1/2


def test_zero_depth_is_the_unworn_contact_and_a_depth_lowers_the_band(pair):
    wheel, rail, layout = pair
    y = np.array([0.0, 4e-4])  # centred, and just past the contact jump of the left wheel (u 3.3 -> -8.3 mm)
    opts = dict(cache=False, y_resolution=1e-6)  # computed here, not read from a cache
    new = contact_table(wheel, rail, layout, y, **opts)
    zero = contact_table(hollowed_wheel(wheel, 0.0), rail, layout, y, **opts)
    assert hollowed_wheel(wheel, 0.0).digest == wheel.digest
    for f in FIELDS:
        np.testing.assert_allclose(getattr(zero, f), getattr(new, f), rtol=0, atol=1e-15, err_msg=f)
    # a depth d lowers the band's bottom, unchanged in shape: where both contacts stay on it (|u| < a),
    # the wheelset sits d lower, each rolling radius is d smaller, and every angle and curvature is the
    # unworn one. Centred (u = 3.3 mm) to round-off; at y = 0.4 mm the left contact is at u = -8.3 mm,
    # 3.7 mm from a shoulder, where the cubic spline through the worn points differs from z + d by its
    # interpolation error of the shoulder's lift (measured 2e-9 m, 1.4e-8 rad): tolerances 1e-8 m, 1e-7 rad
    d = 1e-4
    worn = contact_table(hollowed_wheel(wheel, d), rail, layout, y, **opts)
    assert np.all(np.abs(new.u_l) < DEFAULT_HALF_WIDTH) and np.all(np.abs(new.u_r) < DEFAULT_HALF_WIDTH)
    for i, (length, angle) in enumerate(((1e-15, 1e-15), (1e-8, 1e-7))):
        for f in ("r_l", "r_r", "z"):
            assert getattr(worn, f)[i] == pytest.approx(getattr(new, f)[i] - d, abs=length), (f, i)
        for f in ("u_l", "u_r"):
            assert getattr(worn, f)[i] == pytest.approx(getattr(new, f)[i], abs=length), (f, i)
        for f in ("phi", "delta_l", "delta_r"):
            assert getattr(worn, f)[i] == pytest.approx(getattr(new, f)[i], abs=angle), (f, i)


def test_equivalent_conicity_rises_with_depth(pair):
    """EN 15302 at 2 and 3 mm amplitude; the lateral range up to 3.5 mm reaches the shoulders.

    Both wheels worn alike: the pair is symmetric, Delta r(-y) = -Delta r(y), so the table is computed
    for y >= 0 only and mirrored (half the cost of the slowest part).
    """
    from railcore.conicity import equivalent_conicity

    wheel, rail, layout = pair
    y = np.linspace(0.0, 3.5e-3, 15)
    out = []
    for d in (0.0, 1.5e-4, 3e-4):
        # y_resolution 1e-6 m: the jumps located to 1 um, ample for an integral over millimetres
        table = contact_table(hollowed_wheel(wheel, d), rail, layout, y, y_resolution=1e-6)
        dr = table.delta_r_diff
        # r0 and e of the centred unworn contact, as railhunt contact takes them (flange backs 1.360 m apart,
        # the flange back 70 mm inside the tape circle: the tape circle at 0.75 m from the centre line)
        if d == 0.0:
            r0, e = table.r_l[0], 0.5 * layout.flange_back_distance + 0.070 + table.u_l[0]
        res = equivalent_conicity(np.concatenate([-y[:0:-1], y]), np.concatenate([-dr[:0:-1], dr]), r0, e,
                                  [2e-3, 3e-3])
        assert all(r.status == "ok" for r in res)
        out.append([r.conicity for r in res])
    at2, at3 = np.array(out).T
    assert np.all(np.diff(at3) > 0.05)  # 0.18, 0.26, 0.35 (docs/studies.md)
    # the 2 mm cycle stays on the band's bottom at 0.15 mm (unchanged), and reaches a shoulder at 0.3 mm,
    # which the rail then touches first
    assert abs(at2[1] - at2[0]) < 1e-5 and at2[2] > at2[0] + 0.1


@pytest.fixture(scope="module")
def small_bogie(tmp_path_factory):
    """The built-in Manchester bogie on a contact table of 11 entries over +-1 mm (instead of 201 over
    +-10 mm; V_cr 98.274615183 m/s against 98.274615184 m/s with 41 entries over +-4 mm): a fraction
    of the cost of each new (worn) table."""
    from importlib import resources

    text = (resources.files("railcore.cases") / "manchester_bogie.toml").read_text()
    text = text.replace('rail = "MBench_UIC60_v3"', 'rail = "MBench_UIC60_v3"\nn_table = 11\ny_max = 0.001')
    path = tmp_path_factory.mktemp("wear") / "bogie.toml"
    path.write_text(text)
    return path


def test_case_file_keys_and_errors(small_bogie):
    car = load_case(str(small_bogie))
    assert get_parameter(car, "wheelset.w2.left.hollow_depth") == 0.0
    assert get_parameter(car, "wheelset.w2.right.hollow_half_width") == DEFAULT_HALF_WIDTH
    with pytest.raises(CaseError) as err:
        with_parameters(car, {"wheelset.w2.left.hollow_depth": -1e-4})
    assert "wheelset.w2.left.hollow_depth" in str(err.value) and "0 <= value <= 0.003" in str(err.value)
    with pytest.raises(CaseError) as err:  # the band reaches past the flange tip
        with_parameters(car, {"wheelset.hollow_depth": 1e-4, "wheelset.hollow_half_width": 0.04,
                              "wheelset.hollow_shoulder": 0.03})
    assert "wheelset.hollow_depth" in str(err.value) and "flange tip" in str(err.value)
    cone = copy.deepcopy(CONE_BOGIE)
    cone["wheelset"]["w1"] = {"left": {"hollow_depth": 1e-4}}
    with pytest.raises(CaseError) as err:
        case_from_mapping(cone, "cone")
    assert "wheelset.w1.left.hollow_depth" in str(err.value) and "conical" in str(err.value)


def test_a_study_over_one_wheels_depth(small_bogie, tmp_path):
    """The small-table Manchester bogie; w1's left wheel hollowed by 0 .. 20 um: a sided wheelset, a
    steady state off the centre line, and V_cr from the real worn contact."""
    from validation.study.engine import run_plain
    from validation.study.spec import read_study

    (tmp_path / "s.toml").write_text(f'[study]\nname = "hollow"\ncase = "{small_bogie}"\ndesign = "oat"\n'
                                     'levels = 2\n[parameters]\n'
                                     '"wheelset.w1.left.hollow_depth" = { range = [0.0, 2e-5] }\n')
    study = read_study(tmp_path / "s.toml")
    frame = run_plain(study).set_index("sample")
    assert (frame["status"] == "crossings").all(), frame["error"].tolist()
    assert frame.loc[1, "V_cr_m_s"] == frame.loc[0, "V_cr_m_s"]  # depth 0: the unworn case itself
    worn = with_parameters(load_case(str(small_bogie)), {"wheelset.w1.left.hollow_depth": 2e-5})
    assert isinstance(worn.vehicle.wheelsets[0].profile, SidedWheelProfiles)
    assert not isinstance(worn.vehicle.wheelsets[1].profile, SidedWheelProfiles)
    assert abs(frame.loc[2, "V_cr_m_s"] - frame.loc[0, "V_cr_m_s"]) > 0.05
