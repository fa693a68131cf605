"""The instantaneous linkage of a wheelset on curved wheel and rail profiles.

The contact geometry comes from the formulation-neutral 2-D contact tables
(:func:`railcore.geometry.profile_contact.contact_table`): for each lateral
displacement y the two contact points (Y_s, Z_s), the contact angles delta_s, the
roll phi and the centre height z. The contact normals and the two contact
points form the **contact triangle**; its apex, the intersection of the
normals, is the instantaneous roll centre R(y), and the virtual links follow
from it (``docs/linkage.md``, eq. L1; thesis part 2):

    phi_y = 1 / (z_R - z_G),      z_y = (y_G - y_R) phi_y            (P1)

(rotation about R with rate phi': v_G = phi' e_x x (G - R)). Unlike the cone on
knife edges, R and the link lengths change as the wheelset hunts.

Assumptions, stated: the tables are 2-D (no yaw in the contact search), so yaw
does not change z or phi (the yaw gravitational stiffness W z_psipsi of the
exact 3-D geometry is absent: -W a gamma (1 - r0 gamma / a) for cones, a few
tenths of a per cent of the yaw stiffness of the built-in cases). Yaw does move
the contact points along the rail, to first order in psi (eq. P2):

    x_C,s = x_G - s (s (Y_s - y_G) - r_s tan delta_w,s) psi,

the rigid rotation of the lateral arm less the shift of the contact along a
yawed tread (r tan delta for a cone, exact to first order there); through the
spin this changes the lateral creepage by O(a sin(delta) / r0), 8 % of the
yaw coupling for gamma = 0.05, so it is kept. The contact frame has t_x = e_x
along the rail and the normal n_s = (0, -s sin delta_s, cos delta_s) in the
track frame. The tables are interpolated by cubic splines on each interval
between two contact jumps, so a jump stays a discontinuity (of the contact
point, delta and R; z and phi stay continuous): nothing is smoothed across it.
The interpolation is evaluated from the spline coefficients so that complex y
(complex-step linearization) goes through.
"""

from __future__ import annotations

import weakref

import numpy as np

from native_model.wheelset.mechanism import INDEPENDENT, PHI, PSI, Y, Z, ContactKinematics
from railcore.errors import ContactTableRangeError
from railcore.geometry.profile_contact import refined_contact_table
from railcore.geometry.table_splines import TableSegment, piecewise_splines, segment_of

_QUANTITIES = ("z", "phi", "delta_l", "delta_r", "Y_l", "Z_l", "Y_r", "Z_r", "r_l", "r_r",
               "delta_wheel_l", "delta_wheel_r")
_INDEX = {k: i for i, k in enumerate(_QUANTITIES)}
#: id(table) -> (weak reference to the table, its segments): the splines are built once per table
_SEGMENTS: dict = {}


class TabulatedProfileKinematics:
    """Linkage kinematics from a railcore contact table (curved profiles).

    Parameters
    ----------
    table : railcore.geometry.profile_contact.ContactTable
        Contact geometry against y; its ``jumps`` split the interpolation.
    """

    name = "exact"  # exact rigid 2-D contact geometry (tabulated); used for the model's labels
    source = "tables"

    def __init__(self, table):
        self.table = table
        y = np.asarray(table.y)
        # one table's splines serve every wheelset that runs on it (a car's four: 4 x 12 ms otherwise)
        hit = _SEGMENTS.get(id(table))
        if hit is None or hit[0]() is not table:
            hit = _SEGMENTS[id(table)] = (weakref.ref(table), piecewise_splines(
                table, np.column_stack([np.asarray(getattr(table, k)) for k in _QUANTITIES])))
        self.segments = hit[1]
        self.y_min, self.y_max = float(y[0]), float(y[-1])
        # one evaluation of the equations asks for the same y a dozen times (z, phi, the contact
        # triangle, both contacts): the last few (y, nu) are remembered; a pure memo
        self._memo: dict = {}

    def _segment(self, y) -> TableSegment:
        yr = float(np.real(y))
        if not (self.y_min <= yr <= self.y_max):
            raise ContactTableRangeError(f"lateral displacement y = {yr:.6g} m is outside the contact table "
                             f"[{self.y_min:.6g}, {self.y_max:.6g}] m")
        return segment_of(self.segments, y)

    def _values(self, y, nu):
        # the type is part of the key: a complex step along a zero rate asks for y + 0j, which
        # equals (and hashes as) the real y, and must not be answered with the real entry's values
        # or leave its complex ones for a real evaluation
        key = (y, nu, type(y))
        hit = self._memo.get(key)
        if hit is None:
            if len(self._memo) > 8:
                self._memo.clear()
            hit = self._memo[key] = self._segment(y).values(y, nu)
        return hit

    def _at(self, y, key, nu=0):
        return self._values(y, nu)[_INDEX[key]]

    def dependent(self, q):
        """(z, phi) at the lateral displacement q[1] (tabulated, independent of yaw)."""
        y = q[1]
        return self._at(y, "z"), self._at(y, "phi")

    def roll_centre(self, y):
        """Apex of the contact triangle (y_R, z_R), m (eq. L1)."""
        pts, nrm = [], []
        for side, suffix in ((1.0, "l"), (-1.0, "r")):
            d = self._at(y, f"delta_{suffix}")
            pts.append(np.array([self._at(y, f"Y_{suffix}"), self._at(y, f"Z_{suffix}")]))
            nrm.append(np.array([-side * np.sin(d), np.cos(d)]))
        # p_l + s n_l = p_r + t n_r, solved by Cramer's rule (complex-step safe)
        (a, b), (c, e) = (nrm[0][0], -nrm[1][0]), (nrm[0][1], -nrm[1][1])
        rhs = pts[1] - pts[0]
        s = (rhs[0] * e - b * rhs[1]) / (a * e - b * c)
        return pts[0] + s * nrm[0]

    def coupling(self, q, theta, N_frame):
        """d(theta)/dq from the instantaneous rotation about the contact-triangle apex (P1)."""
        y = q[1]
        R = self.roll_centre(y)
        z_G = theta[Z]
        dtype = np.result_type(q, R, float)
        S = np.zeros((6, 3), dtype=dtype)
        S[list(INDEPENDENT), [0, 1, 2]] = 1.0
        phi_y = 1.0 / (R[1] - z_G)
        S[PHI, 1] = phi_y
        S[Z, 1] = (theta[Y] - R[0]) * phi_y
        return S

    def contacts(self, q, theta):
        """Contact kinematics (left, right): points and frames from the table."""
        y = q[1]
        out = []
        for side, suffix in ((1.0, "l"), (-1.0, "r")):
            d = self._at(y, f"delta_{suffix}")
            n = np.array([0.0 * d, -side * np.sin(d), np.cos(d)])
            Y_c = self._at(y, f"Y_{suffix}")
            arm = side * (Y_c - theta[Y]) - self._at(y, f"r_{suffix}") * np.tan(self._at(y, f"delta_wheel_{suffix}"))
            point = np.array([theta[0] - side * arm * theta[PSI], Y_c, self._at(y, f"Z_{suffix}")])  # (P2)
            t_x = np.array([1.0, 0.0, 0.0]) + 0.0 * n
            t_y = np.array([0.0 * d, np.cos(d), side * np.sin(d)])  # n x t_x
            out.append(ContactKinematics(point, t_x, t_y, n, n))
        return tuple(out)


__all__ = ["ContactTableRangeError", "TabulatedProfileKinematics", "refined_contact_table"]
