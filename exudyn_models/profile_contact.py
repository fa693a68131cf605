"""Elastic wheel-rail contact of the Exudyn wheelset from a railcore 2-D contact table.

Used by :mod:`exudyn_models.wheelset` for profile cases (``case.wheelset.profile`` a
:class:`railcore.parameters.WheelRailProfiles`) and, for cross-checks, for any case given an
explicit :class:`railcore.geometry.profile_contact.ContactTable` (e.g. a cone on knife-edge
table). The table is the same one the native model uses (the case's ``y_values`` with both
sides of every contact jump added, :func:`refined_contact_table`); nothing is imported from
:mod:`native_model`.

Interpolation
-------------
Each table quantity (z, phi, and per side Y, Z, delta, r, delta_wheel) is a cubic spline on each
interval between two contact jumps (:mod:`railcore.geometry.table_splines`, the native model's
interpolation too); a jump stays a discontinuity (of the contact point and angle; z and phi are
continuous). Outside the table range the contact is undefined: :class:`TableRangeError`.

Contact law (per side s = +1 left, -1 right; track axes, G the body centre)
------------------------------------------------------------------------------
From the table at the body's lateral position y = y_G: the rigid pose of the table
G_t = (x_G, y, z_t(y)), roll phi_t(y); the rigid contact point on the rail
P_s = (x_G, Y_s, Z_s); the normal (rail -> wheel) n_s = (0, -s sin delta_s, cos delta_s);
the wheel's contact point in wheelset axes X_w = R_t^T (P_s - G_t), R_t = Rx(phi_t). Gap
from the body's actual pose,

    g_s = n_s . (G + R X_w - P_s),                                                  (T1)

(evaluated by :func:`railcore.gauge_pose.side_gap`, the one per-side gap law, which the native
model's widened-gauge pose solves for zero), with R the body rotation WITHOUT the spin (the tread
is a surface of revolution) and without
the yaw: R = Rx(theta1) of the node's Tait-Bryan angles (rotation = Rx(theta1) Rz(-theta2)
up to the fixed reference, see :mod:`exudyn_models.wheelset`). So g_s = n_s . (Rx(phi -
phi_t) d - d) + n_z (z - z_t) with d = P_s - G_t. Properties: g_s = 0 exactly on the
tabulated rigid poses (z = z_t(y), phi = phi_t(y), any x and yaw), and its gradient there is
the normal wrench (n_s, r x n_s) (first-order correct near them; the second order is that of
a rigid body moved about the tabulated pose, not the curvature of the real surfaces -- it
changes only the O(1/k_n) elastic part). Why the yaw is left out of R: the 2-D tables have no
yaw, and the native model's z and phi do not depend on it; with the full R the material point
X_w would lift off by a sin(delta) psi^2 / 2 on both sides, i.e. a yaw "gravitational"
stiffness W a tan(delta0) that neither the tables nor the native model have.

Normal force N_s = k_n (-g) - d_n gdot ("linear") or k_h (-g)^1.5 - d_n gdot ("hertz"), for
g < 0, clipped at N >= 0, with the gap rate

    gdot_s = n_s . (v_G + theta1_t e_x x (P_s - G)),                                    (T3)

the rate of (T1) at the tabulated pose (there dg/dy = n_y, since the table's rigid motion
along y keeps the gap zero). Not the full material velocity of the wheel at P_s: with the
axle yawed, the spin moves the wheel point at P_s along the real (yawed) normal, not along
n_s, and n_s . (Omega axle x r) = O(Omega psi a) would turn the normal damping d_n into a
large spurious yaw-roll coupling (d_n Omega a ~ 8e6 N m/rad at the defaults). N_s n_s acts at
P_s.

Creep: the contact point moves along the rail with the yaw to first order, as in the native
model's eq. (P2):

    x_c,s = x_G - s (s (Y_s - y) - r_s tan delta_w,s) psi,       psi = -theta2,      (T2)

C_s = (x_c,s, Y_s, Z_s); t_x = e_x, t_y = n_s x t_x = (0, cos delta_s, s sin delta_s);
creepages of the wheel's material velocity v(C_s) = v_G + omega x (C_s - G) relative to the
rail (-V e_x): xi_x = (v + V e_x) . t_x / V, xi_y = v . t_y / V, phi_sp = omega . n_s / V;
by the one per-contact law of :mod:`railcore.contact_law` (:func:`creep_at`): linear Kalker
forces with the case's coefficients (or, with ``creep_coefficients = "hertz"``, Hertz and Kalker
at this contact's curvatures and its own N_s, railcore eq. H1), then the case's saturation law
with this contact's own N_s; F_x t_x + F_y t_y at C_s and the spin moment M_z n_s.
"""

from __future__ import annotations

import math

import numpy as np

from railcore.contact_law import contact_wrench, creep_forces, creepages
from railcore.contact_model import law_of
from railcore.errors import ContactTableRangeError
from railcore.gauge_pose import side_gap
from railcore.geometry.cone_knife_edge import cross3
from railcore.geometry.profile_contact import refined_contact_table
from railcore.geometry.table_splines import piecewise_splines, segment_of

from exudyn_models.wheel_contact import WheelContact

__all__ = ["TableContact", "TableRangeError", "refined_contact_table", "table_for_case"]

#: Interpolated quantities, in the column order of :attr:`TableContact.values`.
QUANTITIES = ("z", "phi", "Y_l", "Z_l", "delta_l", "r_l", "delta_wheel_l",
              "Y_r", "Z_r", "delta_r", "r_r", "delta_wheel_r")
_SIDE_COLUMNS = {1: slice(2, 7), -1: slice(7, 12)}


#: The shared railcore error (a ModelError and a RuntimeError).
TableRangeError = ContactTableRangeError



def table_for_case(case):
    """The refined contact table of a profile case (its profiles, layout and ``y_values``)."""
    p = case.wheelset.profile
    return refined_contact_table(p.wheel, p.rail, p.layout, p.y_values)


class TableContact:
    """Piecewise-cubic interpolation of a contact table, split at the jumps."""

    def __init__(self, table, creep=None):
        self.table = table
        y = np.asarray(table.y, dtype=float)
        data = np.column_stack([np.asarray(getattr(table, k), dtype=float) for k in QUANTITIES])
        self.segments = piecewise_splines(table, data)
        #: creep coefficients that follow the contact (railcore TabulatedCreepCoefficients) or None
        self.creep = creep
        self.y_min, self.y_max = float(y[0]), float(y[-1])
        v0 = self.values(0.0)
        #: centre height of the centred rigid pose (above the top of rail), m
        self.z_centred = float(v0[0])
        #: centred rolling radius (mean of both sides), m: the spin is V / r_c
        self.rolling_radius = 0.5 * float(v0[5] + v0[10])
        #: contact angle of the centred wheelset (mean of both sides), rad
        self.contact_angle = 0.5 * float(v0[4] + v0[9])

    def values(self, y: float) -> np.ndarray:
        """All :data:`QUANTITIES` at lateral position ``y`` (m)."""
        y = float(y)
        if not (self.y_min <= y <= self.y_max):
            raise TableRangeError(f"lateral displacement y = {y:.6g} m is outside the contact table "
                                  f"[{self.y_min:.6g}, {self.y_max:.6g}] m (no contact defined there)")
        return segment_of(self.segments, y).values(y)

    def value(self, y: float, name: str) -> float:
        return float(self.values(y)[QUANTITIES.index(name)])

    def rigid_pose(self, y: float) -> tuple[float, float]:
        """(z_t, phi_t) of the rigid pose at ``y``."""
        v = self.values(y)
        return float(v[0]), float(v[1])

    def side(self, y: float, s: int):
        """(Y, Z, delta, r, delta_wheel) of side ``s`` at ``y``."""
        return self.values(y)[_SIDE_COLUMNS[s]]


#: One wheel of the tabulated contact: the cone model's record, with ``creep_point`` set (T2).
TableSide = WheelContact


_E_X = np.array([1.0, 0.0, 0.0])
#: The table's slopes along y for :func:`railcore.gauge_pose.side_gap`: the contact law needs its
#: gap only, not the gap's partials.
_NO_SLOPE = (0.0, 0.0, 0.0, 0.0, 0.0)


def creep_at(coeffs, forces, N: float, V: float, v, omega, s: int, delta: float, arm=None):
    """Creepages, creep forces and the creep wrench of one contact (track-aligned frame).

    ``v`` is the velocity of the wheel's material point at the contact, ``omega`` the wheel's
    angular velocity, ``delta`` the contact angle of side ``s``: t_x = e_x, t_y = (0, cos delta,
    s sin delta), n = (0, -s sin delta, cos delta). The one per-contact law of
    :mod:`railcore.contact_law`: creepages (L1), Kalker's linear law and the saturation of
    ``forces`` (a ContactForceModel or None) with this contact's load N (L2, L3), and the wrench
    (L4) of the creep forces about the point from which ``arm`` reaches the contact (None: zero).

    Returns (xi_x, xi_y, phi_sp, F_x, F_y, M_z, F_x t_x + F_y t_y, arm x (F_x t_x + F_y t_y) + M_z n).
    """
    sd, cd = math.sin(delta), math.cos(delta)
    t_y = np.array([0.0, cd, s * sd])
    n = np.array([0.0, -s * sd, cd])
    v_rel = np.array([v[0] + V, v[1], v[2]])
    xi_x, xi_y, phi_sp = (float(c) for c in creepages(v_rel, omega, _E_X, t_y, n, V))
    law, mu = law_of(forces)
    F_x, F_y, M_z = (float(f) for f in creep_forces(coeffs.f11, coeffs.f12, coeffs.f22, coeffs.f33,
                                                     xi_x, xi_y, phi_sp, N, mu, law))
    creep, moment = contact_wrench(np.zeros(3) if arm is None else arm, _E_X, t_y, n, 0.0, F_x, F_y, M_z)
    return xi_x, xi_y, phi_sp, F_x, F_y, M_z, creep, moment


def table_wrench(tab: TableContact, coeffs, normal_force, V: float, forces, q, z_ref: float, v_G, omega,
                 q_t=None, creep_state=None):
    """Both sides' contact (:class:`TableSide`) of the tabulated law (module docstring).

    ``normal_force(gap, gap_t) -> N``; ``forces`` a ContactForceModel; ``q`` the node
    coordinates (6, no reference); ``v_G``, ``omega`` in track axes. ``creep_state``: None, or
    the (v_G, omega) the creepages are taken from where they differ from the pose's rates (the
    material velocities on moving rails, :mod:`exudyn_models.track_contact`).
    """
    v_c, omega_c = (v_G, omega) if creep_state is None else creep_state
    x_G, y, z = float(q[0]), float(q[1]), z_ref + float(q[2])
    phi_t_rate = 0.0 if q_t is None else float(q_t[3])
    roll, psi = float(q[3]), -float(q[4])
    G = np.array([x_G, y, z])
    vals = tab.values(y)
    z_t, phi_t = float(vals[0]), float(vals[1])
    out = []
    for s in (1, -1):
        Y, Z, delta, r, delta_w = (float(v) for v in vals[_SIDE_COLUMNS[s]])
        sd, cd = math.sin(delta), math.cos(delta)
        n = np.array([0.0, -s * sd, cd])
        # (T1), the one per-side gap law of railcore (the native per-side gauge pose solves it too)
        gap = float(side_gap(float(s), z, roll, y, (z_t, phi_t, Y, Z, delta), _NO_SLOPE)[0])
        P = np.array([x_G, Y, Z])
        r0 = P - G
        gap_t = float(n @ (v_G + phi_t_rate * cross3(_E_X, r0)))                          # (T3)
        if gap >= 0.0:
            zero = np.zeros(3)
            out.append(TableSide(s, gap, P, n, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, zero, zero, creep_point=P.copy()))
            continue
        N = normal_force(gap, gap_t)
        arm = s * (Y - y) - r * math.tan(delta_w)
        C = np.array([x_G - s * arm * psi, Y, Z])                                             # (T2)
        rc = C - G
        if tab.creep is not None:  # Hertz at this contact's curvatures and load
            coeffs_s = tab.creep.at(y, s, N)
        else:
            coeffs_s = coeffs
        xi_x, xi_y, phi_sp, F_x, F_y, M_z, creep, m_creep = creep_at(
            coeffs_s, forces, N, V, v_c + cross3(omega_c, rc), omega_c, s, delta, rc)
        force = N * n + creep
        moment = cross3(r0, N * n) + m_creep
        out.append(TableSide(s, gap, P, n, N, xi_x, xi_y, phi_sp, F_x, F_y, M_z, force, moment, creep_point=C))
    return out[0], out[1]
