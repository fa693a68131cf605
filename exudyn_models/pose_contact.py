"""Elastic wheel-rail contact of the Exudyn wheelset from its full 3-D pose (yaw included).

The secondary contact model for curved profiles: instead of the 2-D contact table
(:mod:`exudyn_models.profile_contact`, no yaw in the geometry, the contact's shift along the rail
by the first-order eq. T2), each evaluation finds, for the body's own pose (y, roll, yaw), the
point of each wheel's contact trace line closest to its rail
(:class:`railcore.geometry.yawed_contact.PoseContact`): the wheel point whose normal is normal to
the rail direction, at least vertical distance. Nothing is tabulated; the roll, height and yaw
are the body's.

Contact law (side s; G the body centre, z its height, y, phi, psi its lateral position, roll, yaw):

    g_s     = cos(delta_s) (z + G_s(y, phi, psi))                                      (P3D-1)

with G_s the least vertical gap at centre height 0 and delta_s the rail's contact angle there
(normal gap to first order in the penetration); the contact point is the rail point below the
trace-line point, P_s = (x_G + x_s, Y_s, Z_rail,s), with its normal n_s = (0, -s sin delta_s,
cos delta_s). N_s = k_n (-g_s) - d_n gdot_s for g_s < 0, with

    gdot_s = n_s . (v_G + omega x (P_s - G))                                            (P3D-2)

the normal velocity of the wheel's material point, spin included: at the trace-line point the
wheel's normal is n_s, so the spin moves that point tangentially and adds nothing (the spurious
yaw-roll damping that made the tabulated law use the table pose's rate, T3, does not arise).
Creepages and forces as in the tabulated law, at P_s. On the centred run (y = phi = psi = 0)
this law and the tabulated one coincide.

Cost: ~1 ms per side and evaluation (a grid search over the wheel profile and a refinement), so
this model is for linearizations and short runs.
"""

from __future__ import annotations

import math

import numpy as np

from railcore.geometry.cone_knife_edge import cross3
from railcore.geometry.yawed_contact import PoseContact

from exudyn_models.profile_contact import TableSide, creep_at

class PoseProfileContact:
    """The body-pose contact of a profile case, in the interface of ``TableContact`` (the
    centred height, rolling radius and contact angle that set the model's reference)."""

    def __init__(self, case, du: float = 2.0e-4):
        p = case.wheelset.profile
        self.geometry = PoseContact(p.wheel, p.rail, p.layout, du=du)
        c0 = self.geometry.centred()
        #: centre height of the centred rigid pose, m
        self.z_centred = float(c0.z)
        #: centred rolling radius (mean of both sides), m
        self.rolling_radius = 0.5 * float(c0.left.r + c0.right.r)
        #: centred contact angle (mean of both sides), rad
        self.contact_angle = 0.5 * float(c0.left.delta + c0.right.delta)


def pose_wrench(contact: PoseProfileContact, coeffs, normal_force, V: float, forces, q, z_ref: float, v_G, omega,
                creep_state=None):
    """Both sides' contact (:class:`TableSide`) of the body-pose law (module docstring); ``creep_state``
    as in :func:`exudyn_models.profile_contact.table_wrench`."""
    v_c, omega_c = (v_G, omega) if creep_state is None else creep_state
    x_G, y, z = float(q[0]), float(q[1]), z_ref + float(q[2])
    roll, psi = float(q[3]), -float(q[4])
    G = np.array([x_G, y, z])
    out = []
    for s in (1, -1):
        side = contact.geometry.side(s, y, roll, psi)
        sd, cd = math.sin(side.delta), math.cos(side.delta)
        n = np.array([0.0, -s * sd, cd])
        gap = cd * (z + side.gap_vertical)                                                  # (P3D-1)
        P = np.array([x_G + side.x, side.Y, side.Z_rail])
        rc = P - G
        v = v_G + cross3(omega, rc)
        gap_t = float(n @ v)                                                                # (P3D-2)
        if gap >= 0.0:
            zero = np.zeros(3)
            out.append(TableSide(s, gap, P, n, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, zero, zero, creep_point=P.copy()))
            continue
        N = normal_force(gap, gap_t)
        v = v if creep_state is None else v_c + cross3(omega_c, rc)
        xi_x, xi_y, phi_sp, F_x, F_y, M_z, creep, m_creep = creep_at(coeffs, forces, N, V, v, omega_c, s,
                                                                      side.delta, rc)
        force = N * n + creep
        moment = cross3(rc, N * n) + m_creep
        out.append(TableSide(s, gap, P, n, N, xi_x, xi_y, phi_sp, F_x, F_y, M_z, force, moment, creep_point=P))
    return out[0], out[1]


__all__ = ["PoseProfileContact", "pose_wrench"]
