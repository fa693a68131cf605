"""Native against Exudyn on irregular track: the same case, the same realization, both models'
contact on the displaced rails (``docs/track_irregularities.md``, T7-T14 native, X1-X4 Exudyn).

The Manchester car on cones (gamma 0.15, a 0.75 m, linear creep without spin terms), 60 m/s (0.6
of its linear critical speed), 0.5 s on rails that carry all four channels at small amplitude (two
harmonics of alignment, level, cross level and gauge, wavelengths 9-25 m, 0.3-1 mm and 1 mrad),
faded in over 3 m from the leading wheelset: every wheelset's y (relative to its rails, the native
coordinate) and psi, every wheelset's guiding forces Y_left, Y_right and sum_Y, the frames'
lateral accelerations above every wheelset and the carbody floor's lateral accelerations, NRMS
within 3 % on the native 2 ms grid: the vehicle cross-validation's tolerance
(``tests/test_vehicle_cross_validation.py``), which the elastic contact of the Exudyn model
(k_n = 4e10 N/m: 1e-4 of the critical speed from the rigid limit) and its fixed 1 ms step leave
room for. Measured: y and psi 0.03-0.05 %, Y_left and Y_right 0.17-0.29 %, sum_Y 0.14-1.7 % (the
largest on w3, whose sum is the smallest, 2 kN against 10 kN per wheel), frame a_y 0.08-0.18 %,
floor a_y 0.05 %; with a 2 ms Exudyn step w3.sum_Y reached 4.2 %.

The two models share only the case, the track input and its one evaluator, and the per-contact
law; the rails enter one as joint offsets of a DeNOC linkage with rigid contact, the other as the
rails' pose in an elastic contact's user function.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_yaw_damper import cone_case

from validation.compare import nrms

V = 60.0
T_END = 0.5
NRMS_MAX = 0.03


def _track():
    from railcore.track_irregularity import TrackIrregularity
    from railcore.track_input import track_input

    s = np.arange(0.0, 900.0, 0.25)
    k = 2 * np.pi
    values = {"alignment": 1e-3 * np.sin(k * s / 20.0) + 0.5e-3 * np.cos(k * s / 11.0),
              "level": 1e-3 * np.sin(k * s / 15.0 + 0.3) + 0.3e-3 * np.sin(k * s / 9.0),
              "cross_level": 1e-3 * np.sin(k * s / 25.0 + 1.0),
              "gauge": 0.5e-3 * np.sin(k * s / 13.0 + 2.0)}
    return track_input(TrackIrregularity(s=s, values=values, source="four channels, two harmonics", periodic=True),
                       fade_in=3.0)


@pytest.fixture(scope="module")
def runs():
    import exudyn_models.vehicle as ev
    from exudyn_models.wheelset import ContactSettings
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.simulation import simulate
    from railcore.contact_model import ContactForceModel

    case = cone_case("manchester_car", damper=None, f12=0.0)
    track = _track()
    linear = ContactForceModel()
    rn = simulate(vehicle_model(case, forces=linear), V, t_end=T_END, rtol=1e-8, atol=1e-12, output_period=2e-3,
                  engine="compiled", track=track)
    re = ev.simulate(case, V, 0.0, T_END, ContactSettings(k_n=4e10), step=1e-3, output_period=2e-3, forces=linear,
                     track=track)
    return rn, re


def test_time_responses_on_irregular_track_native_vs_exudyn(runs):
    rn, re = runs
    wheelsets = ["w1", "w2", "w3", "w4"]
    names = [f"{w}.{c}" for w in wheelsets for c in ("y", "psi", "Y_left", "Y_right", "sum_Y")]
    names += [p.name + ".ay" for p in rn.frame] + [f"floor.{p.name}.ay" for p in rn.floor]
    assert len(rn.frame) == 4 and len(rn.floor) == 3
    assert set(names) <= set(re.names()) and set(names) <= set(rn.names())
    errors = {n: nrms(rn.t, rn.series(n), re.t, re.series(n), step=2e-3) for n in names}
    worst = max(errors, key=errors.get)
    assert errors[worst] < NRMS_MAX, (worst, errors)
    # the irregularities drive every wheelset: the rear bogie too (it meets the track 19 m later)
    for w in wheelsets:
        assert np.max(np.abs(rn.series(f"{w}.sum_Y"))) > 500.0, w  # N
        assert np.max(np.abs(rn.series(f"{w}.y"))) > 1e-4, w  # m, relative to the rails


def test_the_run_starts_on_perfect_track(runs):
    # the fade-in and the leading wheelset at s0: both runs start at rest from the centred pose
    rn, re = runs
    for w in ("w1", "w4"):
        assert abs(re.series(f"{w}.y")[0]) < 1e-9 and abs(rn.series(f"{w}.y")[0]) < 1e-12
    assert re.stats["track"]["source"] == "four channels, two harmonics"
