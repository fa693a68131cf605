"""The creepage twin on irregular track (``docs/track_irregularities.md``, "The creepage twin", eq.
T15): the one law of the rails' velocity (:mod:`railcore.rail_velocity`) and the native model's
``creep_velocity`` against closed forms.

Independent references: the rigid-body formula of (T15) written with rotation matrices and cross
products; a cone wheelset riding up a level slope or rolling with the rails' roll rate, where the
material law's lateral creepage is the rails' vertical velocity under the wheel projected on the
contact's lateral tangent, V z_t' t_y,z (level) and (P_y - y_t) V phi_t' t_y,z (cross level), and
the rail_geometry law's is the perfect track's (the wheelset moves exactly with the rails).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from vehicle_cases import CONE_BOGIE

from native_model.vehicle.model import vehicle_model
from native_model.vehicle.wheelset_linkage import linkage_on_track, rail_frame
from native_model.wheelset.equations_of_motion import contact_wrenches
from native_model.wheelset.mechanism import ROTOR_LINK
from railcore.case_file import case_from_mapping
from railcore.contact_model import ContactForceModel
from railcore.errors import ModelError
from railcore.rail_velocity import MATERIAL, RAIL_GEOMETRY, creep_velocity_code, rail_velocity

V = 40.0


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_the_law_is_the_rigid_motion_of_the_rails():
    rng = np.random.default_rng(3)
    for _ in range(5):
        pose = 1e-3 * rng.standard_normal((4, 3))
        pose[0, 1] = 0.2 * rng.standard_normal()  # a large track yaw: the trigonometry is exercised
        r = rng.standard_normal(3)
        out = np.empty(6)
        rail_velocity(RAIL_GEOMETRY, pose, V, r, out)
        R = _rz(pose[0, 1]) @ _rx(pose[2, 0])
        omega = V * pose[2, 1] * (_rz(pose[0, 1]) @ np.array([1.0, 0.0, 0.0]))
        w = V * np.array([0.0, pose[0, 1], pose[1, 1]]) + np.cross(omega, r) - V * R[:, 0]
        np.testing.assert_allclose(out[:3], w, rtol=0, atol=1e-14 * V)
        np.testing.assert_allclose(out[3:], omega, rtol=0, atol=1e-15 * V)
        rail_velocity(MATERIAL, pose, V, r, out)
        np.testing.assert_array_equal(out, [-V, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert creep_velocity_code("rail_geometry") == RAIL_GEOMETRY
    with pytest.raises(ModelError, match="creep_velocity must be one of"):
        creep_velocity_code("relative")


@pytest.fixture(scope="module")
def wheelset():
    model = vehicle_model(case_from_mapping(copy.deepcopy(CONE_BOGIE), "cone_bogie.toml"), forces=ContactForceModel())
    return next(p for p in model.parts if p.is_wheelset)


def _lateral_creepages(part, pose, mode, q=(0.0, 0.0, 0.0)):
    """xi_y of both contacts from the creep forces of the linear law (F_y = -f11 xi_y - f12 phi_sp,
    phi_sp returned too), the wheelset at rest relative to its rails at ``q`` = (x, y_r, psi)."""
    wm = part.wheelset
    tl = linkage_on_track(wm, part.free, np.asarray(q)[list(part.free)], np.zeros(len(part.free)), V,
                          rail_frame(pose, V), mode)
    F = np.zeros((2, 3))
    contact_wrenches(wm, tl.creep, V, out=np.zeros((6, 6)), contacts=tl.contacts, lateral=tl.lateral, forces_out=F)
    omega = tl.creep.twists[ROTOR_LINK, :3]  # the rotor's (relative) angular velocity: the spin creepage
    out = []
    for k, (c, coeff) in enumerate(zip(tl.contacts, wm.side_creep)):
        phi_sp = float(omega @ c.spin_normal) / V
        out.append((-(F[k] @ c.t_y) - coeff.f12 * phi_sp) / coeff.f11)
    return np.array(out), tl


def test_riding_up_a_level_slope(wheelset):
    """The closed forms of a cone wheelset following a rising rail (z_t' = 2e-3, centred, at rest
    relative to the rails): material xi_y = xi_y,0 + z_t' t_y,z (s sin(delta) z_t', + on both
    sides' outward tangents), rail_geometry xi_y = xi_y,0."""
    flat = np.zeros((4, 3))
    xi0, _ = _lateral_creepages(wheelset, flat, MATERIAL, (0.0, 1e-3, 0.0))
    slope = np.zeros((4, 3))
    slope[1] = [1e-3, 2e-3, 0.0]
    xm, tl = _lateral_creepages(wheelset, slope, MATERIAL, (0.0, 1e-3, 0.0))
    xg, _ = _lateral_creepages(wheelset, slope, RAIL_GEOMETRY, (0.0, 1e-3, 0.0))
    t_yz = np.array([c.t_y[2] for c in tl.contacts])
    assert abs(t_yz[0]) > 0.09 and t_yz[0] * t_yz[1] < 0  # the cones' contact angle, opposite sides
    np.testing.assert_allclose(xm - xi0, 2e-3 * t_yz, rtol=1e-9, atol=0)
    np.testing.assert_allclose(xg, xi0, rtol=0, atol=1e-13)


def test_rolling_with_the_rails_roll_rate(wheelset):
    """A roll rate of the rails (phi_t' = 1e-3 rad/m at phi_t = 0) carries the wheelset about the
    rails' centre: material xi_y = xi_y,0 + (P_y - y_t) phi_t' t_y,z (the same sign on both
    wheels: a net lateral force), rail_geometry xi_y = xi_y,0 and the spin unchanged."""
    flat = np.zeros((4, 3))
    xi0, tl0 = _lateral_creepages(wheelset, flat, MATERIAL)
    roll = np.zeros((4, 3))
    roll[2] = [0.0, 1e-3, 0.0]
    xm, tl = _lateral_creepages(wheelset, roll, MATERIAL)
    xg, tg = _lateral_creepages(wheelset, roll, RAIL_GEOMETRY)
    expected = np.array([c.point[1] * 1e-3 * c.t_y[2] for c in tl.contacts])
    assert expected[0] * expected[1] > 0 and abs(expected[0]) > 5e-5
    np.testing.assert_allclose(xm - xi0, expected, rtol=1e-6, atol=0)
    np.testing.assert_allclose(xg, xi0, rtol=0, atol=1e-13)
    spin, spin0 = tg.creep.twists[ROTOR_LINK, :3], tl0.mechanism.twists[ROTOR_LINK, :3]
    np.testing.assert_allclose(spin, spin0, rtol=0, atol=1e-12)

