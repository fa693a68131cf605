"""A frame or the carbody as a floating chain of the moving vehicle frame (``docs/vehicle_model.md``,
section "The forest").

Six one-degree-of-freedom joints from the vehicle frame to the body, all at its CG:

=====  ============  ========  =====================================
link   joint         variable  mass, inertia
=====  ============  ========  =====================================
1      prismatic x   x         0 (origin: the body's reference CG)
2      prismatic y   y         0
3      prismatic z   z         0
4      revolute z    psi       0 (yaw)
5      revolute y'   chi       0 (pitch)
6      revolute x''  phi       m, diag(I_x, I_y, I_z)
=====  ============  ========  =====================================

so the body's orientation is R = R_z(psi) R_y(chi) R_x(phi) (eq. V1), the z-y'-x'' sequence of
the wheelset linkage (R_z(psi) R_x(phi)) with the pitch between. Coordinates a body does not
carry (the carbody's x, the textbook twin's x, z, chi) are locked at zero: their joints stay at
the reference and the equations are projected with the free columns of the identity only (eq. V3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from native_model.denoc import Chain, Link, forward_kinematics

#: Joint order of the floating chain.
JOINTS = ("x", "y", "z", "psi", "chi", "phi")
#: The chain's last link, which carries the mass and the force elements.
BODY_LINK = 5

_EX, _EY, _EZ = np.eye(3)


def floating_chain(name: str, mass: float, inertia, position) -> Chain:
    """The floating chain of one rigid body (table in the module docstring).

    Parameters
    ----------
    name : str
        Body name (``"b1"``, ``"c"``), for the link labels.
    mass : float
        kg.
    inertia : (I_x, I_y, I_z)
        Principal moments about the CG in body axes, kg m^2.
    position : array_like (3,)
        Reference CG in the vehicle frame, m.
    """
    return Chain((
        Link(f"{name}.x", "prismatic", _EX, origin=np.asarray(position, dtype=float)),
        Link(f"{name}.y", "prismatic", _EY),
        Link(f"{name}.z", "prismatic", _EZ),
        Link(f"{name}.psi", "revolute", _EZ),
        Link(f"{name}.chi", "revolute", _EY),
        Link(f"{name}.phi", "revolute", _EX, mass=mass, inertia=np.diag(inertia)),
    ))


def free_joints(coordinates) -> tuple[int, ...]:
    """Joint index of each of a body's coordinates (``railcore.vehicle_assembly.BODY_COORDINATES``
    names), in the body's coordinate order."""
    return tuple(JOINTS.index(c) for c in coordinates)


def selection(free: tuple[int, ...], dtype=float) -> np.ndarray:
    """S = d(theta)/dq (6 x n_free), the free columns of the identity (eq. V3)."""
    S = np.zeros((6, len(free)), dtype=dtype)
    S[list(free), range(len(free))] = 1.0
    return S


@dataclass(frozen=True)
class FloatingState:
    """Joint values, rates and the chain workspace of one rigid body at one instant."""

    theta: np.ndarray
    theta_dot: np.ndarray
    S: np.ndarray
    data: object


def floating_state(chain: Chain, free: tuple[int, ...], q, q_dot) -> FloatingState:
    """Forward kinematics of a floating chain at the body coordinates (q, q_dot) (m, rad; m/s, rad/s)."""
    q, q_dot = np.asarray(q), np.asarray(q_dot)
    dtype = np.result_type(q, q_dot, float)
    S = selection(free, dtype)
    theta, theta_dot = S @ q, S @ q_dot
    data = chain.create_data()
    forward_kinematics(chain, data, theta, theta_dot)
    return FloatingState(theta, theta_dot, S, data)


__all__ = ["BODY_LINK", "JOINTS", "FloatingState", "floating_chain", "floating_state", "free_joints", "selection"]
