"""The formulation-neutral assessment of a run (validation/ride.py, docs/ride_quality.md "The
assessment of a run") on synthetic responses with known answers.

- Floor: a lateral harmonic of 1.6 Hz and a vertical one of 5 Hz (whole periods in a 5 s block):
  every block's weighted r.m.s. is A |W(f)| / sqrt 2, so N_MV = 6 sqrt((A_y |Wd|)^2 + (A_z |Wb|)^2) / sqrt 2
  within the digital weighting's 0.4 % (docs/ride_quality.md) and the start transient (the run
  ramps in over 2 s, as the track's fade-in); Sperling Wz = (b B(f))^0.3 (b in cm/s^2).
- Stability: a guiding-force sum F sin(2 pi 6 t) plus a 1 Hz disturbance outside the band; f0 is
  found at 6 Hz (to 0.02 Hz, the parabola through a 0.1 Hz Welch bin), the band-passed sliding
  r.m.s. is F / sqrt 2 (the 4th-order band-pass's gain at f0 is 1; 2 % for its start
  transient), and the verdict flips across the limit (R6) from Q0 = W / 2; the frame
  acceleration likewise against (R7).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from vehicle_cases import CONE_CAR

from railcore.case_file import case_from_mapping
from railcore.floor_points import FloorPoint
from railcore.ride.stability import bogie_acceleration_limit, guiding_force_limit
from railcore.ride.weighting import gain, sperling_weight
from validation.ride import RideSettings, RunAssessment, RunCurves, assess_run, bogie_mass, spectral_peak

FS, T, V = 500.0, 30.0, 50.0


class FakeResponse:
    """A response by the shared series names (native and Exudyn responses have the same three)."""

    def __init__(self, t, series, floor=()):
        self.t, self._series, self.floor = t, series, floor

    def series(self, name):
        try:
            return self._series[name]
        except KeyError:
            raise KeyError(f"no output {name!r}") from None


@pytest.fixture(scope="module")
def vehicle():
    return case_from_mapping(copy.deepcopy(CONE_CAR), "cone car").vehicle


def _ramp(t):
    # 2 s raised-cosine fade-in: the run starts at rest, as on the track's fade-in
    return np.where(t < 2.0, 0.5 * (1 - np.cos(np.pi * np.minimum(t, 2.0) / 2.0)), 1.0)


def _response(vehicle, F_scale=1.0, a_scale=1.0, drop=(), T=T):
    t = np.arange(int(T * FS)) / FS
    r = _ramp(t)
    Ay, Az = 0.3, 0.2  # m/s^2
    floor = (FloorPoint("b1", np.array([9.5, 0.0, 1.2]), np.zeros(3)),
             FloorPoint("mid", np.array([0.0, 0.0, 1.2]), np.zeros(3)))
    series = {}
    for p in floor:
        series[f"floor.{p.name}.ax"] = np.zeros_like(t)
        series[f"floor.{p.name}.ay"] = Ay * r * np.sin(2 * np.pi * 1.6 * t)
        series[f"floor.{p.name}.az"] = Az * r * np.sin(2 * np.pi * 5.0 * t)
    for j, w in enumerate(vehicle.wheelsets, start=1):
        F = F_scale * math.sqrt(2) * guiding_force_limit(0.5 * w.W)  # r.m.s. = F_scale x limit
        series[f"w{j}.sum_Y"] = r * (F * np.sin(2 * np.pi * 6.0 * t) + 0.5 * F * np.sin(2 * np.pi * 1.0 * t))
        k = vehicle.wheelset_bogie[j - 1]
        a = a_scale * math.sqrt(2) * bogie_acceleration_limit(bogie_mass(vehicle, k))
        series[f"b{k}.w{j}.ay"] = r * a * np.sin(2 * np.pi * 6.0 * t + j)
    for name in drop:
        series.pop(name)
    return FakeResponse(t, series, floor), (Ay, Az)


def test_comfort_of_harmonics_against_the_closed_forms(vehicle):
    resp, (Ay, Az) = _response(vehicle)
    a = assess_run(resp, V, vehicle, RideSettings(t_skip=0.0))
    wy, wz = Ay * gain("Wd", 1.6) / math.sqrt(2), Az * gain("Wb", 5.0) / math.sqrt(2)
    want = 6.0 * math.hypot(wy, wz)
    assert [p.point for p in a.comfort] == ["b1", "mid"]
    for p in a.comfort:
        assert p.N_MV == pytest.approx(want, rel=5e-3)
        assert p.a95[1] == pytest.approx(wy, rel=5e-3) and p.a95[2] == pytest.approx(wz, rel=5e-3)
        assert p.a95[0] == 0.0 and p.position[1] == 0.0
        # the ramp's mean square over its 2 s is 3/8: r.m.s. A / sqrt 2 x sqrt((28 + 0.75) / 30)
        assert p.rms[1] == pytest.approx(Ay / math.sqrt(2) * math.sqrt(28.75 / 30), rel=1e-3)
        assert p.cc_max[1] == pytest.approx(wy, rel=5e-3)
        # Sperling: (b B(f))^0.3 with b the peak in cm/s^2, every block after the ramp
        assert p.wz_lateral[1] == pytest.approx((100 * Ay * sperling_weight(1.6, "lateral")) ** 0.3, rel=1e-3)
        assert p.wz_vertical[1] == pytest.approx((100 * Az * sperling_weight(5.0)) ** 0.3, rel=1e-3)
        assert p.blocks == 6
    assert a.N_MV == pytest.approx(want, rel=5e-3)
    assert a.verdicts()["comfort_N_MV"] == ("pass" if want < 2.0 else "fail")


def test_stability_criteria_find_f0_and_flip_at_their_limits(vehicle):
    for scale, verdict in ((0.9, "pass"), (1.1, "fail")):
        a = assess_run(_response(vehicle, F_scale=scale, a_scale=scale)[0], V, vehicle, RideSettings(t_skip=2.0))
        assert len(a.normal) == 4 and len(a.simplified) == 4
        for c in (*a.normal, *a.simplified):
            assert c.f0 == pytest.approx(6.0, abs=0.02) and c.f0_source == "spectrum peak"
            assert c.ratio == pytest.approx(scale, rel=2e-2), c.signal
        assert a.verdicts()["stability_normal"] == verdict
        assert a.verdicts()["stability_simplified"] == verdict
    w1 = a.normal[0]
    assert w1.limit == pytest.approx(guiding_force_limit(0.5 * vehicle.wheelsets[0].W))
    assert a.simplified[0].signal == "b1.w1.ay" and a.simplified[2].signal == "b2.w3.ay"
    # the sliding windows cover the run after t_skip = 2 s (100 m at 50 m/s): ends every 10 m from
    # 100 + 100 m to the run's end at 30 s, 1500 m
    s, r = a.curves.sliding["w1.sum_Y"]
    assert s[0] == pytest.approx(200.0) and s[-1] == pytest.approx(1500.0, abs=10.0)


def test_a_given_f0_is_used_and_a_wrong_one_misses_the_hunting(vehicle):
    resp = _response(vehicle)[0]
    at = assess_run(resp, V, vehicle, RideSettings(f0=6.0, t_skip=2.0))
    off = assess_run(resp, V, vehicle, RideSettings(f0=12.0, t_skip=2.0))
    assert at.normal[0].f0_source == "given"
    assert at.normal[0].ratio == pytest.approx(1.0, rel=2e-2) and off.normal[0].ratio < 0.1


def test_missing_series_are_named_and_not_assessed(vehicle):
    names = [f"w{j}.sum_Y" for j in range(1, 5)]
    resp = _response(vehicle, drop=names)[0]
    a = assess_run(resp, V, vehicle)
    assert a.missing == tuple(names) and a.normal == ()
    assert a.verdicts()["stability_normal"] == "not assessed"
    assert a.verdicts()["stability_simplified"] in ("pass", "fail")


def test_json_round_trip_and_the_unverified_marks(vehicle):
    a = assess_run(_response(vehicle)[0], V, vehicle, RideSettings(t_skip=2.0))
    d = a.to_json()
    assert d["unverified"] and d["floor_lateral_offset_m"] == [0.0]
    b = RunAssessment.from_json(d, RunCurves.from_json(a.curves.to_json()))
    assert b == a
    np.testing.assert_array_equal(b.curves.sliding["w2.sum_Y"][1], a.curves.sliding["w2.sum_Y"][1])


def test_bad_inputs_are_named(vehicle):
    resp = _response(vehicle)[0]
    slow = FakeResponse(resp.t[::2], {k: v[::2] for k, v in resp._series.items()}, resp.floor)
    with pytest.raises(ValueError, match="400 Hz"):
        assess_run(slow, V, vehicle)
    with pytest.raises(ValueError, match="at least one 5 s block"):
        assess_run(resp, V, vehicle, RideSettings(t_skip=28.0))
    with pytest.raises(ValueError, match="f0"):
        RideSettings(f0=1.0)
    with pytest.raises(ValueError, match="vertical weighting"):
        RideSettings(vertical_weighting="Wk")


def test_a_jittered_output_grid_is_resampled(vehicle):
    # a fixed-step integrator's sample one 0.25 ms step late here and there, the last one twice, an end time off the grid: the same N_MV and
    # EN 14363 ratios as on the even grid (to the linear interpolation's 1e-3)
    resp = _response(vehicle, T=12.0)[0]
    t = resp.t.copy()
    t[7::50] += 2.5e-4
    t = np.append(t, [t[-1], t[-1] + 1e-3])  # the last sample written twice, and an end off the grid
    jit = FakeResponse(t, {n: np.interp(t, resp.t, v) for n, v in resp._series.items()}, resp.floor)
    a, b = (assess_run(r, V, vehicle, RideSettings(t_skip=2.0)) for r in (resp, jit))
    assert b.N_MV == pytest.approx(a.N_MV, rel=1e-3)
    for x, y in zip(a.normal + a.simplified, b.normal + b.simplified):
        assert y.ratio == pytest.approx(x.ratio, rel=1e-3)


def test_spectral_peak_between_bins():
    t = np.arange(int(40 * FS)) / FS
    assert spectral_peak(np.sin(2 * np.pi * 4.23 * t), FS) == pytest.approx(4.23, abs=0.02)
