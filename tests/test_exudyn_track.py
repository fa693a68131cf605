"""The Exudyn wheelset's contact on displaced rails (``exudyn_models/track_contact.py``, eqs. X1-X3
of ``docs/track_irregularities.md``), checked at the contact function, without a time run:

- perfect rails (every channel 0) give the perfect-track law (the same function; the node angles'
  round trip through the rail frame's rotation rounds them at 1e-16 rad, which the contact
  stiffness, 1e10 N/m at 0.75 m arms, turns into 1e-6 N: 1e-10 of the largest entry), and no rails
  at all the same numbers bit for bit;
- a uniform offset of the rails (y_t, z_t constant) with the wheelset moved by as much, and a
  constant cross level with the wheelset turned with the rails about the track centre line at rail
  level, change nothing relative: the forces are the perfect-track ones (moved or turned), 1e-10 (as above);
- gauge on cones (knife edges): each wheel against its own rail, the rails g/2 further out, equals
  the perfect-track law of a wheelset whose cones meet knife edges at a + g/2 (the same cones:
  a' = a + g/2, r_0' = r_0 - gamma g/2), an independent closed form of the wider gauge, 1e-9;
- the relative rates of (X1) are the time derivatives of the relative coordinates along a moving
  state on moving rails (central differences, 1e-6 of the rates);
- closed forms of the creepages (X2) on cones: a wheelset that follows a wavy alignment exactly
  (y = y_t, psi = y_t', with their rates) has the lateral creepages of the perfect track and the
  longitudinal ones -+ a y_t'' of its yaw rate in both definitions; one that rides up a rising
  level (z_dot = V z_t') has xi_y = s sin(delta) z_t' in the material one (the native model's)
  and none in the rail-geometry twin; a widening gauge leaves the lateral creepage of a wheelset
  running straight in both (the rail's lateral rate and its own yaw cancel);
- bad input: an unknown ``creep_velocity``, symbolic user functions with a track, a track that is
  not a TrackInput, a run that leaves a measured file: a ModelError or CaseError naming it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_yaw_damper import cone_case

import exudyn_models.vehicle as ev
from exudyn_models.track_contact import (RailPose, _rx, _tait_bryan_xyz, relative_state, track_contact_sides,
                                         track_generalized_forces)
from exudyn_models.wheelset import (_REF_ANGLES, contact_sides, generalized_contact_forces, rotation_xyz)
from railcore.errors import CaseError, ModelError

V = 40.0


@dataclasses.dataclass
class Wheel:
    """One wheelset's contact law with its case bound (what the user function calls)."""

    case: object
    contact: object
    forces: object
    table: object
    z_ref: float
    rolling_radius: float

    def _sides_of(self, q, q_t, creep_state=None):
        return contact_sides(self.case, self.contact, V, q, q_t, None, self.forces, self.table, self.z_ref,
                             creep_state)

    def sides(self, q, q_t):
        return self._sides_of(q, q_t)[0]

    @property
    def Omega(self) -> float:
        return V / self.rolling_radius


@pytest.fixture(scope="module")
def cone_wheelset():
    w = ev.build_vehicle(cone_case("manchester_bogie", damper=None), V).wheelsets[0]
    s = w.setup
    return Wheel(w.case, w.contact, s.forces, None, s.z_ref, s.rolling_radius)


@pytest.fixture(scope="module")
def table_wheelset():
    """The suspended wheelset's cones as a 2-D contact table (the tabulated law's code path; a real
    profile's table would cost a minute to build in a fresh test cache)."""
    from railcore.case_file import load_case
    from railcore.contact_model import ContactForceModel
    from railcore.geometry.profile_contact import contact_table
    from railcore.profiles import TrackLayout, conical_wheel, knife_edge_rail
    from exudyn_models.profile_contact import TableContact
    from exudyn_models.wheelset import ContactSettings

    case = load_case("suspended_wheelset_exact")
    w = case.wheelset
    layout = TrackLayout(r0=w.r_0, wheel_origin=w.a, rail_origin=w.a, rail_height=0.0, rail_inclination=0.0)
    tab = TableContact(contact_table(conical_wheel(w.gamma), knife_edge_rail(), layout, np.linspace(-0.01, 0.01, 201)))
    return Wheel(case, ContactSettings(), ContactForceModel(), tab, tab.z_centred, tab.rolling_radius)


def _state(w, table: bool = False):
    """A wheelset state off centre (1 mm), yawed, moving, with both wheels 6 um deep in their rails
    (:func:`exudyn_models.wheelset.manifold_pose`)."""
    from exudyn_models.wheelset import manifold_pose

    z, phi = manifold_pose(w.case, w.contact, 1e-3, (6e-6, 6e-6), x0=2e-3, z_guess=w.z_ref, model=w)
    q = np.array([2e-3, 1e-3, z - w.z_ref, phi, 2e-3, 0.3])
    qt = np.array([0.01, 0.02, 1e-4, 1e-3, 2e-3, V / w.rolling_radius])
    return q, qt


def _perfect(w, q, qt):
    return generalized_contact_forces(w.case, w.contact, V, q, qt, None, w.forces, w.table, w.z_ref)


def _rail_contact(w, q, qt, rails, creep_velocity="material"):
    return track_generalized_forces(w._sides_of, q, qt, w.z_ref, rails, w.forces.flange, creep_velocity)


def test_perfect_rails_give_the_perfect_track_law(cone_wheelset, table_wheelset):
    for w, table in ((cone_wheelset, False), (table_wheelset, True)):
        q, qt = _state(w, table)
        Q0 = _perfect(w, q, qt)
        for cv in ("material", "rail_geometry"):
            Q1 = _rail_contact(w, q, qt, RailPose(V=V), cv)[0]
            np.testing.assert_allclose(Q1, Q0, rtol=0.0, atol=1e-10 * np.max(np.abs(Q0)))
        assert np.array_equal(_rail_contact(w, q, qt, None)[0], Q0)
        assert np.max(np.abs(Q0)) > 1e5  # loaded wheels


def test_uniform_offset_and_constant_cross_level_change_nothing_relative(cone_wheelset, table_wheelset):
    for w, table in ((cone_wheelset, False), (table_wheelset, True)):
        q, qt = _state(w, table)
        Q0 = _perfect(w, q, qt)
        scale = np.max(np.abs(Q0))
        q2 = q.copy()
        q2[1] += 3e-3
        q2[2] += 2e-3
        Q2, Y2, *_ = _rail_contact(w, q2, qt, RailPose(y=3e-3, z=2e-3, V=V))
        np.testing.assert_allclose(Q2, Q0, rtol=0.0, atol=1e-10 * scale)
        # turned with the rails by phi_t about the centre line at rail level
        phi = 2e-3
        R = _rx(phi)
        G = R @ np.array([q[0], q[1], w.z_ref + q[2]])
        angles = _tait_bryan_xyz(R @ rotation_xyz(_REF_ANGLES + q[3:6]))
        angles[2] = _REF_ANGLES[2] + q[5]
        q3 = np.concatenate([[G[0], G[1], G[2] - w.z_ref], angles - _REF_ANGLES])
        qt3 = qt.copy()
        qt3[0:3] = R @ qt[0:3]
        Q3, Y3, *_ = _rail_contact(w, q3, qt3, RailPose(phi=phi, V=V))
        np.testing.assert_allclose(R.T @ Q3[0:3], Q0[0:3], rtol=0.0, atol=1e-10 * scale)
        # the guiding forces are in the track plane: the same as on perfect track
        Y0 = _rail_contact(w, q, qt, None)[1]
        np.testing.assert_allclose(Y3, Y0, rtol=0.0, atol=1e-10 * scale)
        np.testing.assert_allclose(Y2, Y0, rtol=0.0, atol=1e-10 * scale)
        assert abs(Q3[1] - Q0[1]) > 1e-4 * scale  # the turned forces do differ in vehicle axes


def test_gauge_on_cones_is_the_closed_form_of_the_wider_knife_edges(cone_wheelset):
    w = cone_wheelset
    g = 4e-3
    q, qt = _state(w, False)
    _, _, (left, right), _ = _rail_contact(w, q, qt, RailPose(g=g, V=V))
    ws = w.case.wheelset
    wider = dataclasses.replace(w.case, wheelset=dataclasses.replace(ws, a=ws.a + 0.5 * g,
                                                                      r_0=ws.r_0 - ws.profile.gamma * 0.5 * g))
    (l2, r2), _ = contact_sides(wider, w.contact, V, q, qt, None, w.forces, None, w.z_ref)
    for a, b in ((left, l2), (right, r2)):
        scale = np.max(np.abs(b.force))
        np.testing.assert_allclose(a.force, b.force, rtol=0.0, atol=1e-9 * scale)
        np.testing.assert_allclose(a.moment, b.moment, rtol=0.0, atol=1e-9 * scale)
        np.testing.assert_allclose(a.point, b.point, rtol=0.0, atol=1e-12)
    # the wider gauge does change the contact (the wheels' radii and the normal loads)
    (l0, r0), _ = contact_sides(w.case, w.contact, V, q, qt, None, w.forces, None, w.z_ref)
    assert abs(left.normal_force - l0.normal_force) > 1e-3 * l0.normal_force


def test_relative_rates_are_the_derivatives_of_the_relative_coordinates(cone_wheelset):
    # a moving state q(t) on rails moving as V d/ds of smooth channels: (X1)'s q_t_rel against
    # central differences of q_rel(t) (the spin angle is carried along, its rate is the node's)
    z_ref = cone_wheelset.z_ref
    k = 2 * math.pi / 15.0

    def rails(t):
        u = V * t
        return RailPose(y=1e-3 * math.sin(k * u), dy=1e-3 * k * math.cos(k * u), ddy=-1e-3 * k * k * math.sin(k * u),
                        z=5e-4 * math.cos(k * u), dz=-5e-4 * k * math.sin(k * u),
                        phi=2e-3 * math.sin(0.7 * k * u), dphi=2e-3 * 0.7 * k * math.cos(0.7 * k * u), V=V)

    a = np.array([2e-3, 1e-3, -6e-6, 1e-3, 2e-3, 0.0])
    b = np.array([0.01, 0.05, 1e-4, 1e-2, 3e-2, V / 0.45])
    t0, h = 0.13, 1e-6
    q_rel, qt_rel, _, _ = relative_state(a + b * t0, b, z_ref, rails(t0))
    qp = relative_state(a + b * (t0 + h), b, z_ref, rails(t0 + h))[0]
    qm = relative_state(a + b * (t0 - h), b, z_ref, rails(t0 - h))[0]
    fd = (qp - qm) / (2 * h)
    np.testing.assert_allclose(qt_rel[:5], fd[:5], rtol=0.0, atol=1e-6 * np.max(np.abs(qt_rel[:5])))


def _following(w, rails, z_rate=0.0):
    """A wheelset on cones centred on its rails, yawed with them, rolling with them (rates V d/ds)."""
    q = np.array([0.0, rails.y, -6e-6 + rails.z, 0.0, -rails.dy, 0.0])
    qt = np.array([0.0, V * rails.dy, z_rate, 0.0, -V * rails.ddy, V / w.rolling_radius])
    return q, qt


def test_creepages_of_a_wheelset_following_its_rails_closed_forms(cone_wheelset):
    w = cone_wheelset
    a, gamma = w.case.wheelset.a, w.case.wheelset.profile.gamma
    delta = math.atan(gamma)
    q0 = np.array([0.0, 0.0, -6e-6, 0.0, 0.0, 0.0])
    qt0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, V / w.rolling_radius])
    (l0, r0), _, _ = track_contact_sides(w._sides_of, q0, qt0, w.z_ref, None)
    # a wavy alignment: y_t = 2 mm, y_t' = 3e-3, y_t'' = 4e-3 1/m
    rails = RailPose(y=2e-3, dy=3e-3, ddy=4e-3, V=V)
    q, qt = _following(w, rails)
    for cv in ("material", "rail_geometry"):
        (left, right), _, _ = track_contact_sides(w._sides_of, q, qt, w.z_ref, rails, cv)
        for side, ref, s in ((left, l0, 1), (right, r0, -1)):
            # to first order; the track yaw (3e-3) times the sunken wheel's centred longitudinal
            # creepage (penetration / r_0 ~ 1.3e-5) is left: 4e-8
            assert side.xi_y == pytest.approx(ref.xi_y, abs=1e-7), cv
            # the yaw rate psi_dot = V y_t'' moves the contact at -+ a psi_dot (+ the centred value);
            # the rolling speed along the yawed rail, V sqrt(1 + psi_t^2), adds -psi_t^2 / 2
            assert side.xi_x - ref.xi_x == pytest.approx(-s * a * rails.ddy, abs=rails.dy ** 2), cv
    # riding up a rising level: z_t' = 2e-3 at z_dot = V z_t'
    rails = RailPose(z=1e-3, dz=2e-3, V=V)
    q, qt = _following(w, rails, z_rate=V * rails.dz)
    (lm, rm), _, _ = track_contact_sides(w._sides_of, q, qt, w.z_ref, rails, "material")
    (lg, rg), _, _ = track_contact_sides(w._sides_of, q, qt, w.z_ref, rails, "rail_geometry")
    for m, g, ref, s in ((lm, lg, l0, 1), (rm, rg, r0, -1)):
        assert m.xi_y - ref.xi_y == pytest.approx(s * math.sin(delta) * rails.dz, rel=1e-6)
        assert g.xi_y == pytest.approx(ref.xi_y, abs=1e-12)
        # the gap rate is the geometric one in both: no normal damping from the rising rail
        assert m.normal_force == pytest.approx(ref.normal_force, rel=1e-9)


def test_a_widening_gauge_leaves_the_lateral_creepage_of_a_straight_running_wheelset(cone_wheelset):
    """A wheelset running straight (centred, unyawed, at rest in the vehicle axes) past rails that
    widen at g' = 2e-3 (g = 1 mm): each rail's lateral rate s V g'/2 comes with its own yaw s g'/2,
    so the lateral creepage y_r'/V - (psi - psi_rail) = 0/V - 0 is unchanged (T15): rail_geometry's
    creepages are the material ones, which see no lateral motion of the wheel. A gauge rate taken
    as lateral slip (without the rail's yaw) would read -+ g'/2 cos(delta) = 1e-3."""
    w = cone_wheelset
    g = 1e-3  # the cones meet the wider rails gamma g / 2 lower: the wheelset sits 6 um deeper
    q = np.array([0.0, 0.0, -6e-6 - 0.5 * g * w.case.wheelset.profile.gamma, 0.0, 0.0, 0.0])
    qt = np.array([0.0, 0.0, 0.0, 0.0, 0.0, V / w.rolling_radius])
    rails = RailPose(g=g, dg=2e-3, V=V)
    (lm, rm), _, _ = track_contact_sides(w._sides_of, q, qt, w.z_ref, rails, "material")
    (lg, rg), _, _ = track_contact_sides(w._sides_of, q, qt, w.z_ref, rails, "rail_geometry")
    for m, r in ((lm, lg), (rm, rg)):
        assert m.normal_force > 1e4  # loaded: the creepages are evaluated
        for name in ("xi_x", "xi_y", "phi_sp"):
            assert getattr(r, name) == pytest.approx(getattr(m, name), abs=1e-15), name
    # the gap rates do see the rails moving out: the normal forces differ from a still gauge's
    (ls, _), _, _ = track_contact_sides(w._sides_of, q, qt, w.z_ref, RailPose(g=g, V=V), "material")
    assert abs(lm.normal_force - ls.normal_force) > 1.0


def test_bad_input_is_named():
    case = cone_case("manchester_bogie", damper=None)
    from railcore.track_irregularity import TrackIrregularity
    from railcore.track_input import track_input

    s = np.arange(0.0, 100.0, 0.5)
    measured = TrackIrregularity(s=s, values={"alignment": 1e-3 * np.sin(s / 5)}, source="measured.csv",
                                 periodic=False)
    track = track_input(measured, fade_in=5.0)
    with pytest.raises(ModelError, match="creep_velocity must be one of"):
        ev.build_vehicle(case, V, track=track, creep_velocity="relative")
    with pytest.raises(ModelError, match="Python contact user function"):
        ev.build_vehicle(case, V, track=track, user_functions="symbolic")
    with pytest.raises(ModelError, match="TrackInput"):
        ev.simulate(case, V, 0.0, 0.1, track=measured)
    with pytest.raises(CaseError, match="measured.csv"):
        ev.simulate(case, V, 0.0, 3.0, track=track)  # 120 m of a 99.5 m file
