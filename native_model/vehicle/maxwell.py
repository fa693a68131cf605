"""The Maxwell element (a yaw damper: dashpot c in series with spring k) in the DeNOC forest
(``docs/vehicle_model.md``, "Yaw dampers (Maxwell elements)", eqs. Y1-Y3).

A :class:`railcore.vehicle_assembly.MaxwellDamper` joins a point of its upper body (the carbody,
or the moving frame for a bogie's fixed body) to a point of its lower body (a bogie frame). The
points move as those of a spring-damper (:func:`native_model.vehicle.force_elements.attachment_motion`,
eq. V4: the arms r = R a turn with the bodies); the element acts along its fixed axis e (vehicle
x) only. With u the points' displacements from their reference positions,

    d = e . (u_l - u_u)                                     (elongation, m)           (Y1)
    f_l = -k (d - s) e,   f_u = -f_l,                        (law A2, N)
    w_l = [r_l x f_l; f_l],   w_u = [r_u x f_u; f_u]          (wrenches about the CGs)  (Y2)
    s_dot = k (d - s) / c                                    (dashpot elongation rate)  (Y3)

s, the dashpot's elongation (m), is one internal state per damper, ordered as
``model.dampers`` (the assembly's). The force and the rate are railcore's
(:func:`railcore.vehicle_assembly.maxwell_force`, :func:`~railcore.vehicle_assembly.maxwell_rate`);
this module only supplies the kinematics and the wrenches. The element carries no preload: in
the reference pose d = s = 0.

The time-domain code (state [q; q_dot; s], :func:`native_model.vehicle.dynamics.dynamics`)
calls :func:`add_damper_wrenches` to add every damper's wrenches to the per-body link wrenches
before the projection (as the spring-dampers' are added), :func:`damper_rates` for s_dot and
:func:`damper_forces` for the output (the axial force on the lower body, N); the linearization
calls the same element functions. :func:`steady_states` is the s at which every dashpot is at
rest (s = d, no force): the initial dashpot state of a run.
"""

from __future__ import annotations

import numpy as np

from native_model.vehicle.force_elements import attachment_motion
from railcore.geometry.cone_knife_edge import cross3
from railcore.vehicle_assembly import MaxwellDamper, maxwell_force, maxwell_rate


def damper_elongation(damper: MaxwellDamper, lower, upper):
    """Elongation d (m) of ``damper`` (Y1) and the current arms r_l, r_u (m, vehicle axes).

    Parameters
    ----------
    lower, upper : (BodyPart, ChainData) or None
        The two bodies after forward kinematics; ``upper`` None for the moving frame (a fixed
        point: u_u = 0, no arm).

    Returns
    -------
    d : float or complex
    arm_lower : ndarray (3,)
    arm_upper : ndarray (3,) or None
    """
    arm_l, u_l, _ = attachment_motion(*lower, damper.arm_lower)
    if upper is None:
        return damper.axis @ u_l, arm_l, None
    arm_u, u_u, _ = attachment_motion(*upper, damper.arm_upper)
    return damper.axis @ (u_l - u_u), arm_l, arm_u


def damper_wrenches(damper: MaxwellDamper, lower, upper, s):
    """Wrenches (Y2) of ``damper`` on its lower and upper carrying links, 6-vectors [moment about
    the CG (N m); force (N)], at dashpot elongation ``s`` (m).

    Returns
    -------
    w_lower : ndarray (6,)
    w_upper : ndarray (6,) or None
        None when ``upper`` is None (the moving frame takes no wrench).
    """
    d, arm_l, arm_u = damper_elongation(damper, lower, upper)
    f = maxwell_force(damper, d, s)
    w_l = np.concatenate([cross3(arm_l, f), f])
    if upper is None:
        return w_l, None
    return w_l, np.concatenate([cross3(arm_u, -f), -f])


def damper_rate(damper: MaxwellDamper, lower, upper, s):
    """s_dot (m/s) of ``damper`` (Y3) at dashpot elongation ``s`` (m)."""
    d, _, _ = damper_elongation(damper, lower, upper)
    return maxwell_rate(damper, d, s)


def damper_sides(model, damper: MaxwellDamper, states):
    """((lower part, its ChainData), (upper part, its ChainData) or None) from the per-body
    states ``states`` (anything with ``.data``, in ``model.parts`` order)."""
    lower = (model.part(damper.lower), states[model.index(damper.lower)].data)
    if damper.upper is None:
        return lower, None
    return lower, (model.part(damper.upper), states[model.index(damper.upper)].data)


def _check_states(model, s):
    m = len(model.dampers)
    if s is None:
        return np.zeros(m)
    s = np.asarray(s)
    if s.shape != (m,):
        raise ValueError(f"{model.name}: expected {m} damper states (one per yaw damper, m), got shape {s.shape}")
    return s


def add_damper_wrenches(model, states, s, wrenches) -> list:
    """Add every damper's wrenches (Y2) to the per-body link wrenches (n_links x 6 arrays, in
    ``model.parts`` order) and return the list (arrays replaced, not modified in place, so that
    a complex ``s`` may be added to real arrays).

    Parameters
    ----------
    model : native_model.vehicle.model.VehicleModel
    states : sequence of BodyState
        Every body's chain at the current (q, q_dot).
    s : array_like (n_dampers,) or None
        Dashpot elongations (m); None: all zero (the reference).
    wrenches : list of ndarray
    """
    s = _check_states(model, s)
    wrenches = list(wrenches)
    for i, damper in enumerate(model.dampers):
        lower, upper = damper_sides(model, damper, states)
        w_l, w_u = damper_wrenches(damper, lower, upper, s[i])
        for side, w in ((lower, w_l), (upper, w_u)):
            if side is None:
                continue
            part = side[0]
            k = model.index(part.body.name)
            links = np.zeros((part.chain.n, 6), dtype=np.result_type(w, wrenches[k]))
            links[part.link] = w
            wrenches[k] = wrenches[k] + links
    return wrenches


def damper_rates(model, states, s) -> np.ndarray:
    """s_dot (m/s) of every damper (Y3), ``model.dampers`` order; arguments as
    :func:`add_damper_wrenches`."""
    s = _check_states(model, s)
    rates = [damper_rate(d, *damper_sides(model, d, states), s[i]) for i, d in enumerate(model.dampers)]
    return np.array(rates, dtype=np.result_type(s, float, *rates))


def damper_elongations(model, states) -> np.ndarray:
    """d (m) of every damper (Y1), ``model.dampers`` order, at the per-body states ``states``."""
    return np.array([damper_elongation(d, *damper_sides(model, d, states))[0] for d in model.dampers], dtype=float)


def damper_forces(model, states, s) -> np.ndarray:
    """Axial force e . f_l = -k (d - s) of every damper on its lower body (the frame), N (A2);
    positive pushes the frame's point along +e (vehicle x). Arguments as :func:`add_damper_wrenches`."""
    s = _check_states(model, s)
    d = damper_elongations(model, states)
    return np.array([damper.axis @ maxwell_force(damper, d[i], s[i]) for i, damper in enumerate(model.dampers)],
                    dtype=float)


def steady_states(model, states) -> np.ndarray:
    """The dashpot elongations s = d (m) at which every damper carries no force and its dashpot is
    at rest (s_dot = 0 in Y3): the initial state of a run started at rest."""
    return damper_elongations(model, states)


__all__ = ["add_damper_wrenches", "damper_elongation", "damper_elongations", "damper_forces", "damper_rate",
           "damper_rates", "damper_sides", "damper_wrenches", "steady_states"]
