"""Independent references for the rigid wheelset on a widened gauge (``docs/track_irregularities.md``,
"Gauge: the exact twin"): the pose (z, phi) where both wheels touch their own rails, moved apart by
g (each g/2 out), by two laws other than the native model's:

- :func:`table_gaps`: the Exudyn per-side table law (``exudyn_models.track_contact``: each
  wheel's gap T1 from the pair's table at y -+ g/2);
- :func:`exact_gaps`: the exact 3-D per-side contact (``exudyn_models.pose_contact``: each
  wheel's least gap against its own rail at y -+ g/2, no table);

each solved for zero gaps by :func:`zero_gap_pose`. The test of the native twin
(``tests/test_native_track_gauge.py``) and ``benchmarks/track_gauge_exact.py`` both use them.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

Gaps = Callable[[float, float], np.ndarray]


def table_gaps(wheelset, y: float, g: float, V: float) -> Gaps:
    """(z, phi) -> both wheels' gaps (m) of the Exudyn per-side table law for ``wheelset`` (an
    ``exudyn_models.vehicle`` wheelset, e.g. ``build_vehicle(case, V).wheelsets[0]``) at lateral
    position ``y`` (m) on rails ``g`` (m) wider, at speed ``V`` (m/s); z is the centre's height in
    the table's frame (z_ref at the nominal rest)."""
    from exudyn_models.track_contact import RailPose, track_contact_sides

    z_ref = wheelset.setup.z_ref
    q_t = np.zeros(6)
    q_t[5] = V / wheelset.setup.rolling_radius
    rails = RailPose(g=g, V=V)

    def gaps(z: float, phi: float) -> np.ndarray:
        q = np.array([0.0, y, z - z_ref, phi, 0.0, 0.0])
        (left, right), _, _ = track_contact_sides(wheelset._sides_of, q, q_t, z_ref, rails)
        return np.array([left.gap, right.gap])

    return gaps


def exact_gaps(contact, y: float, g: float) -> Gaps:
    """(z, phi) -> both wheels' least gaps (m) against their own rails from the exact 3-D contact
    ``contact`` (an ``exudyn_models.pose_contact.PoseProfileContact`` of the wheelset's case: its
    profiles, no table), each rail g/2 out, as :func:`table_gaps`."""
    geometry = contact.geometry

    def gaps(z: float, phi: float) -> np.ndarray:
        out = []
        for s in (1, -1):
            side = geometry.side(s, y - s * 0.5 * g, phi, 0.0)
            out.append(math.cos(side.delta) * (z + side.gap_vertical))
        return np.array(out)

    return gaps


def zero_gap_pose(gaps: Gaps, z0: float, phi0: float, tol: float, h: float = 1e-8,
                  max_iter: int = 40) -> np.ndarray:
    """(z, phi) with both ``gaps`` within ``tol`` (m) of zero, by Newton from (z0, phi0) with a
    central-difference Jacobian (step ``h``).

    Raises
    ------
    RuntimeError
        Not converged in ``max_iter`` steps.
    """
    u = np.array([z0, phi0])
    for _ in range(max_iter):
        f = gaps(*u)
        if np.max(np.abs(f)) < tol:
            return u
        J = np.column_stack([(gaps(u[0] + h, u[1]) - gaps(u[0] - h, u[1])) / (2 * h),
                             (gaps(u[0], u[1] + h) - gaps(u[0], u[1] - h)) / (2 * h)])
        u = u - np.linalg.solve(J, f)
    raise RuntimeError("Newton did not converge")


__all__ = ["exact_gaps", "table_gaps", "zero_gap_pose"]
