"""Rotations of the Exudyn rigid-body nodes (Tait-Bryan x-y-z angles, NodeRigidBodyRxyz), shared by
the wheelset's contact functions (:mod:`exudyn_models.wheelset`) and the contact on displaced rails
(:mod:`exudyn_models.track_contact`)."""

from __future__ import annotations

import math

import numpy as np

#: Reference Tait-Bryan angles of a wheelset node: axle = local z -> track y.
REF_ANGLES = np.array([-0.5 * math.pi, 0.0, 0.0])


def rotation_xyz(angles) -> np.ndarray:
    """Rotation matrix Rx(a0) Ry(a1) Rz(a2) of Tait-Bryan x-y-z angles (body -> track)."""
    a0, a1, a2 = angles
    c0, s0 = math.cos(a0), math.sin(a0)
    c1, s1 = math.cos(a1), math.sin(a1)
    c2, s2 = math.cos(a2), math.sin(a2)
    return np.array([
        [c1 * c2, -c1 * s2, s1],
        [s0 * s1 * c2 + c0 * s2, -s0 * s1 * s2 + c0 * c2, -s0 * c1],
        [-c0 * s1 * c2 + s0 * s2, c0 * s1 * s2 + s0 * c2, c0 * c1],
    ])


def angular_velocity_matrix(angles) -> np.ndarray:
    """G with omega = G angles_t, omega in TRACK axes: columns e_x, Rx e_y, Rx Ry e_z."""
    a0, a1, _ = angles
    c0, s0 = math.cos(a0), math.sin(a0)
    c1, s1 = math.cos(a1), math.sin(a1)
    return np.array([
        [1.0, 0.0, s1],
        [0.0, c0, -s0 * c1],
        [0.0, s0, c0 * c1],
    ])
