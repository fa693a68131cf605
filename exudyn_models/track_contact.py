"""The Exudyn wheelset's contact against rails displaced by track irregularities.

Each wheelset of the Exudyn vehicle is a free rigid body with penalty contact, so the displaced
rails are simply the rails' pose in its contact user function: at time t wheelset j sits at
s_j(t) = s0 + V t + (a_j - a_lead) along the track (eq. T7 of ``docs/track_irregularities.md``),
where the one evaluator :func:`railcore.track_input.rail_pose` gives the alignment y_t, level z_t,
cross level phi_t and gauge change g with their derivatives along s. The existing contact laws
(cone on knife edge, tabulated profiles, body pose: :func:`exudyn_models.wheelset.contact_sides`)
are evaluated unchanged on the wheelset's pose and velocity *relative to its rails*, and their
forces are turned back into vehicle axes. Derivation: ``docs/track_irregularities.md``, "The
Exudyn model on the displaced rails" (eqs. X1-X3).

The rail frame (vehicle axes; origin on the track centre line at the top of rail)

    O = (0, y_t, z_t),   R_r = R_z(psi_t) R_x(phi_t),   psi_t = y_t'                       (T8)

(phi_t about the centre line at rail level: the rails' tops move to z_t +- b phi_t). As the vehicle
runs at V it moves with O_dot = V (0, y_t', z_t') and turns with omega_r = V phi_t' R_z e_x
+ V y_t'' e_z. The wheelset's state relative to it (G the centre, R the node rotation, v_G, omega
its velocities, vehicle axes):

    G_r = R_r^T (G - O),   R_rel = R_r^T R,
    v_r = R_r^T (v_G - O_dot - omega_r x (G - O)),   omega_rel = R_r^T (omega - omega_r)       (X1)

goes into the law as on perfect track: the node coordinates (G_r, the Tait-Bryan angles of R_rel)
and rates (v_r, the angle rates of omega_rel) give the contact geometry, the gaps and the gap
rates. The creepages (``creep_velocity``) are taken against the rails' velocity w (at G) and
angular velocity omega_w of the one law :func:`railcore.rail_velocity.rail_velocity` (T15),

    v_c = R_r^T (v_G - w(G)) - V e_x,   omega_c = R_r^T (omega - omega_w)                      (X2)

with v_c + omega_c x r + V e_x at the contact (rail axes) the slip: "material" (w = -V e_x,
omega_w = 0: v_c = R_r^T (v_G + V e_x) - V e_x, omega_c = R_r^T omega) is the native default
(T12); "rail_geometry" (w = O_dot + omega_roll x (G - O) - V R_r e_x, omega_w = omega_roll:
v_c = R_r^T (v_G - O_dot - omega_roll x (G - O))) its twin, the velocities relative to the
rails' moving shape in translation and roll (the rails do not turn about z: the yaw rate stays
the material one, so that a wheelset following a wavy alignment keeps the -+ a psi_dot / V
longitudinal creepages of a yawing axle). The two differ by the rails' vertical velocity under
the wheel, V (z_t' +- b phi_t'), which the material law projects onto the lateral tangent as
s sin(delta) (z_t' +- b phi_t'): with the contact point below the centre (the contact geometry
has no rail pitch) the wheel rolling up a rising rail reads it as lateral slip. The gauge rate
does not enter the creepages (a rail's lateral rate s V g'/2 and its own yaw s g'/2 cancel, T15).
The gap rates are always the geometric ones of (X1): the material normal velocity would add
d_n V z_t' cos(delta) of damping force.

Forces: F = R_r F_r, moments about G M = R_r M_r; Q = (F, Gm^T M) (X3).

Gauge: each wheel against its own rail. Rail s (+1 left, -1 right) lies s g/2 further out, so
wheel s is evaluated with the wheelset shifted by -s g/2 (and its lateral rate by -s V g'/2) in
the rail frame, its own side of the law only, the points shifted back. On cones (knife edges)
that is exact; on contact tables it is the per-side lateral shift of the pair's table (T13), each
wheel's gap (T1) at its own y -+ g/2, so that the elastic wheelset settles in the pose where both
balance: on S1002/UIC60 that pose is the exact per-side 3-D contact's to 7 nm
(``benchmarks/track_gauge_exact.py``), where the native linkage keeps the pair's pose at y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railcore.geometry.cone_knife_edge import cross3
from railcore.rail_velocity import CREEP_VELOCITIES, creep_velocity_code, rail_velocity

from exudyn_models.node_rotations import REF_ANGLES as _REF_ANGLES
from exudyn_models.node_rotations import angular_velocity_matrix, rotation_xyz

__all__ = ["CREEP_VELOCITIES", "RailPose", "TrackRails", "flange_sides", "rail_frame", "rails_at", "relative_state",
           "track_contact_sides", "track_generalized_forces"]

_E_X = np.array([1.0, 0.0, 0.0])
_E_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class RailPose:
    """The displaced rails under one wheelset at one instant (vehicle axes, SI).

    Attributes
    ----------
    y, z, phi, g : float
        Alignment (m, +y left), level (m, + up), cross level (rad, + left rail up), gauge change
        (m, + wider) at the wheelset's distance s.
    dy, dz, dphi, dg : float
        Their derivatives along s (1, 1, rad/m, 1).
    ddy : float
        d2 y / ds2, 1/m (the rate of the track yaw psi_t = dy/ds).
    V : float
        Speed, m/s: d/dt = V d/ds.
    """

    y: float = 0.0
    z: float = 0.0
    phi: float = 0.0
    g: float = 0.0
    dy: float = 0.0
    dz: float = 0.0
    dphi: float = 0.0
    dg: float = 0.0
    ddy: float = 0.0
    V: float = 0.0


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rail_frame(rails: RailPose):
    """(O, R_r, O_dot, omega_roll, omega_yaw) of eq. (T8), vehicle axes (m, -, m/s, rad/s): the
    frame's origin, rotation (rail axes -> vehicle axes), origin velocity and the two parts of its
    angular velocity, V phi_t' about the rolled x axis and V y_t'' about z."""
    O = np.array([0.0, rails.y, rails.z])
    Rz = _rz(rails.dy)
    R = Rz @ _rx(rails.phi)
    O_dot = rails.V * np.array([0.0, rails.dy, rails.dz])
    return O, R, O_dot, rails.V * rails.dphi * Rz[:, 0], rails.V * rails.ddy * _E_Z


def _tait_bryan_xyz(R) -> np.ndarray:
    """Angles (a0, a1, a2) with R = R_x(a0) R_y(a1) R_z(a2) (|a1| < pi/2)."""
    a1 = math.asin(max(-1.0, min(1.0, float(R[0, 2]))))
    return np.array([math.atan2(-R[1, 2], R[2, 2]), a1, math.atan2(-R[0, 1], R[0, 0])])


def relative_state(q, q_t, z_ref: float, rails: RailPose, creep_velocity: str = "material"):
    """The wheelset node's coordinates and rates relative to its rails, eq. (X1), and the
    velocities its creepages are taken from, eq. (X2).

    Parameters
    ----------
    q, q_t : array_like (6,)
        Node coordinates (x, y, z - z_ref, theta1, theta2, theta3) without reference values and
        their rates (:mod:`exudyn_models.wheelset`), vehicle axes.
    z_ref : float
        Reference height of the centre, m.
    creep_velocity : {"material", "rail_geometry"}
        (X2), module docstring.

    Returns
    -------
    q_rel, q_t_rel : numpy.ndarray (6,)
        The same coordinates relative to the rail frame (as on perfect track).
    creep_state : (numpy.ndarray (3,), numpy.ndarray (3,))
        The centre's velocity and the angular velocity for the creepages, rail axes.
    R_r : numpy.ndarray (3, 3)
        Rail axes -> vehicle axes.
    """
    mode = creep_velocity_code(creep_velocity)
    q = np.asarray(q, dtype=float)
    q_t = np.asarray(q_t, dtype=float)
    O, R_r, O_dot, omega_roll, omega_yaw = rail_frame(rails)
    G = np.array([q[0], q[1], z_ref + q[2]])
    angles = _REF_ANGLES + q[3:6]
    omega = angular_velocity_matrix(angles) @ q_t[3:6]
    GO = G - O
    G_r = R_r.T @ GO
    omega_r = omega_roll + omega_yaw
    v_r = R_r.T @ (q_t[0:3] - O_dot - cross3(omega_r, GO))
    angles_rel = _tait_bryan_xyz(R_r.T @ rotation_xyz(angles))
    # the spin angle is not a function of the pose: keep the node's own (the laws do not read it)
    angles_rel[2] = angles[2]
    rates_rel = np.linalg.solve(angular_velocity_matrix(angles_rel), R_r.T @ (omega - omega_r))
    q_rel = np.concatenate([[G_r[0], G_r[1], G_r[2] - z_ref], angles_rel - _REF_ANGLES])
    # against the rails' velocity w at G and their angular velocity, the one law (T15); the
    # contact law adds V e_x of its own (rail) axes
    w = np.empty(6)
    rail_velocity(mode, _pose_array(rails), rails.V, GO, w)
    V_x = np.array([rails.V, 0.0, 0.0])
    creep = (R_r.T @ (q_t[0:3] - w[0:3]) - V_x, R_r.T @ (omega - w[3:6]))
    return q_rel, np.concatenate([v_r, rates_rel]), creep, R_r


def _pose_array(rails: RailPose) -> np.ndarray:
    """The :func:`railcore.track_input.rail_pose` layout (4 x 3) of the slopes ``rails`` keeps
    (the values and the alignment's curvature too; the other curvatures are not kept: 0)."""
    return np.array([[rails.y, rails.dy, rails.ddy], [rails.z, rails.dz, 0.0], [rails.phi, rails.dphi, 0.0],
                     [rails.g, rails.dg, 0.0]])


def _to_vehicle(side, R_r, shift):
    """A WheelContact in rail axes (evaluated with the wheelset shifted by ``shift`` along the rail
    frame's y) as the same contact in vehicle axes; the moment is about G in both."""
    from dataclasses import replace

    def point(p):
        return None if p is None else R_r @ (np.asarray(p) + np.array([0.0, shift, 0.0]))

    return replace(side, point=point(side.point), normal=R_r @ side.normal, force=R_r @ side.force,
                   moment=R_r @ side.moment, creep_point=point(side.creep_point))


def track_contact_sides(sides_of, q, q_t, z_ref: float, rails: RailPose | None, creep_velocity: str = "material"):
    """Both wheels' contact against the displaced rails (vehicle axes) and the rail frame.

    Parameters
    ----------
    sides_of : callable
        ``sides_of(q, q_t, creep_state=None) -> ((left, right), Gm)``, the perfect-track contact
        of the wheelset's law (:func:`exudyn_models.wheelset.contact_sides` with its case bound).
    q, q_t : array_like (6,)
        Node coordinates and rates (no reference values), vehicle axes.
    rails : RailPose or None
        None: perfect track (the law as it is).
    creep_velocity : {"material", "rail_geometry"}
        Eq. (X2).

    Returns
    -------
    (left, right) : WheelContact in vehicle axes (point, normal, force; moment about G)
    R_r : numpy.ndarray (3, 3)
        Rail axes -> vehicle axes (the track plane's lateral axis is R_r e_y).
    y_rel : float
        The centre's lateral position in the rail frame, m (the flange's argument).
    """
    if rails is None:
        (left, right), _ = sides_of(q, q_t)
        return (left, right), np.eye(3), float(q[1])
    q_rel, q_t_rel, (v_c, omega_c), R_r = relative_state(q, q_t, z_ref, rails, creep_velocity)
    out = []
    for s in (1, -1):
        shift = s * 0.5 * rails.g  # rail s lies s g/2 further out: the wheel is s g/2 further in
        gauge_rate = s * 0.5 * rails.V * rails.dg
        qs, qs_t = q_rel.copy(), q_t_rel.copy()
        qs[1] -= shift
        qs_t[1] -= gauge_rate  # the gap rates against the moving rail; not the creepages (T15)
        (left, right), _ = sides_of(qs, qs_t, (v_c, omega_c))
        out.append(_to_vehicle(left if s == 1 else right, R_r, shift))
        if rails.g == 0.0 and rails.dg == 0.0:  # one evaluation serves both sides
            out.append(_to_vehicle(right, R_r, 0.0))
            break
    return (out[0], out[1]), R_r, float(q_rel[1])


def flange_sides(flange, y_rel: float, g: float = 0.0) -> tuple[float, float]:
    """The dead-band flange spring (:class:`railcore.flange.FlangeContact`) per side: (left, right)
    lateral forces (N, along the rail frame's y) at the centre's lateral position ``y_rel`` in the
    rail frame (m), each flange against its own rail (gauge change ``g``, m: rail s lies s g/2
    further out). The left flange acts for y > 0 only and the right one for y < 0 (their blends
    do not overlap, ``FlangeContact``), so each is the law at its own side's clearance."""
    if flange is None:
        return 0.0, 0.0
    return (float(flange.force(max(y_rel - 0.5 * g, 0.0))), float(flange.force(min(y_rel + 0.5 * g, 0.0))))


def track_generalized_forces(sides_of, q, q_t, z_ref: float, rails: RailPose | None, flange=None,
                             creep_velocity: str = "material"):
    """Generalized contact forces of the six node coordinates against the displaced rails, and
    the guiding forces.

    Q = (F_l + F_r + (Y_fl,l + Y_fl,r) R_r e_y,  Gm^T (M_l + M_r)): the rails' forces on the two
    wheels (vehicle axes) and their moments about G, Gm the node's angular-velocity matrix at its
    actual angles (virtual power, as :func:`exudyn_models.wheelset.generalized_contact_forces`), the
    flange's lateral force at the centre.

    Returns
    -------
    Q : numpy.ndarray (6,)
    Y : tuple of float
        (Y_left, Y_right): each wheel's lateral force from its rail in the track plane
        (e_y of the rail frame, + left), flange included, N.
    (left, right) : the two wheels' WheelContact in vehicle axes.
    y_rel : float
        The centre's lateral position relative to its rails (in the rail frame), m.
    """
    (left, right), R_r, y_rel = track_contact_sides(sides_of, q, q_t, z_ref, rails, creep_velocity)
    fl_l, fl_r = flange_sides(flange, y_rel, 0.0 if rails is None else rails.g)
    e_y = R_r[:, 1]
    Q = np.empty(6)
    Q[0:3] = left.force + right.force + (fl_l + fl_r) * e_y
    Q[3:6] = angular_velocity_matrix(_REF_ANGLES + np.asarray(q[3:6], dtype=float)).T @ (left.moment + right.moment)
    Y = (float(e_y @ left.force) + fl_l, float(e_y @ right.force) + fl_r)
    return Q, Y, (left, right), y_rel


class TrackRails:
    """``rails(t)`` of one wheelset for :func:`exudyn_models.wheelset.add_contact_object`: its
    displaced rails at time t from the one evaluator :func:`railcore.track_input.rail_pose`, at
    s_j = s0 + V t + (a_j - a_lead) (eq. T7, V the speed read from ``params``).

    ``active`` False gives perfect track (None): the steady state the run starts from is solved on
    it (the static solver's time is not the run's).
    """

    def __init__(self, track, arm: float, params):
        self.track, self.arm, self.params = track, float(arm), params
        self.active = False
        self._out = np.empty((4, 3))

    def distance(self, t: float) -> float:
        """s_j(t), m."""
        from railcore.track_input import wheelset_distance

        return wheelset_distance(self.track, self.params.V * float(t), self.arm)

    def __call__(self, t: float) -> RailPose | None:
        if not self.active:
            return None
        return rails_at(self.track, self.distance(t), self.params.V, self._out)


def rails_at(track, s: float, V: float, out=None) -> RailPose:
    """The :class:`RailPose` of ``track`` (a :class:`railcore.track_input.TrackInput`) at distance
    ``s`` (m), speed ``V`` (m/s), from :func:`railcore.track_input.rail_pose`."""
    from railcore.track_input import ALIGNMENT, CROSS_LEVEL, CURVATURE, GAUGE, LEVEL, SLOPE, VALUE, rail_pose

    out = np.empty((4, 3)) if out is None else out
    rail_pose(track.coef, track.grid, float(s), out)
    return RailPose(y=float(out[ALIGNMENT, VALUE]), z=float(out[LEVEL, VALUE]), phi=float(out[CROSS_LEVEL, VALUE]),
                    g=float(out[GAUGE, VALUE]), dy=float(out[ALIGNMENT, SLOPE]), dz=float(out[LEVEL, SLOPE]),
                    dphi=float(out[CROSS_LEVEL, SLOPE]), dg=float(out[GAUGE, SLOPE]),
                    ddy=float(out[ALIGNMENT, CURVATURE]), V=float(V))
