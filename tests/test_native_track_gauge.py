"""The exact twin of the gauge simplification in the native model (``docs/track_irregularities.md``,
"Gauge: the exact twin", eqs. T16-T18): ``gauge_pose="per_side"`` on S1002/UIC60
(``manchester_bogie``).

Independent references:

- the pose against the exact 3-D per-side contact (each wheel's least gap against its own rail,
  ``railcore.geometry.yawed_contact`` through ``exudyn_models.pose_contact``, no table), 1e-8 m
  (the benchmark measures 7 nm: the table's interpolation), and against the Exudyn model's own
  per-side table law (its gaps T1 solved by Newton), 1e-12 m;
- the rheonomic constraint's rates: the chain's joint rates and its convective accelerations
  against central differences of the joints along a moving state on rails that move in all four
  channels (the truncation of the 1e-5 s step is ~1e-10 of the rates);
- the balance residual of (D2), the part of the joint-space residual the normal loads cannot
  explain: it measures the consistency of the coupling, its rheonomic terms and the contacts.
  With the simplification a gauge change leaves 12-120 N at random states of ERRI high gauge,
  with the exact twin the nominal track's level (1.2-3.3 N at the same states on nominal track);
- the compiled kernels against the reference path at random states on ERRI high track (every
  channel, saturating creep), with this twin, the creepage twin (T15) and both: accelerations to
  1e-12 of the largest, loads and guiding forces to 1e-12 of the largest load (seen 5e-14 and
  4e-15).

The S1002/UIC60 table costs about a minute in a fresh test cache (shared with the suite's other
``manchester_*`` tests); the tests themselves take about 2 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from native_model.vehicle.dynamics import dynamics
from native_model.vehicle.gauge_kinematics import WidenedGaugeKinematics
from native_model.vehicle.model import vehicle_model
from native_model.vehicle.wheelset_linkage import linkage_on_track, rail_frame
from railcore.case_file import load_case
from railcore.contact_model import ContactForceModel
from railcore.errors import ModelError

V = 40.0


@pytest.fixture(scope="module")
def bogie():
    return vehicle_model(load_case("manchester_bogie"), forces=ContactForceModel())


def _wheelset(model):
    return next(p for p in model.parts if p.is_wheelset)


def test_pose_is_the_exact_per_side_contact(bogie):
    import exudyn_models.vehicle as ev
    from exudyn_models.pose_contact import PoseProfileContact
    from validation.gauge_references import exact_gaps, table_gaps, zero_gap_pose

    kin = _wheelset(bogie).wheelset.kinematics
    w = ev.build_vehicle(load_case("manchester_bogie"), V).wheelsets[0]
    contact = PoseProfileContact(w.case)
    for y, g in ((1e-3, 2e-3), (-2e-3, 1e-3), (3e-3, -1e-3)):
        z, phi = WidenedGaugeKinematics(kin, g).pose(y)[:2]
        za, pa = zero_gap_pose(table_gaps(w, y, g, V), z, phi, tol=1e-14)
        zb, pb = zero_gap_pose(exact_gaps(contact, y, g), z, phi, tol=1e-14)
        assert abs(z - za) < 1e-12 and abs(phi - pa) < 1e-12 / 0.75, (y, g)
        assert abs(z - zb) < 1e-8 and abs(phi - pb) < 1e-8 / 0.75, (y, g)
        # the simplification's pose, the pair's at y, is tens of micrometres off
        assert abs(kin._at(y, "z") - zb) > 1e-5 or abs(kin._at(y, "phi") - pb) > 1e-5


def _random_state(m, rng):
    """(q, q') of ``m`` at random: 1 mm and 1e-2 m/s scales, each wheelset's y over +-3 mm (across
    the S1002 table's jumps at +-0.209 mm)."""
    q, qd = 1e-3 * rng.standard_normal(m.n_dof), 1e-2 * rng.standard_normal(m.n_dof)
    for part in m.parts:
        if part.is_wheelset:
            q[m.coordinates.index(f"{part.body.name}.y")] = rng.uniform(-3e-3, 3e-3)
    return q, qd


def _pose(u):
    """A rail pose (rail_pose layout) along u = s - s_ref: every channel a quadratic in u."""
    c = np.array([[1e-3, 2e-3, 3e-4], [-5e-4, 1e-3, -2e-4], [1e-3, -2e-4, 5e-5], [1.5e-3, 4e-4, -2e-4]])
    return np.column_stack([c[:, 0] + c[:, 1] * u + 0.5 * c[:, 2] * u * u, c[:, 1] + c[:, 2] * u, c[:, 2]])


def test_rates_and_accelerations_are_the_derivatives_of_the_joints(bogie):
    """Along q(t) = q0 + q' t (q'' = 0) on rails moving in all four channels: the chain's joint
    rates and its joint accelerations at q'' = 0 (T11 with T18) against central differences."""
    p = _wheelset(bogie)
    q0, qd = np.array([1e-3, 1.5e-3, 2e-3]), np.array([0.01, 0.05, 0.02])

    def link(t):
        return linkage_on_track(p.wheelset, p.free, (q0 + qd * t)[list(p.free)], qd[list(p.free)], V,
                                rail_frame(_pose(V * t), V), gauge_pose="per_side")

    h = 1e-5
    tl, tp, tm = link(0.0), link(h), link(-h)
    rates = tl.mechanism.theta_dot
    fd = (tp.mechanism.theta - tm.mechanism.theta) / (2 * h)
    np.testing.assert_allclose(fd[:5], rates[:5], rtol=0, atol=1e-8 * np.max(np.abs(rates[:5])))
    acc = (tp.mechanism.theta_dot - tm.mechanism.theta_dot) / (2 * h)
    np.testing.assert_allclose(acc[:5], tl.sdot[:5], rtol=0, atol=1e-6 * np.max(np.abs(tl.sdot[:5])))
    # the gauge's own column matters: the pair's pose has other rates
    pair = linkage_on_track(p.wheelset, p.free, q0[list(p.free)], qd[list(p.free)], V, rail_frame(_pose(0.0), V))
    assert np.max(np.abs(pair.mechanism.theta_dot[:5] - rates[:5])) > 1e-4 * np.max(np.abs(rates[:5]))


def test_balance_residual_falls_to_the_nominal_tracks(bogie):
    from railcore.track_input import track_input
    from railcore.track_irregularity import TrackIrregularity, german_spectrum, realize

    rough = realize(german_spectrum("high"), 400.0, seed=5)
    track = track_input(TrackIrregularity(rough.s, {"gauge": rough.values["gauge"]}, "ERRI high gauge",
                                          periodic=True), fade_in=0.0)
    rng = np.random.default_rng(1)
    m = bogie
    for _ in range(3):
        q, qd = _random_state(m, rng)
        x = rng.uniform(0.0, 300.0)
        pair = dynamics(m, q, qd, V, solve_loads=True, track=track, x=x).balance
        exact = dynamics(m, q, qd, V, solve_loads=True, track=track, x=x, gauge_pose="per_side").balance
        nominal = dynamics(m, q, qd, V, solve_loads=True).balance
        assert np.max(exact) < 2.0 * np.max(nominal) + 1.0, (exact, nominal)
        assert np.max(pair) > 4.0 * np.max(exact), (pair, exact)


def test_zero_gauge_is_the_pair_and_bad_input_is_named(bogie):
    p = _wheelset(bogie)
    pose = _pose(0.0)
    pose[3] = 0.0
    q, qd = np.array([1e-3, 1.5e-3, 2e-3]), np.array([0.01, 0.05, 0.02])
    a = linkage_on_track(p.wheelset, p.free, q, qd, V, rail_frame(pose, V))
    b = linkage_on_track(p.wheelset, p.free, q, qd, V, rail_frame(pose, V), gauge_pose="per_side")
    np.testing.assert_array_equal(a.sdot, b.sdot)
    np.testing.assert_array_equal(a.mechanism.theta_dot, b.mechanism.theta_dot)
    with pytest.raises(ModelError, match="gauge_pose must be one of"):
        linkage_on_track(p.wheelset, p.free, q, qd, V, rail_frame(pose, V), gauge_pose="exact")


@pytest.mark.parametrize("gauge_pose, creep_velocity",
                         [("per_side", "material"), ("pair", "rail_geometry"), ("per_side", "rail_geometry")])
def test_compiled_equals_reference(gauge_pose, creep_velocity):
    """The compiled kernels against the reference path with each twin on irregular track, the
    gauge pose's (T16-T18) and the creepages' (T15, railcore.rail_velocity compiled in), alone and
    together; and each does differ from the defaults there, so the check can fail."""
    from native_model.vehicle.compiled_dynamics import kernel_track
    from native_model.vehicle.compiled_simulation import compiled
    from railcore.rail_velocity import creep_velocity_code
    from railcore.track_input import track_input
    from railcore.track_irregularity import german_spectrum, realize

    m = vehicle_model(load_case("manchester_bogie"), forces=ContactForceModel("shen_hedrick_elkins", 0.3))
    rough = track_input(realize(german_spectrum("high"), 400.0, seed=5), fade_in=0.0)
    cv, packed = compiled(m), kernel_track(m, rough, gauge_pose, creep_velocity)
    assert kernel_track(m, rough, "pair") is rough and rough.grid.size == 7
    assert packed.grid[7] == (1.0 if gauge_pose == "per_side" else 0.0)
    assert packed.grid[8] == creep_velocity_code(creep_velocity)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, qd = _random_state(m, rng)
        x = rng.uniform(0.0, 400.0)
        kw = dict(solve_loads=True, track=rough, x=x, rate=0.3)
        dr = dynamics(m, q, qd, 50.0, gauge_pose=gauge_pose, creep_velocity=creep_velocity, **kw)
        dc = cv.dynamics(q, qd, 50.0, solve_loads=True, track=packed, x=x, rate=0.3)
        np.testing.assert_allclose(dc.q_ddot, dr.q_ddot, rtol=0, atol=1e-12 * np.abs(dr.q_ddot).max())
        scale = np.abs(dr.normal_loads).max()
        np.testing.assert_allclose(dc.normal_loads, dr.normal_loads, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(dc.guiding, dr.guiding, rtol=0, atol=1e-12 * scale)
        default = dynamics(m, q, qd, 50.0, **kw).q_ddot
        assert np.abs(default - dr.q_ddot).max() > 1e-5 * np.abs(dr.q_ddot).max()  # the twin does differ


def test_cones_keep_the_simplification():
    from test_yaw_damper import cone_case

    from native_model.vehicle.compiled_dynamics import kernel_track
    from railcore.track_input import track_input
    from railcore.track_irregularity import german_spectrum, realize

    m = vehicle_model(cone_case("manchester_bogie", damper=None), forces=ContactForceModel())
    rough = track_input(realize(german_spectrum("high"), 400.0, seed=5), fade_in=0.0)
    with pytest.raises(ModelError, match="tabulated contact kinematics"):
        kernel_track(m, rough, "per_side")
    with pytest.raises(ModelError, match="tabulated contact kinematics"):
        dynamics(m, np.zeros(m.n_dof), np.zeros(m.n_dof), V, track=rough, x=10.0, gauge_pose="per_side")
