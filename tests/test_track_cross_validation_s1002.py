"""Native against Exudyn on irregular track on real profiles: the built-in ``manchester_car``
(S1002 on UIC60 1:40, its contact forces: Shen-Hedrick-Elkins saturation, frozen Hertz-Kalker
creep coefficients) at 160 km/h, 0.3 s on an ERRI high-disturbance realization of all four
channels (``german_high``, 3-70 m, 200 m, seed 0; the gauge channel included), faded in over 5 m
from the leading wheelset: the front bogie's wheelsets run 8 m of full irregularity. The native
model on its compiled path at rtol 1e-8 with the exact gauge twin (``gauge_pose="per_side"``,
``docs/track_irregularities.md`` T16-T18: each wheel's gap at its own rail), the Exudyn model
with the validation's contact stiffness (k_n 4e10 N/m) at a 1 ms generalized-alpha step. NRMS on
the native 2 ms grid (``validation.compare.nrms``, Exudyn against native).

Tolerances, from what was measured on this run (2026-12-18) and on the ERRI low runs of
``benchmarks/track_native_vs_exudyn.py`` (docs/track_irregularities.md):

- the wheelsets' lateral displacements (relative to their rails) and yaw angles, and the floor's
  lateral accelerations: NRMS <= 0.8 %. Measured 0.23-0.27 % (y, psi) and 0.16-0.24 % (floor);
  with the native gauge simplification (``gauge_pose="pair"``: the pair's pose at y) the same run
  gives 1.2-1.6 % and 1.3 %, so the bound separates the exact twin from the simplification.
- the guiding forces: NRMS <= 10 % for sum_Y and <= 15 % for each wheel's Y. Measured sum_Y 1.8 and
  4.3 %, Y_left / Y_right 1.0-8.1 % (8.8 % with the simplification: the forces are not what
  separates the two poses). The per-wheel forces jump where a wheel crosses one of the S1002
  tread's contact jumps; Exudyn's fixed step crosses them without locating them and its elastic
  wheelset rings there (the alignment alone at a 0.25 ms step already gave Y_left 6.5 %): about
  twice the largest measured.
- the frame's lateral acceleration above w1: NRMS <= 8 % (measured 2.6 %; 3.5 % with the
  simplification), the same jumps seen through the primary suspension.
- the statistics the ride assessment is made of: every compared signal's r.m.s. within 2 % of the
  native one (measured within 0.5 %).

It fails when either model misses the track: with the Exudyn run on perfect track every NRMS is
0.95-1.0 (measured), and the response must be the track's (w1's lateral motion r.m.s. above
1 mm, its guiding-force sum above 1 kN; measured 2.6 mm and 4.1 kN).
"""

from __future__ import annotations

import numpy as np
import pytest

from validation.compare import nrms

V = 160.0 / 3.6
T_END = 0.3
WHEELSETS = ("w1", "w2")  # the front bogie: the rear one meets the track 17.5 m later
MOTION = [f"{w}.{c}" for w in WHEELSETS for c in ("y", "psi")]
FLOOR = ["floor.b1.ay", "floor.mid.ay", "floor.b2.ay"]
SUMS = [f"{w}.sum_Y" for w in WHEELSETS]
WHEEL_FORCES = [f"{w}.{c}" for w in WHEELSETS for c in ("Y_left", "Y_right")]
FRAME = ["b1.w1.ay"]
#: NRMS bounds (module docstring)
BOUNDS = {**dict.fromkeys(MOTION + FLOOR, 0.008), **dict.fromkeys(SUMS, 0.10), **dict.fromkeys(WHEEL_FORCES, 0.15),
          **dict.fromkeys(FRAME, 0.08)}
RMS_RTOL = 0.02


def _runs():
    import exudyn_models.vehicle as ev
    from exudyn_models.wheelset import ContactSettings
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.simulation import simulate
    from railcore.case_file import load_case
    from railcore.track_input import track_input
    from railcore.track_irregularity import realize, spectrum
    from validation.exudyn_comparison import CONTACT_STIFFNESS

    case = load_case("manchester_car")
    track = track_input(realize(spectrum("german_high"), 200.0, seed=0), fade_in=5.0)
    assert "gauge" in track.channels
    forces = case.contact_forces
    rn = simulate(vehicle_model(case, forces=forces), V, t_end=T_END, rtol=1e-8, atol=1e-11, output_period=2e-3,
                  engine="compiled", track=track, gauge_pose="per_side")
    re = ev.simulate(case, V, 0.0, T_END, ContactSettings(k_n=CONTACT_STIFFNESS), step=1e-3, output_period=2e-3,
                     forces=forces, track=track)
    return rn, re


def test_s1002_car_on_erri_high_track_native_vs_exudyn():
    rn, re = _runs()
    assert rn.stats["engine"] == "compiled" and rn.event is None
    errors = {n: nrms(rn.t, rn.series(n), re.t, re.series(n), step=2e-3) for n in BOUNDS}
    failed = {n: e for n, e in errors.items() if not e <= BOUNDS[n]}
    assert not failed, (failed, errors)
    for n in BOUNDS:
        a, b = (float(np.sqrt(np.mean(np.asarray(r.series(n)) ** 2))) for r in (rn, re))
        assert b == pytest.approx(a, rel=RMS_RTOL), n
    # a model that misses the track input (or a track too weak to excite it) must not pass (one
    # test: the two runs, ~6 s, plus the S1002 table when the session's cache is empty, ~12 s, once)
    for r in (rn, re):
        assert np.sqrt(np.mean(r.series("w1.y") ** 2)) > 1e-3  # m, relative to its rails
        assert np.sqrt(np.mean(r.series("w1.sum_Y") ** 2)) > 1e3  # N
        assert abs(r.series("w1.y")[0]) < 1e-9  # from the centred run: the fade-in
