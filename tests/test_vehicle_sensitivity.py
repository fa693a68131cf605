"""Sensitivities of a vehicle's critical speed (validation.vehicle_analysis.vehicle_sensitivities)
against finite differences of the recomputed critical speed, on the conical bogie (tests/vehicle_cases.py).

The eigenvalue-derivative sensitivity and a central difference of V_cr (step 1e-3 relative, both
searches refined to 1e-9 m/s) agree to the difference's truncation error, O(step^2) ~ 1e-6
relative of dV_cr/dp times the curvature: 1e-3 relative leaves a wide margin and still catches a
wrong sign, a missing factor or a derivative taken at the wrong speed.
"""

import copy

import pytest

from railcore.case_file import case_from_mapping, with_parameters
from railcore.critical_speed import find_critical_speeds
from validation.vehicle_analysis import COORDINATE_PAIR, sensitivity_paths, vehicle_family, vehicle_sensitivities
from vehicle_cases import CONE_BOGIE

PATHS = ("wheelset.w1.gamma", "primary.w2.k_x_p", "bogie.b1.I_z_b", "secondary.b1.c_y_s")


def critical(case):
    s = case.speed
    r = find_critical_speeds(vehicle_family(case, "native"), s.V_min, s.V_max, n_scan=40, tol=1e-9,
                             coordinate_pair=COORDINATE_PAIR)
    return r.critical_speed.speed


@pytest.fixture(scope="module")
def bogie():
    return case_from_mapping(copy.deepcopy(CONE_BOGIE), "cone bogie")


def test_sensitivities_equal_differences_of_the_recomputed_critical_speed(bogie):
    table, skipped = vehicle_sensitivities(bogie, "native", list(PATHS))
    assert skipped == []
    for path in PATHS:
        row = table.row(path)
        h = 1e-3 * row.value
        up = critical(with_parameters(bogie, {path: row.value + h}))
        down = critical(with_parameters(bogie, {path: row.value - h}))
        fd = (up - down) / (2 * h)
        assert row.dV_dp == pytest.approx(fd, rel=1e-3), path


def test_every_component_parameter_is_listed_once_and_zeros_are_named(bogie):
    paths, skipped = sensitivity_paths(bogie)
    assert "wheelset.w1.gamma" in paths and "wheelset.w2.m_w" in paths and "primary.w1.k_x_p" in paths
    assert "primary.w1.left.k_x_p" not in paths  # per component, both axleboxes together
    assert len(paths) == len(set(paths))
    zero = with_parameters(bogie, {"secondary.c_x_s": 0.0})
    assert ("secondary.b1.c_x_s", "zero: no relative step") in sensitivity_paths(zero)[1]
