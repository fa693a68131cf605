"""The tabulated linkage on rails moved apart by a gauge change g: the exact twin of the gauge
simplification (``docs/track_irregularities.md``, "Gauge: the exact twin", eqs. T16-T18).

:class:`WidenedGaugeKinematics` wraps a wheelset's tabulated kinematics
(:class:`~native_model.wheelset.profile_kinematics.TabulatedProfileKinematics`) for one value of g: its dependent coordinates are the pose where both wheels touch their own
rails (:func:`railcore.gauge_pose.widened_gauge_pose`, T16), its coupling the partials along y of
that pose (T17), its contacts each side's table entry at y -+ g/2 moved back by +-g/2 (as the
simplification's, T13). :meth:`gauge_column` is the pose's partial along g, the rheonomic column
of the linkage (T18). Every method is complex-safe in y and g (the complex step of the convective
terms).
"""

from __future__ import annotations

import numpy as np

from native_model.wheelset.mechanism import INDEPENDENT, PHI, Y, Z, ContactKinematics
from railcore.errors import ModelError
from railcore.gauge_pose import widened_gauge_pose

#: (Y, Z, delta) of each side in the tabulated kinematics' quantities
_SIDE_KEYS = {1.0: ("Y_l", "Z_l", "delta_l"), -1.0: ("Y_r", "Z_r", "delta_r")}


class WidenedGaugeKinematics:
    """A tabulated linkage on rails ``g`` (m) wider than nominal, each g/2 outwards.

    Parameters
    ----------
    base : TabulatedProfileKinematics
        The wheelset's kinematics on its nominal rails.
    g : float or complex
        Gauge change, m.

    Raises
    ------
    railcore.errors.ModelError
        ``base`` is not tabulated (the cone kinematics keeps the gauge simplification).
    """

    name = "exact"
    source = "tables"

    def __init__(self, base, g):
        if not hasattr(base, "segments"):
            raise ModelError("gauge_pose='per_side' needs tabulated contact kinematics (real profiles); the cone "
                             "kinematics keeps gauge_pose='pair'")
        self.base, self.g = base, g

    def _side_values(self, y_s, s):
        b = self.base
        keys = ("z", "phi") + _SIDE_KEYS[s]
        return np.array([b._at(y_s, k) for k in keys]), np.array([b._at(y_s, k, 1) for k in keys])

    def pose(self, y):
        """(z, phi, z_y, phi_y, z_g, phi_g) at lateral displacement ``y`` (T16-T17).

        Raises
        ------
        ArithmeticError
            Newton did not converge.
        """
        b, g = self.base, self.g
        vl, dvl = self._side_values(y - 0.5 * g, 1.0)
        vr, dvr = self._side_values(y + 0.5 * g, -1.0)
        out = np.empty(6, dtype=np.result_type(y, g, vl, float))
        widened_gauge_pose(vl, dvl, vr, dvr, y, g, b._at(y, "z"), b._at(y, "phi"), out)
        if np.isnan(out[0]):
            raise ArithmeticError(f"the widened-gauge pose did not converge at y = {np.real(y):.6g} m, "
                                  f"g = {np.real(g):.6g} m")
        return tuple(out)

    def dependent(self, q):
        """(z, phi) where both wheels touch their rails (T16)."""
        z, phi = self.pose(q[1])[:2]
        return z, phi

    def coupling(self, q, theta, N_frame):
        """d(theta)/dq (T17): the pose's partials along y."""
        _, _, z_y, phi_y, _, _ = self.pose(q[1])
        S = np.zeros((6, 3), dtype=np.result_type(q, z_y, float))
        S[list(INDEPENDENT), [0, 1, 2]] = 1.0
        S[Z, 1], S[PHI, 1] = z_y, phi_y
        return S

    def gauge_column(self, q) -> np.ndarray:
        """d(theta)/dg (6,), the rheonomic column (T18)."""
        _, _, _, _, z_g, phi_g = self.pose(q[1])
        col = np.zeros(6, dtype=np.result_type(q, z_g, float))
        col[Z], col[PHI] = z_g, phi_g
        return col

    def contacts(self, q, theta):
        """Each wheel's contact on its own rail: its side of the table at y -+ g/2, moved back (T13)."""
        out = []
        for k, s in enumerate((1.0, -1.0)):
            q_s = np.array(q, dtype=np.result_type(q, self.g, float))
            th_s = np.array(theta, dtype=np.result_type(theta, self.g, float))
            q_s[1] = q_s[1] - 0.5 * s * self.g
            th_s[Y] = q_s[1]
            c = self.base.contacts(q_s, th_s)[k]
            out.append(ContactKinematics(c.point + np.array([0.0, 0.5 * s * self.g, 0.0]), c.t_x, c.t_y, c.normal,
                                         c.spin_normal))
        return tuple(out)


__all__ = ["WidenedGaugeKinematics"]
