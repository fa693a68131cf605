"""The native vehicle on irregular track (docs/track_irregularities.md, eqs. T7-T14): reference and
compiled paths, the guiding forces and the frame accelerations.

Independent references: the nominal-track equations (zero irregularity, and a uniform offset of
the whole vehicle, which must change nothing relative to the rails); the reference DeNOC path
(general chain algorithms) for the compiled kernels; Newton's second law of each wheelset for the
guiding forces; central differences of the frame points' velocities for their accelerations; the
quasi-static limit of a long alignment wave (the wheelset follows the track).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from vehicle_cases import CONE_BOGIE, CONE_CAR

from native_model.vehicle.compiled_simulation import compiled, simulate_compiled
from native_model.vehicle.dynamics import _track_states, dynamics, track_frames
from native_model.vehicle.model import vehicle_model
from native_model.vehicle.response import frame_points
from native_model.vehicle.simulation import simulate
from railcore.case_file import case_from_mapping
from railcore.contact_model import ContactForceModel
from railcore.errors import CaseError
from railcore.track_input import track_input
from railcore.track_irregularity import CHANNELS, TrackIrregularity, german_spectrum, realize

SHE = ContactForceModel("shen_hedrick_elkins", 0.3)


@pytest.fixture(scope="module")
def bogie():
    """The cone bogie with saturating creep (the loads iterate: every path of the solve runs)."""
    return vehicle_model(case_from_mapping(copy.deepcopy(CONE_BOGIE), "cone_bogie.toml"), forces=SHE)


@pytest.fixture(scope="module")
def rough():
    """ERRI high disturbance, all four channels, 400 m (periodic), no fade: irregular everywhere."""
    return track_input(realize(german_spectrum("high"), 400.0, seed=5), fade_in=0.0)


def _constant(values, length=200.0):
    s = np.arange(0.0, length, 0.5)
    return track_input(TrackIrregularity(s, {c: np.full_like(s, values.get(c, 0.0)) for c in CHANNELS},
                                         "constant", periodic=True), fade_in=0.0)


def _state(model, rng, y=3e-3):
    q = 1e-3 * rng.standard_normal(model.n_dof)
    qd = 1e-2 * rng.standard_normal(model.n_dof)
    for p in model.parts:
        if p.is_wheelset:
            q[model.coordinates.index(f"{p.body.name}.y")] = rng.uniform(-y, y)
    return q, qd


def test_zero_irregularity_is_the_nominal_track(bogie):
    """(b): a track input of zeros gives the nominal equations bit for bit (reference path), and
    the compiled run the nominal run to 1e-12 m."""
    zero = _constant({})
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, qd = _state(bogie, rng)
        d0 = dynamics(bogie, q, qd, 40.0, solve_loads=True)
        d1 = dynamics(bogie, q, qd, 40.0, solve_loads=True, track=zero, x=17.0, rate=0.5)
        np.testing.assert_array_equal(d1.q_ddot, d0.q_ddot)
        np.testing.assert_array_equal(d1.normal_loads, d0.normal_loads)
        np.testing.assert_array_equal(d1.guiding, d0.guiding)
    a = simulate_compiled(bogie, 40.0, t_end=0.3, y0=2e-3, rtol=1e-8, atol=1e-11)
    b = simulate_compiled(bogie, 40.0, t_end=0.3, y0=2e-3, rtol=1e-8, atol=1e-11, track=zero)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.guiding, a.guiding, rtol=0, atol=1e-6)


def test_uniform_offset_changes_nothing_relative():
    """(c): rails moved by a constant (y_t, z_t) under a car moved by as much (frames and carbody;
    the wheelsets' coordinates are relative to the rails): the same relative state gives the same
    accelerations (to rounding, 1e-12 of the largest), loads and guiding forces. (A bogie would
    not do: its secondary hangs from a fixed body that does not move with the rails.)"""
    bogie = vehicle_model(case_from_mapping(copy.deepcopy(CONE_CAR), "cone_car.toml"), forces=SHE)
    y_t, z_t = 7e-3, -4e-3
    shifted = _constant({"alignment": y_t, "level": z_t})
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, qd = _state(bogie, rng)
        q_s = q.copy()
        for p in bogie.parts:
            if not p.is_wheelset:
                q_s[bogie.coordinates.index(f"{p.body.name}.y")] += y_t
                q_s[bogie.coordinates.index(f"{p.body.name}.z")] += z_t
        d0 = dynamics(bogie, q, qd, 40.0, solve_loads=True)
        d1 = dynamics(bogie, q_s, qd, 40.0, solve_loads=True, track=shifted, x=3.0)
        np.testing.assert_allclose(d1.q_ddot, d0.q_ddot, rtol=0, atol=1e-12 * np.abs(d0.q_ddot).max())
        np.testing.assert_allclose(d1.normal_loads, d0.normal_loads, rtol=1e-12)
        np.testing.assert_allclose(d1.guiding, d0.guiding, rtol=0, atol=1e-9 * np.abs(d0.normal_loads).max())


def test_guiding_forces_are_newtons_second_law(bogie, rough):
    """Y_left + Y_right of each wheelset is the rails' total force along the track plane's lateral
    axis R e_y: by Newton, m a_G - F_elements - F_gravity - F_flange projected on it, with a_G
    the centre's acceleration from the chain (S q'' + S' q') and the element forces from the
    vehicle's force-element wrenches on the wheelset, at random states on irregular track, within
    the balance residual of the load solve (D2)."""
    from native_model.vehicle.dynamics import _non_contact_wrenches

    rng = np.random.default_rng(2)
    for _ in range(3):
        q, qd = _state(bogie, rng)
        x = rng.uniform(20.0, 300.0)
        d = dynamics(bogie, q, qd, 40.0, solve_loads=True, track=rough, x=x, rate=0.2)
        sts, links = _track_states(bogie, q, qd, 40.0, track_frames(bogie, rough, x, 40.0, 0.2))
        wrenches = _non_contact_wrenches(bogie, sts)
        sl = bogie.slices()
        j = 0
        for i, p in enumerate(bogie.parts):
            if not p.is_wheelset:
                continue
            tl = links[i]
            a_G = (tl.mechanism.S @ d.q_ddot[sl[p.body.name]] + tl.sdot)[:3]
            F_other = wrenches[i][p.link, 3:]  # gravity and elements on the frame link (the rotor carries none)
            W = p.wheelset.case.wheelset.W
            total = p.body.mass * a_G - F_other
            # the loads are the least-squares solution of (D2): what they leave unexplained is the
            # balance residual, the bound on the mismatch (1 N at these random rates, on nominal
            # track too)
            assert abs(d.guiding[j].sum() - float(total @ tl.R[:, 1])) <= d.balance[j] + 1e-9 * W
            j += 1


def test_compiled_equals_reference_on_irregular_track(bogie, rough):
    """The compiled kernels call the same evaluator and law: at random states on ERRI high
    track, every channel, the accelerations to 1e-12 of the largest, loads and guiding forces to
    1e-12 of the largest load (measured 1e-13 and 1e-15)."""
    cv = compiled(bogie)
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, qd = _state(bogie, rng)
        x = rng.uniform(0.0, 400.0)
        dr = dynamics(bogie, q, qd, 50.0, solve_loads=True, track=rough, x=x, rate=0.3)
        dc = cv.dynamics(q, qd, 50.0, solve_loads=True, track=rough, x=x, rate=0.3)
        np.testing.assert_allclose(dc.q_ddot, dr.q_ddot, rtol=0, atol=1e-12 * np.abs(dr.q_ddot).max())
        scale = np.abs(dr.normal_loads).max()
        np.testing.assert_allclose(dc.normal_loads, dr.normal_loads, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(dc.guiding, dr.guiding, rtol=0, atol=1e-12 * scale)


def test_compiled_run_equals_reference_run(bogie, rough):
    """A short run on irregular track (the leading wheelset on rough track from t = 0) by both
    engines at rtol 1e-8: equal within the integrators' tolerance (1e-9 m; both Dormand-Prince
    5(4), SciPy's step control against the compiled PI control), loads and guiding forces to 1e-5 of the load,
    the frame accelerations to 1e-4 of their range. (Short: the reference costs ~20 ms per
    evaluation.)"""
    kw = dict(y0=1e-3, t_end=0.004, output_period=1e-3, rtol=1e-8, atol=1e-11, track=rough)
    ref = simulate(bogie, 45.0, method="RK45", **kw)
    com = simulate_compiled(bogie, 45.0, **kw)
    np.testing.assert_allclose(com.q, ref.q, rtol=0, atol=1e-9)
    W = bogie.parts[0].wheelset.case.wheelset.W
    np.testing.assert_allclose(com.normal_loads, ref.normal_loads, rtol=0, atol=1e-5 * W)
    for name in ("w1.Y_left", "w1.Y_right", "w2.sum_Y"):
        np.testing.assert_allclose(com.series(name), ref.series(name), rtol=0, atol=1e-5 * W)
    ay = ref.series("b1.w1.ay")
    np.testing.assert_allclose(com.series("b1.w1.ay"), ay, rtol=0, atol=1e-4 * np.ptp(ay))
    assert ref.track == com.track == rough.source


def test_frame_accelerations_against_differences(bogie, rough):
    """b1.w{j}.ay is the frame's point above the wheelset's centre: its rigid-body acceleration
    against central differences of that point's velocity, v = c' + omega x (R a), from the run's
    own rates on a 0.5 ms grid (error ~ dt^2 / 6 |a''| below 2e-3 of the range)."""
    r = simulate_compiled(bogie, 45.0, t_end=0.2, output_period=5e-4, rtol=1e-8, atol=1e-11, track=rough)
    pts = frame_points(bogie)
    assert [p.name for p in pts] == ["b1.w1", "b1.w2"] and "b1.w2.ay" in r.names()
    from native_model.vehicle.response import _carbody_joints, _rx, _ry, _rz

    for p in pts:
        v = []
        for k in range(r.t.size):
            x, y, z, psi, chi, phi = _carbody_joints(bogie, r.q[:, k], "b1")
            _, vy, vz, dpsi, dchi, dphi = _carbody_joints(bogie, r.q_dot[:, k], "b1")
            vx = _carbody_joints(bogie, r.q_dot[:, k], "b1")[0]
            Rz, Rzy = _rz(psi), _rz(psi) @ _ry(chi)
            omega = dpsi * np.eye(3)[2] + dchi * Rz[:, 1] + dphi * Rzy[:, 0]
            v.append(np.array([vx, vy, vz]) + np.cross(omega, Rzy @ _rx(phi) @ p.arm))
        fd = np.gradient(np.array(v)[:, 1], r.t)
        got = r.series(f"{p.name}.ay")
        assert np.ptp(got) > 0.05  # the rough track shakes the frame
        np.testing.assert_allclose(got[2:-2], fd[2:-2], rtol=0, atol=2e-3 * np.ptp(got))


def test_long_alignment_wave_is_followed(bogie):
    """(a): a pure alignment y_t = A sin(2 pi s / lambda) at 20 m/s. The wheelsets follow it: their
    displacement relative to the rails is quasi-static, proportional to the track's curvature
    A (2 pi / lambda)^2, so it falls as lambda^-2: from lambda = 40 m to 160 m by a factor of 16
    within 30 % (measured 13.9 from 50 to 200 m), and at 160 m it is below 3 % of A. The rails'
    lateral forces on the bogie then carry what the secondary's lateral springs pull towards the
    fixed body, which does not follow the track: sum over both wheelsets of sum_Y ~ 2 k_y_s y_b
    (the inertia at 0.125 Hz is 1 % of it), within 15 %."""
    A = 10e-3
    out = {}
    for lam in (40.0, 160.0):
        s = np.arange(0.0, 4 * lam, 0.25)
        track = track_input(TrackIrregularity(s, {"alignment": A * np.sin(2 * np.pi * s / lam)}, f"sine {lam:g} m",
                                              periodic=True), fade_in=lam / 4)
        t_end = 1.5 * lam / 20.0  # the fade-in and a wavelength
        r = simulate_compiled(bogie, 20.0, t_end=t_end, output_period=0.01, rtol=1e-4, atol=1e-7, track=track)
        last = r.t > t_end - 0.75 * lam / 20.0
        out[lam] = np.abs(r.series("w1.y")[last]).max()
    assert out[40.0] / out[160.0] == pytest.approx(16.0, rel=0.3)
    assert out[160.0] < 0.03 * A
    k_y_s = CONE_BOGIE["secondary"]["k_y_s"]
    total = r.series("w1.sum_Y") + r.series("w2.sum_Y")
    spring = 2.0 * k_y_s * r.series("b1.y")  # the rails push the bogie along, against the springs
    peak = np.argmax(np.abs(spring) * last)
    assert total[peak] == pytest.approx(spring[peak], rel=0.15)


def test_a_run_beyond_a_measured_track_is_refused(bogie):
    s = np.arange(0.0, 50.0, 0.5)
    measured = track_input(TrackIrregularity(s, {"level": 1e-3 * np.sin(s)}, "file short.csv"))
    for engine in ("reference", "compiled"):
        with pytest.raises(CaseError, match=r"short.csv: length: the leading wheelset reaches s = 80.0 m"):
            simulate(bogie, 40.0, t_end=2.0, track=measured, engine=engine)


def test_cross_level_is_carried_by_the_guiding_forces():
    """A constant cross level phi_t (faded in over 20 m): on the rolled rails gravity pulls every
    body towards the low rail with m g sin(phi_t) along the track plane, which only the rails can
    hold: in the steady run the guiding forces of the car's four wheelsets sum to M g phi_t (M the
    car's mass; a closed form independent of the contact model), here within 3 % averaged over
    the last 3 s (the carbody's sway, excited by the fade-in, still decays; measured 0.3 %); the
    wheelsets stay centred on their rails (they crab: 7 urad of yaw carries the load as lateral
    creep)."""
    car = vehicle_model(case_from_mapping(copy.deepcopy(CONE_CAR), "cone_car.toml"))
    phi = 2e-3
    s = np.arange(0.0, 400.0, 0.5)
    cant = track_input(TrackIrregularity(s, {"cross_level": np.full_like(s, phi)}, "cant", periodic=True),
                       fade_in=20.0)
    r = simulate_compiled(car, 20.0, t_end=8.0, output_period=0.01, rtol=1e-5, atol=1e-8, track=cant)
    M = sum(p.body.mass for p in car.parts)
    late = r.t >= 5.0
    total = sum(r.series(f"w{j}.sum_Y") for j in (1, 2, 3, 4))
    assert total[late].mean() == pytest.approx(M * 9.81 * phi, rel=0.03)
    assert np.abs(r.series("w1.y")[late]).max() < 1e-4
