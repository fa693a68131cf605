"""A vehicle's wheelset: the suspended wheelset's linkage chain as a sub-assembly
(``docs/vehicle_model.md``, section "The forest").

Each wheelset of a vehicle is the chain of :mod:`native_model.wheelset.mechanism` with its own
contact kinematics (textbook or exact cone, or the tabulated real-profile linkage), built by
:func:`native_model.wheelset.equations_of_motion.wheelset_model` from the wheelset's own
:class:`~railcore.parameters.Wheelset` and creep coefficients (left and right,
``Vehicle.creep[j]``). Of that model the vehicle keeps the chain, the kinematics and the rails'
wrenches (:func:`~native_model.wheelset.equations_of_motion.contact_wrenches`); the suspended
wheelset's own loads (axle load, primary springs to the moving frame) are replaced by gravity
and the vehicle's force elements on the frame link (the axleboxes).

The chain sits in the wheelset's own frame, the vehicle frame shifted to x = x_j: the force
elements see only displacements from the reference pose, which the shift does not change.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from native_model.wheelset.equations_of_motion import MechanismState, WheelsetModel, mechanism_state, wheelset_model
from native_model.wheelset.mechanism import COORDINATES
from railcore.errors import ModelError
from railcore.parameters import PrimarySuspension, SpeedRange, SuspendedWheelsetCase
from railcore.rail_velocity import MATERIAL, rail_velocity
from railcore.vehicle import Vehicle

#: The wheelset's pose on a gauge change: the pair's at y_r (the simplification, T13, default) or
#: both wheels' gaps at their own rails (the exact twin, T16-T18; tabulated kinematics only).
GAUGE_POSES = ("pair", "per_side")


def wheelset_submodel(vehicle: Vehicle, j: int, kinematics: str, forces, speed: SpeedRange | None,
                      name: str) -> WheelsetModel:
    """The linkage sub-assembly of wheelset ``w<j>`` (1 = front).

    It is the suspended wheelset this wheelset would be on its own left axlebox's primary
    suspension from a fixed frame; the vehicle uses its chain, kinematics, centred height z_ref,
    rolling radius and contact wrenches only. The creep coefficients are the vehicle's, per
    contact.
    """
    model = wheelset_model(wheelset_subcase(vehicle, j, kinematics, speed, name), forces)
    return replace(model, side_creep=side_creep(vehicle, j))


def wheelset_subcase(vehicle: Vehicle, j: int, kinematics: str, speed: SpeedRange | None,
                     name: str) -> SuspendedWheelsetCase:
    """The suspended-wheelset case of :func:`wheelset_submodel`: wheelset ``w<j>`` on its left
    axlebox's primary suspension, with its left contact's creep (the vehicle's per contact:
    :func:`side_creep`)."""
    p = vehicle.primary_of(j, "left")
    primary = PrimarySuspension(k_x_p=p.k_x_p, k_y_p=p.k_y_p, c_x_p=p.c_x_p, c_y_p=p.c_y_p, d_p=abs(p.y),
                                k_z_p=p.k_z_p, c_z_p=p.c_z_p)
    return SuspendedWheelsetCase(name=f"{name}.w{j}", wheelset=vehicle.wheelset(j), creep=vehicle.creep[j - 1].left,
                                 primary=primary, speed=speed or SpeedRange(1.0, 2.0), kinematics=kinematics)


def side_creep(vehicle: Vehicle, j: int) -> tuple:
    """Wheelset ``w<j>``'s creep coefficients (left, right contact)."""
    creep = vehicle.creep[j - 1]
    return creep.left.coefficients, creep.right.coefficients


def free_coordinates(coordinates) -> tuple[int, ...]:
    """Index into the linkage's (x, y, psi) of each of the wheelset body's coordinates."""
    return tuple(COORDINATES.index(c) for c in coordinates)


def linkage_state(model: WheelsetModel, free: tuple[int, ...], q, q_dot, V: float) -> tuple[MechanismState, np.ndarray]:
    """The linkage at the wheelset body's coordinates (locked ones at zero), and its S restricted
    to the free columns (6 x n_free, eq. V3).

    Parameters
    ----------
    q, q_dot : array_like (n_free,)
        m, rad and m/s, rad/s, in the body's coordinate order.
    V : float
        Speed, m/s (the prescribed spin V / r_c).
    """
    q, q_dot = np.asarray(q), np.asarray(q_dot)
    dtype = np.result_type(q, q_dot, float)
    q3, qd3 = np.zeros(3, dtype=dtype), np.zeros(3, dtype=dtype)
    q3[list(free)] = q
    qd3[list(free)] = q_dot
    st = mechanism_state(model, q3, qd3, V)
    return st, st.S[:, list(free)]


__all__ = ["free_coordinates", "linkage_state", "side_creep", "wheelset_subcase", "wheelset_submodel"]


# --------------------------------------------------------------------------------------------------
# the linkage on its displaced rails (docs/track_irregularities.md, "The contact on the displaced
# rails", eqs. T8-T12)
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RailFrame:
    """The rails under one wheelset at one instant (T8).

    Attributes
    ----------
    O, O_dot, O_ddot : ndarray (2,)
        Lateral and vertical position of the rails' centre at the top of rail (y_t, z_t), m, and
        its first and second time derivatives.
    phi, phi_dot, phi_ddot : float
        The rails' roll phi_t (rad, + left rail up) and its rates.
    psi, psi_dot : float
        The track's yaw psi_t = y_t' (rad) and its rate.
    R : ndarray (3, 3)
        R_z(psi_t) R_x(phi_t): the rails' axes in the vehicle axes (R e_y the lateral axis of the
        track plane).
    gauge : float
        Gauge change g, m (each rail g/2 outwards).
    pose : ndarray (4, 3) or None
        The :func:`railcore.track_input.rail_pose` it was made of (for the rails' velocity of the
        creepages, :func:`railcore.rail_velocity.rail_velocity`).
    V : float
        Speed, m/s.
    gauge_dot, gauge_ddot : float
        The gauge change's rates, m/s and m/s^2.
    """

    O: np.ndarray
    O_dot: np.ndarray
    O_ddot: np.ndarray
    phi: float
    phi_dot: float
    phi_ddot: float
    psi: float
    psi_dot: float
    R: np.ndarray
    gauge: float
    pose: np.ndarray | None = None
    V: float = 0.0
    gauge_dot: float = 0.0
    gauge_ddot: float = 0.0


def rail_frame(pose, v: float, a: float = 0.0) -> RailFrame:
    """The :class:`RailFrame` of ``pose`` (:func:`railcore.track_input.rail_pose`, 4 x 3: values,
    d/ds, d2/ds2 of y_t, z_t, phi_t, g) for a vehicle running at ``v`` (m/s) with acceleration
    ``a`` (m/s^2): d/dt = v d/ds, d2/dt2 = v^2 d2/ds2 + a d/ds, eq. (T8)."""
    from native_model.wheelset.mechanism import rot_x, rot_z

    p = np.array(pose, dtype=float)  # a copy: the caller's buffer serves every wheelset
    (y, dy, ddy), (z, dz, ddz), (phi, dphi, ddphi), (g, _, _) = p
    return RailFrame(np.array([y, z]), v * np.array([dy, dz]), v * v * np.array([ddy, ddz]) + a * np.array([dy, dz]),
                     phi, v * dphi, v * v * ddphi + a * dphi, dy, v * ddy, rot_z(dy) @ rot_x(phi), float(g), p,
                     float(v), v * p[3, 1], v * v * p[3, 2] + a * p[3, 1])


@dataclass(frozen=True)
class TrackLinkage:
    """A wheelset's linkage on its displaced rails (T9-T13).

    Attributes
    ----------
    mechanism : MechanismState
        The chain in the vehicle axes (joints, rates, DeNOC matrices, twists; ``S`` the full
        6 x 3 coupling in the vehicle's joints, T10).
    S : ndarray (6, n_free)
        Restricted to the body's coordinates.
    sdot : ndarray (6,)
        The joint accelerations at q'' = 0, eq. (T11).
    contacts : tuple of ContactKinematics
        Left, right, in the vehicle axes (T12).
    lateral : (float, float)
        Each wheel's lateral displacement against its own rail, y_r -+ g/2, m.
    relative : MechanismState
        The linkage relative to the rails (its pose on nominal rails).
    R : ndarray (3, 3)
        The rails' axes (:attr:`RailFrame.R`).
    creep : MechanismState
        The state the creepages are taken from: ``mechanism`` itself for the material velocity,
        else with the rotor's twist relative to the rails' velocity field (T15).
    """

    mechanism: MechanismState
    S: np.ndarray
    sdot: np.ndarray
    contacts: tuple
    lateral: tuple
    relative: MechanismState
    R: np.ndarray
    creep: MechanismState | None = None


def linkage_on_track(model: WheelsetModel, free: tuple[int, ...], q, q_dot, V: float,
                     frame: RailFrame, creep_velocity: int = MATERIAL, gauge_pose: str = "pair") -> TrackLinkage:
    """The linkage of a wheelset on the rails ``frame``, eqs. (T9)-(T13).

    On irregular track a wheelset's coordinates are (x, y_r, psi): its lateral displacement y_r
    is measured in the rails' rolled plane from their centre (the contact's own coordinate),
    x and the yaw psi in the vehicle axes. Its pose relative to the rails, (x, y_r,
    psi - psi_t) with rates (x', y_r', psi' - psi_t'), is the linkage on nominal rails
    (contact geometry, coupling, contact frames); the chain in the vehicle axes carries it by the
    rails' displacement O and roll phi_t (T9), and the contact frames by R (T12). The creepages
    are taken from the wheel's material velocity in the vehicle axes against the rails' velocity
    of ``creep_velocity`` (:data:`railcore.rail_velocity.MATERIAL`: -V e_x, the rails fixed in
    space; :data:`~railcore.rail_velocity.RAIL_GEOMETRY`: the rails' moving shape, eq. T15).

    ``gauge_pose``: with a gauge change, ``"pair"`` keeps the pair's pose at y_r and takes each
    contact at y_r -+ g/2 (the simplification, T13); ``"per_side"`` (tabulated kinematics only)
    the pose where both wheels touch their own rails, z(y_r, g), phi(y_r, g), a rheonomic
    constraint with its rates (T16-T18), and the same per-side contacts.
    """
    from native_model.denoc import forward_kinematics, natural_orthogonal_complement
    from native_model.wheelset.equations_of_motion import convective_joint_acceleration
    from native_model.wheelset.mechanism import PHI, PSI, ContactKinematics, Y, Z

    q3, qd3 = np.zeros(3), np.zeros(3)
    q3[list(free)] = q
    qd3[list(free)] = q_dot
    q_r = q3 - np.array([0.0, 0.0, frame.psi])
    qd_r = qd3 - np.array([0.0, 0.0, frame.psi_dot])
    g = frame.gauge
    per_side = gauge_pose == "per_side" and (g != 0.0 or frame.gauge_dot != 0.0)
    if per_side:
        rel, conv, kin = _per_side_state(model, q_r, qd_r, V, frame)
    else:
        if gauge_pose not in GAUGE_POSES:
            raise ModelError(f"gauge_pose must be one of {GAUGE_POSES}, got {gauge_pose!r}")
        rel = mechanism_state(model, q_r, qd_r, V)
        conv = convective_joint_acceleration(model, q_r, qd_r, V)
    c, s = np.cos(frame.phi), np.sin(frame.phi)
    B = np.eye(6)  # the roll of the rails turns the joints' (y, z) (T9)
    B[1:3, 1:3] = [[c, -s], [s, c]]
    dB = np.zeros((6, 6))
    dB[1:3, 1:3] = [[-s, -c], [c, -s]]
    off = np.zeros(6)
    off[1:3], off[PSI], off[PHI] = frame.O, frame.psi, frame.phi
    off_dot = np.zeros(6)
    off_dot[1:3], off_dot[PSI], off_dot[PHI] = frame.O_dot, frame.psi_dot, frame.phi_dot
    theta = B @ rel.theta + off
    theta_dot = B @ rel.theta_dot + frame.phi_dot * (dB @ rel.theta) + off_dot
    S = B @ rel.S
    rheo = np.zeros(6)  # (T11): the rails' acceleration terms
    rheo[1:3] = frame.O_ddot
    rheo += 2.0 * frame.phi_dot * (dB @ rel.theta_dot) + frame.phi_ddot * (dB @ rel.theta) \
        - frame.phi_dot ** 2 * ((B - np.diag([1.0, 0.0, 0.0, 1.0, 1.0, 1.0])) @ rel.theta)
    rheo[PHI] += frame.phi_ddot
    sdot = B @ conv + rheo
    data = model.chain.create_data()
    forward_kinematics(model.chain, data, theta)
    N = natural_orthogonal_complement(model.chain, data)
    forward_kinematics(model.chain, data, theta, theta_dot)
    mech = MechanismState(theta, theta_dot, S, N, data, (N @ theta_dot).reshape(-1, 6))
    if per_side:
        pairs = kin.contacts(q_r, rel.theta)
    elif g == 0.0:
        pairs = model.kinematics.contacts(q_r, rel.theta)
    else:  # each wheel on its own rail, moved out by g / 2: the side's contact at y_r -+ g / 2 (T13)
        pairs = []
        for k, side in enumerate((1.0, -1.0)):
            q_s, th_s = q_r.copy(), rel.theta.copy()
            q_s[1] -= side * 0.5 * g
            th_s[Y] = q_s[1]
            th_s[Z], th_s[PHI] = model.kinematics.dependent(q_s)  # the whole wheelset at y_r -+ g / 2
            cs = model.kinematics.contacts(q_s, th_s)[k]
            pairs.append(ContactKinematics(cs.point + np.array([0.0, side * 0.5 * g, 0.0]), cs.t_x, cs.t_y, cs.normal,
                                           cs.spin_normal))
    R, G_r, G = frame.R, rel.theta[:3], theta[:3]
    contacts = tuple(ContactKinematics(G + R @ (k.point - G_r), R @ k.t_x, R @ k.t_y, R @ k.normal,
                                       R @ k.spin_normal) for k in pairs)
    lateral = (q_r[1] - 0.5 * g, q_r[1] + 0.5 * g)
    return TrackLinkage(mech, S[:, list(free)], sdot, contacts, lateral, rel, R,
                        _creep_state(mech, creep_velocity, frame, V))


def _per_side_state(model: WheelsetModel, q_r, qd_r, V: float, frame: RailFrame):
    """The linkage relative to rails ``frame.gauge`` apart with its pose from both wheels' gaps
    (T16-T18): the relative state (its rates with the rheonomic u_g g'), its convective joint
    acceleration d/dt(S) q' + d/dt(u_g) g' + u_g g'' (the first two by the complex step along
    (q', g'), exact to rounding) and the kinematics."""
    from native_model.denoc import forward_kinematics
    from native_model.vehicle.gauge_kinematics import WidenedGaugeKinematics
    from native_model.wheelset.equations_of_motion import joint_map

    g, gd, gdd = frame.gauge, frame.gauge_dot, frame.gauge_ddot
    kin = WidenedGaugeKinematics(model.kinematics, g)
    st = mechanism_state(replace(model, kinematics=kin), q_r, qd_r, V)
    col = kin.gauge_column(q_r)
    theta_dot = st.theta_dot + col * gd
    forward_kinematics(model.chain, st.data, st.theta, theta_dot)
    rel = MechanismState(st.theta, theta_dot, st.S, st.N, st.data, (st.N @ theta_dot).reshape(-1, 6))
    h = 1e-30
    kin_c = WidenedGaugeKinematics(model.kinematics, g + 1j * h * gd)
    q_c = q_r + 1j * h * qd_r
    S_c = joint_map(replace(model, kinematics=kin_c), q_c)[3]
    conv = (S_c.imag / h) @ qd_r + (kin_c.gauge_column(q_c).imag / h) * gd + col * gdd
    return rel, conv, kin


def _creep_state(mech: MechanismState, mode: int, frame: RailFrame, V: float) -> MechanismState:
    """``mech`` with the rotor's twist (omega, v_G) replaced by (omega - omega_w, v_G - w(G) - V e_x),
    w and omega_w the rails' velocity field of ``mode`` (:func:`railcore.rail_velocity.rail_velocity`,
    T15): the contact law's slip v_G' + omega' x arm + V e_x is then v_P - w(P) at every contact
    (w is a rigid field: w(P) = w(G) + omega_w x (P - G)). The material mode is ``mech`` itself."""
    from native_model.wheelset.mechanism import ROTOR_LINK

    if mode == MATERIAL:
        return mech
    w = np.empty(6)
    G = mech.theta[:3]
    rail_velocity(mode, frame.pose, V, np.array([G[0], G[1] - frame.O[0], G[2] - frame.O[1]]), w)
    tw = mech.twists.copy()
    tw[ROTOR_LINK, :3] -= w[3:6]
    tw[ROTOR_LINK, 3:] -= w[0:3]
    tw[ROTOR_LINK, 3] -= V
    return replace(mech, twists=tw)


__all__ += ["GAUGE_POSES", "RailFrame", "TrackLinkage", "linkage_on_track", "rail_frame"]
