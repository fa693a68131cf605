"""The rigid wheelset's pose on rails moved apart by a gauge change g, from both wheels' gaps at their
own rails (``docs/track_irregularities.md``, "Gauge: the exact twin", eqs. T16-T17).

Each rail moves out by g/2, so wheel s (+1 left, -1 right) meets its rail as a wheelset displaced
by y_s = y - s g/2 would meet the nominal one: that side's entry of the pair's 2-D contact table at
y_s (the rigid pose z_t, phi_t there, the rail's contact point (Y, Z) and angle delta). The
wheelset's own pose (z, phi) at y is where both wheels touch, the zeros of the per-side gaps

    F_s(z, phi; y_s) = n . (Rx(phi - phi_t) d - d) + cos(delta) (z - z_t),
    n = (-s sin(delta), cos(delta)),   d = (Y - y_s, Z - z_t),                              (T16)

the gap of wheel s at pose (z, phi) moved rigidly about the table's pose at y_s (the table's
pose is a zero, and its gradient there is the contact's normal wrench; the elastic Exudyn
wheelset's per-side law, eq. T1 of ``exudyn_models/profile_contact.py``, is this gap). With g = 0
the zeros are the table's own pose. The pose's derivatives follow from the implicit function:

    J du = -F_ys (dy - dg s / 2),   J = [[F_L,z, F_L,phi], [F_R,z, F_R,phi]],   u = (z, phi)     (T17)

so that z(y, g), phi(y, g) is a rheonomic constraint: d/dt u = u_y y' + u_g g' (the contacts
stay closed when the wheelset moves laterally or the rails apart), its second derivatives by the
complex step of these partials. Plain complex-safe numeric code on arrays (no ``abs``, no
branching on values but Newton's stop), so that a complex y or g goes through and numba compiles
the same functions (``numba.njit``) for the compiled native path.
"""

from __future__ import annotations

import math

import numpy as np

#: Newton's budget and its step tolerance on (z, phi) (m, rad): quadratic convergence from the
#: pair's pose at y, a few tens of micrometres off, takes 3 steps to rounding.
MAX_ITER = 12
TOL = 1e-15


def side_gap(s: float, z, phi, y_s, v, dv):
    """F_s of (T16) and its partials.

    Parameters
    ----------
    s : float
        +1 left, -1 right.
    z, phi : float or complex
        The wheelset's centre height (m, above the top of rail as the table's) and roll (rad).
    y_s : float or complex
        The side's lateral position against its own rail, y - s g/2, m.
    v, dv : ndarray (5,)
        The table at y_s, (z_t, phi_t, Y, Z, delta) (m, rad, m, m, rad), and its derivatives along y.

    Returns
    -------
    (F, F_z, F_phi, F_ys) : gap (m) and its partials (1, m, 1).
    """
    z_t, phi_t, Y, Z, delta = v[0], v[1], v[2], v[3], v[4]
    dz_t, dphi_t, dY, dZ, ddelta = dv[0], dv[1], dv[2], dv[3], dv[4]
    a = phi - phi_t
    ca, sa = np.cos(a), np.sin(a)
    sd, cd = np.sin(delta), np.cos(delta)
    n_y, n_z = -s * sd, cd
    d_y, d_z = Y - y_s, Z - z_t
    rot_y = (ca - 1.0) * d_y - sa * d_z  # (Rx(a) - 1) d
    rot_z = sa * d_y + (ca - 1.0) * d_z
    F = n_y * rot_y + n_z * rot_z + n_z * (z - z_t)
    F_a = n_y * (-sa * d_y - ca * d_z) + n_z * (ca * d_y - sa * d_z)
    # along y_s: the table's values move (n, d, z_t, phi_t)
    dn_y, dn_z = -s * cd * ddelta, -sd * ddelta
    dd_y, dd_z = dY - 1.0, dZ - dz_t
    F_ys = (dn_y * rot_y + dn_z * (rot_z + z - z_t) + n_y * ((ca - 1.0) * dd_y - sa * dd_z)
            + n_z * (sa * dd_y + (ca - 1.0) * dd_z) - n_z * dz_t - F_a * dphi_t)
    return F, n_z, F_a, F_ys


def widened_gauge_pose(vl, dvl, vr, dvr, y, g, z0, phi0, out):
    """The pose (T16) and its partials (T17) of a wheelset at ``y`` on rails ``g`` apart: fills
    ``out``.

    Plain numeric code on arrays (numba compiles it as it is for the compiled native path; real
    or complex ``y``, ``g`` and values, one specialization each).

    Parameters
    ----------
    vl, dvl, vr, dvr : ndarray (5,)
        The table's (z_t, phi_t, Y, Z, delta) of the left side at y_l = y - g/2 and of the right
        side at y_r = y + g/2, and their derivatives along y (:func:`side_gap`).
    y, g : float or complex
        Lateral displacement from the rails' centre and gauge change, m.
    z0, phi0 : float or complex
        Newton's start (the pair's pose at y), m and rad.
    out : ndarray (6,)
        Written: (z, phi, z_y, phi_y, z_g, phi_g), the pose (m, rad) and its partials along y and
        g; NaN if Newton did not converge in :data:`MAX_ITER` steps.
    """
    y_l, y_r = y - 0.5 * g, y + 0.5 * g
    z, phi = z0, phi0
    converged = False
    for _ in range(MAX_ITER):
        fl, jl_z, jl_p, gl = side_gap(1.0, z, phi, y_l, vl, dvl)
        fr, jr_z, jr_p, gr = side_gap(-1.0, z, phi, y_r, vr, dvr)
        det = jl_z * jr_p - jl_p * jr_z
        dz = (fl * jr_p - jl_p * fr) / det
        dp = (jl_z * fr - fl * jr_z) / det
        z, phi = z - dz, phi - dp
        if (dz.real * dz.real + 1e-2 * dp.real * dp.real) < TOL * TOL:
            converged = True
            break
    # one more step at the converged pose: its partials there (and the imaginary parts converged)
    fl, jl_z, jl_p, gl = side_gap(1.0, z, phi, y_l, vl, dvl)
    fr, jr_z, jr_p, gr = side_gap(-1.0, z, phi, y_r, vr, dvr)
    det = jl_z * jr_p - jl_p * jr_z
    out[0] = z - (fl * jr_p - jl_p * fr) / det
    out[1] = phi - (jl_z * fr - fl * jr_z) / det
    # (T17): J u_y = -F_ys, J u_g = (s / 2) F_ys
    out[2] = (-gl * jr_p + jl_p * gr) / det
    out[3] = (-jl_z * gr + gl * jr_z) / det
    out[4] = (0.5 * gl * jr_p + 0.5 * jl_p * gr) / det
    out[5] = (-0.5 * jl_z * gr - 0.5 * gl * jr_z) / det
    if not converged:
        for k in range(6):
            out[k] = math.nan


__all__ = ["MAX_ITER", "TOL", "side_gap", "widened_gauge_pose"]
