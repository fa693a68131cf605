"""A vehicle's wheelset: the suspended wheelset's linkage chain as a sub-assembly
(``docs/vehicle_model.md``, section "The forest").

Each wheelset of a vehicle is the chain of :mod:`native_model.wheelset.mechanism` with its own
contact kinematics (textbook or exact cone, or the tabulated real-profile linkage), built by
:func:`native_model.wheelset.equations_of_motion.wheelset_model` from the wheelset's own
:class:`~railcore.parameters.Wheelset` and creep coefficients (left and right,
``Vehicle.creep[j]``). Of that model the vehicle keeps the chain, the kinematics and the rails'
wrenches (:func:`~native_model.wheelset.equations_of_motion.contact_wrenches`); the suspended
wheelset's own loads (axle load, primary springs to the moving frame) are replaced by gravity
and the vehicle's force elements on the frame link (the axleboxes).

The chain sits in the wheelset's own frame, the vehicle frame shifted to x = x_j: the force
elements see only displacements from the reference pose, which the shift does not change.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from native_model.wheelset.equations_of_motion import MechanismState, WheelsetModel, mechanism_state, wheelset_model
from native_model.wheelset.mechanism import COORDINATES
from railcore.parameters import PrimarySuspension, SpeedRange, SuspendedWheelsetCase
from railcore.vehicle import Vehicle


def wheelset_submodel(vehicle: Vehicle, j: int, kinematics: str, forces, speed: SpeedRange | None,
                      name: str) -> WheelsetModel:
    """The linkage sub-assembly of wheelset ``w<j>`` (1 = front).

    It is the suspended wheelset this wheelset would be on its own left axlebox's primary
    suspension from a fixed frame; the vehicle uses its chain, kinematics, centred height z_ref,
    rolling radius and contact wrenches only. The creep coefficients are the vehicle's, per
    contact.
    """
    w = vehicle.wheelset(j)
    creep = vehicle.creep[j - 1]
    p = vehicle.primary_of(j, "left")
    primary = PrimarySuspension(k_x_p=p.k_x_p, k_y_p=p.k_y_p, c_x_p=p.c_x_p, c_y_p=p.c_y_p, d_p=abs(p.y),
                                k_z_p=p.k_z_p, c_z_p=p.c_z_p)
    case = SuspendedWheelsetCase(name=f"{name}.w{j}", wheelset=w, creep=creep.left, primary=primary,
                                 speed=speed or SpeedRange(1.0, 2.0), kinematics=kinematics)
    model = wheelset_model(case, forces)
    return replace(model, side_creep=(creep.left.coefficients, creep.right.coefficients))


def free_coordinates(coordinates) -> tuple[int, ...]:
    """Index into the linkage's (x, y, psi) of each of the wheelset body's coordinates."""
    return tuple(COORDINATES.index(c) for c in coordinates)


def linkage_state(model: WheelsetModel, free: tuple[int, ...], q, q_dot, V: float) -> tuple[MechanismState, np.ndarray]:
    """The linkage at the wheelset body's coordinates (locked ones at zero), and its S restricted
    to the free columns (6 x n_free, eq. V3).

    Parameters
    ----------
    q, q_dot : array_like (n_free,)
        m, rad and m/s, rad/s, in the body's coordinate order.
    V : float
        Speed, m/s (the prescribed spin V / r_c).
    """
    q, q_dot = np.asarray(q), np.asarray(q_dot)
    dtype = np.result_type(q, q_dot, float)
    q3, qd3 = np.zeros(3, dtype=dtype), np.zeros(3, dtype=dtype)
    q3[list(free)] = q
    qd3[list(free)] = q_dot
    st = mechanism_state(model, q3, qd3, V)
    return st, st.S[:, list(free)]


__all__ = ["free_coordinates", "linkage_state", "wheelset_submodel"]
