"""Equations of motion of the vehicle: the DeNOC equations of every chain of the forest, coupled
by the force-element wrenches (``docs/vehicle_model.md``, eq. V2).

For body b with chain joint values theta_b(q_b), coupling S_b = d(theta_b)/dq_b (the linkage's
for a wheelset, free identity columns for a floating chain), generalized inertia I_b,
convective term h_b and the DeNOC matrix N_b,

    r_b = S_b^T [ I_b (S_b q_ddot_b + S_dot_b q_dot_b) + h_b
                  - N_b^T (w_b^g + w_b^C + sum_e w_b^e) ] = 0,                       (V2)

w^g gravity (V6), w^C the rails' wrenches of a wheelset
(:func:`native_model.wheelset.equations_of_motion.contact_wrenches`), w^e the wrenches (V5) of
every force element e attached to b. N^T w is linear in w, so r_b is the sum of an *inertia*
part (inertia and gravity, body b only), a *contact* part (wheelset b only) and one part per
force element (its two bodies only): :func:`body_residual`, :func:`contact_residual` and
:func:`element_residual`, the pieces :mod:`.linearization` differentiates one by one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from native_model.denoc import convective_inertia, generalized_forces, generalized_inertia
from native_model.vehicle.floating_chain import floating_state
from native_model.vehicle.force_elements import element_wrenches, gravity_wrench
from native_model.vehicle.maxwell import add_damper_wrenches, damper_wrenches
from native_model.vehicle.model import BodyPart, VehicleModel
from native_model.vehicle.wheelset_linkage import linkage_state
from native_model.wheelset.equations_of_motion import contact_wrenches, convective_joint_acceleration
from railcore.errors import ModelError


@dataclass(frozen=True)
class BodyState:
    """One body's chain at one instant: the workspace after forward kinematics with rates, the
    coupling S restricted to the body's coordinates and, for a wheelset, the linkage state."""

    data: object
    S: np.ndarray
    mechanism: object = None  #: MechanismState (wheelsets)


def body_state(part: BodyPart, q, q_dot, V: float) -> BodyState:
    """The chain of ``part`` at its coordinates (q, q_dot) (m, rad; m/s, rad/s) and speed V (m/s)."""
    if part.is_wheelset:
        st, S = linkage_state(part.wheelset, part.free, q, q_dot, V)
        return BodyState(st.data, S, st)
    st = floating_state(part.chain, part.free, q, q_dot)
    return BodyState(st.data, st.S)


def project(part: BodyPart, state: BodyState, wrenches) -> np.ndarray:
    """S^T N^T w: link wrenches as generalized forces on the body's coordinates (N, N m)."""
    return state.S.T @ generalized_forces(part.chain, state.data, wrenches)


def body_residual(model: VehicleModel, part: BodyPart, state: BodyState, q_ddot, sdot_qdot=None) -> np.ndarray:
    """Inertia and gravity part of (V2): S^T (I (S q_ddot + S_dot q_dot) + h - N^T w^g)."""
    theta_ddot = state.S @ np.asarray(q_ddot)
    if sdot_qdot is not None:
        theta_ddot = theta_ddot + sdot_qdot
    I = generalized_inertia(part.chain, state.data)
    h = convective_inertia(part.chain, state.data)
    dtype = np.result_type(state.data.dtype, float)
    return state.S.T @ (I @ theta_ddot + h) - project(part, state, gravity_wrench(part, model.g, dtype))


def contact_residual(part: BodyPart, state: BodyState, V: float) -> np.ndarray:
    """Contact part of (V2) of a wheelset: -S^T N^T w^C (creep, flange)."""
    return -project(part, state, contact_wrenches(part.wheelset, state.mechanism, V))


def element_residual(model: VehicleModel, e: int, lower, upper):
    """Part of (V2) of force element ``e``: -S^T N^T w^e on its lower and upper body.

    Parameters
    ----------
    lower, upper : (BodyPart, BodyState) or None
        ``upper`` None: the moving frame.

    Returns
    -------
    r_lower : ndarray
    r_upper : ndarray or None
    """
    element = model.elements[e]
    w_l, w_u = element_wrenches(element, (lower[0], lower[1].data),
                                None if upper is None else (upper[0], upper[1].data))
    return _pair_residual(lower, upper, w_l, w_u)


def damper_residual(model: VehicleModel, i: int, lower, upper, s):
    """Part of (V2) of Maxwell damper ``i`` at dashpot elongation ``s`` (m): -S^T N^T w of its
    wrenches (:func:`native_model.vehicle.maxwell.damper_wrenches`); ``lower``, ``upper`` and the
    result as in :func:`element_residual`."""
    w_l, w_u = damper_wrenches(model.dampers[i], (lower[0], lower[1].data),
                               None if upper is None else (upper[0], upper[1].data), s)
    return _pair_residual(lower, upper, w_l, w_u)


def _pair_residual(lower, upper, w_l, w_u):
    """-S^T N^T w of a two-body element's wrenches on each of its (part, state) sides (None: the
    moving frame, no residual)."""
    out = []
    for side, w in ((lower, w_l), (upper, w_u)):
        out.append(None if side is None else -project(side[0], side[1], _on_link(side[0], w)))
    return out[0], out[1]


def states(model: VehicleModel, q, q_dot, V: float) -> list[BodyState]:
    """:func:`body_state` of every body at the vehicle coordinates (q, q_dot)."""
    sl = model.slices()
    q, q_dot = np.asarray(q), np.asarray(q_dot)
    return [body_state(p, q[sl[p.body.name]], q_dot[sl[p.body.name]], V) for p in model.parts]


def element_sides(model: VehicleModel, element, sts):
    """((lower part, state), (upper part, state) or None) of ``element`` from the states ``sts``."""
    lower = (model.part(element.lower), sts[model.index(element.lower)])
    upper = None if element.upper is None else (model.part(element.upper), sts[model.index(element.upper)])
    return lower, upper


def residual(model: VehicleModel, q, q_dot, q_ddot, V: float, convective: bool = False, s=None) -> np.ndarray:
    """Left-hand side of (V2) for every body, in the vehicle coordinate order; zero on a solution.

    Parameters
    ----------
    q, q_dot, q_ddot : array_like (n_dof,)
        Vehicle coordinates (``model.coordinates``; m and rad) and their rates.
    V : float
        Forward speed, m/s.
    convective : bool
        Include the wheelsets' S_dot q_dot (quadratic in q_dot; a linearization about q_dot = 0
        may leave it out, as the suspended wheelset's does).
    s : array_like (n_dampers,), optional
        Dashpot elongations of the Maxwell yaw dampers (``model.dampers`` order), m. Default 0
        (the reference pose's; their rates are :func:`native_model.vehicle.maxwell.damper_rates`).
    """
    sl = model.slices()
    q, q_dot, q_ddot = np.asarray(q), np.asarray(q_dot), np.asarray(q_ddot)
    sts = states(model, q, q_dot, V)
    dtype = np.result_type(q, q_dot, q_ddot, float) if s is None else np.result_type(q, q_dot, q_ddot, s, float)
    # one wrench array per chain, all forces summed before the one projection per body
    wrenches = [gravity_wrench(p, model.g, dtype) for p in model.parts]
    for i, p in enumerate(model.parts):
        if p.is_wheelset:
            wrenches[i] = contact_wrenches(p.wheelset, sts[i].mechanism, V, out=wrenches[i].astype(
                np.result_type(dtype, sts[i].data.dtype)))
    for element in model.elements:
        (pl, stl), upper = element_sides(model, element, sts)
        w_l, w_u = element_wrenches(element, (pl, stl.data), None if upper is None else (upper[0], upper[1].data))
        i = model.index(element.lower)
        wrenches[i] = wrenches[i] + _on_link(pl, w_l)
        if upper is not None:
            k = model.index(element.upper)
            wrenches[k] = wrenches[k] + _on_link(upper[0], w_u)
    if model.dampers:
        wrenches = add_damper_wrenches(model, sts, s, wrenches)
    r = np.zeros(model.n_dof, dtype=np.result_type(dtype, *(s.data.dtype for s in sts)))
    for i, p in enumerate(model.parts):
        name = p.body.name
        st = sts[i]
        theta_ddot = st.S @ q_ddot[sl[name]]
        if convective and p.is_wheelset:
            theta_ddot = theta_ddot + _sdot(p, q[sl[name]], q_dot[sl[name]], V)
        I = generalized_inertia(p.chain, st.data)
        h = convective_inertia(p.chain, st.data)
        r[sl[name]] = st.S.T @ (I @ theta_ddot + h - generalized_forces(p.chain, st.data, wrenches[i]))
    return r


def _on_link(part: BodyPart, w) -> np.ndarray:
    links = np.zeros((part.chain.n, 6), dtype=w.dtype)
    links[part.link] = w
    return links


def _sdot(part: BodyPart, q, q_dot, V: float) -> np.ndarray:
    q3, qd3 = np.zeros(3), np.zeros(3)
    q3[list(part.free)] = q
    qd3[list(part.free)] = q_dot
    return convective_joint_acceleration(part.wheelset, q3, qd3, V)


def accelerations(model: VehicleModel, q, q_dot, V: float, s=None) -> np.ndarray:
    """q_ddot of (V2) at (q, q_dot) and speed V (m/s): one solve per body, the mass matrix being
    block diagonal (M_b = S_b^T I_b S_b).

    ``s``: the yaw dampers' dashpot elongations (m, ``model.dampers`` order; default 0). Their
    rates, the rest of the state derivative, are :func:`native_model.vehicle.maxwell.damper_rates`.

    Linear creep only: a saturating law needs the wheelsets' normal loads (the contact
    reactions, as :func:`native_model.wheelset.equations_of_motion.dynamics` solves them), which
    the vehicle model does not solve yet.
    """
    if model.forces.needs_normal_loads:
        raise ModelError(f"{model.name}: the vehicle's accelerations are for linear creep; {model.forces!r} needs "
                         "the wheelsets' normal loads, which the vehicle model does not solve yet")
    q, q_dot = np.asarray(q, dtype=float), np.asarray(q_dot, dtype=float)
    r0 = residual(model, q, q_dot, np.zeros_like(q), V, convective=True,
                  s=None if s is None else np.asarray(s, dtype=float))
    sl = model.slices()
    q_ddot = np.zeros_like(q)
    for p, st in zip(model.parts, states(model, q, q_dot, V)):
        s = sl[p.body.name]
        M = st.S.T @ generalized_inertia(p.chain, st.data) @ st.S
        q_ddot[s] = np.linalg.solve(M, -r0[s])
    return q_ddot


__all__ = ["BodyState", "accelerations", "body_residual", "body_state", "contact_residual", "damper_residual",
           "element_residual", "project", "residual", "states"]
