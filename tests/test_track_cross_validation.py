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

The creepage twin (``creep_velocity="rail_geometry"``, eq. T15) at the contact level: one state of
a cone wheelset relative to rails moving in all four channels, the native chain (DeNOC linkage with
the rheonomic terms T10-T11) carried into the Exudyn node's coordinates and rates (6 um deeper, for
a load), both models' creepages: the lateral and spin creepages within 1e-7 (seen 4.5e-9 and
2e-16), the longitudinal ones within 3e-5 (seen 1.3e-5: the 6 um penetration times the spin,
Omega 6e-6 / V = 2e-5), and the change from the material to the rail-geometry creepages within
1e-8 in all three (seen 3e-10; the penetration cancels): two implementations of the rails' motion, one law of their velocity.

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


def test_creepage_twins_at_one_state_native_vs_exudyn():
    import exudyn_models.vehicle as ev
    from exudyn_models.node_rotations import REF_ANGLES, angular_velocity_matrix
    from exudyn_models.track_contact import RailPose, _tait_bryan_xyz, track_contact_sides
    from exudyn_models.wheelset import _BODY_TO_WHEELSET, contact_sides
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.wheelset_linkage import linkage_on_track, rail_frame
    from native_model.wheelset.mechanism import PHI, PSI, ROTOR_LINK, rot_x, rot_z
    from railcore.contact_model import ContactForceModel
    from railcore.rail_velocity import creep_velocity_code

    v = 40.0
    case = cone_case("manchester_bogie", damper=None, f12=0.0)
    part = next(p for p in vehicle_model(case, forces=ContactForceModel()).parts if p.is_wheelset)
    w = ev.build_vehicle(case, v).wheelsets[0]
    setup = w.setup

    def sides_of(q, q_t, creep_state=None):
        return contact_sides(w.case, w.contact, v, q, q_t, None, setup.forces, None, setup.z_ref, creep_state)

    # every channel moving; the gauge at zero with a rate (the geometry the same in both models)
    pose = np.array([[1e-3, 2e-3, 3e-4], [-5e-4, 1.5e-3, -2e-4], [1e-3, -1e-3, 5e-5], [0.0, 2e-3, 0.0]])
    rails = RailPose(y=pose[0, 0], z=pose[1, 0], phi=pose[2, 0], g=pose[3, 0], dy=pose[0, 1], dz=pose[1, 1],
                     dphi=pose[2, 1], dg=pose[3, 1], ddy=pose[0, 2], V=v)
    q, qd = np.array([1e-3, 1.5e-3, 2e-3]), np.array([0.01, 0.05, 0.02])
    xi = {}
    for cv in ("material", "rail_geometry"):
        tl = linkage_on_track(part.wheelset, part.free, q[list(part.free)], qd[list(part.free)], v,
                              rail_frame(pose, v), creep_velocity_code(cv))
        th = tl.mechanism.theta
        angles = _tait_bryan_xyz(rot_z(th[PSI]) @ rot_x(th[PHI]) @ _BODY_TO_WHEELSET.T)
        omega, v_G = tl.mechanism.twists[ROTOR_LINK, :3], tl.mechanism.twists[ROTOR_LINK, 3:]
        q_e = np.concatenate([[th[0], th[1], th[2] - setup.z_ref - 6e-6], angles - REF_ANGLES])
        qt_e = np.concatenate([v_G, np.linalg.solve(angular_velocity_matrix(angles), omega)])
        exu = track_contact_sides(sides_of, q_e, qt_e, setup.z_ref, rails, cv)[0]
        tw = tl.creep.twists[ROTOR_LINK]
        nat = []
        for c in tl.contacts:  # the native contact law's creepages (L1) from its creep state
            slip = tw[3:] + np.cross(tw[:3], c.point - th[:3]) + np.array([v, 0.0, 0.0])
            nat.append([slip @ c.t_x / v, slip @ c.t_y / v, tw[:3] @ c.spin_normal / v])
        xi[cv] = np.array(nat), np.array([[e.xi_x, e.xi_y, e.phi_sp] for e in exu])
        assert min(e.normal_force for e in exu) > 1e4
        np.testing.assert_allclose(xi[cv][0][:, 1:], xi[cv][1][:, 1:], rtol=0, atol=1e-7)
        np.testing.assert_allclose(xi[cv][0][:, 0], xi[cv][1][:, 0], rtol=0, atol=3e-5)
    change_native = xi["rail_geometry"][0] - xi["material"][0]
    change_exudyn = xi["rail_geometry"][1] - xi["material"][1]
    assert np.max(np.abs(change_native[:, 1])) > 1e-4  # the twin's lateral creepages do differ
    np.testing.assert_allclose(change_native, change_exudyn, rtol=0, atol=1e-8)
