"""The contact state of one wheel, as every Exudyn contact law returns it.

The cone-on-knife-edge law (:func:`exudyn_models.wheelset.contact_wrench`), the tabulated profile
contact (:mod:`exudyn_models.profile_contact`) and the contact from the body's full pose
(:mod:`exudyn_models.pose_contact`) all give one :class:`WheelContact` per wheel; the model
(:mod:`exudyn_models.wheelset`) sums their forces and moments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WheelContact:
    """Contact state of one wheel (track axes, SI)."""

    side: int
    gap: float
    point: np.ndarray
    normal: np.ndarray
    normal_force: float
    xi_x: float
    xi_y: float
    phi_sp: float
    F_x: float
    F_y: float
    M_z: float
    force: np.ndarray       # total force of the rail on the wheel, applied at point
    moment: np.ndarray      # total moment about the centre G (r x force + M_z n)
    creep_point: np.ndarray | None = None  # where the creep forces act, if not at point (tables, T2)


__all__ = ["WheelContact"]
