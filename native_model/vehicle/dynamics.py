"""Forward dynamics of the vehicle with the wheelsets' normal loads (``docs/vehicle_model.md``,
"Native time simulation and nonlinear critical speed").

:func:`native_model.vehicle.equations_of_motion.accelerations` solves (V2) for linear creep,
where the creep forces do not depend on the normal loads. A saturating law
(Shen-Hedrick-Elkins, Johnson-Vermeulen) or load-dependent creep coefficients need them: they
are the contact constraint reactions of each wheelset's linkage, found as the suspended
wheelset's :func:`native_model.wheelset.equations_of_motion.dynamics` finds them, with the
vehicle's gravity and force-element wrenches on the wheelset's frame link in place of the
suspended wheelset's own loads.

Why the solve is per wheelset: the mass matrix is block diagonal (one block per body) and the
force elements depend on positions and velocities only, so a wheelset's accelerations and its
normal loads depend on its own contact forces and the element wrenches on it, not on any other
body's accelerations. For wheelset j, with the joint-space balance of its chain

    e_j = I (S q_ddot_j + S_dot q_dot_j) + h - N^T (w^g + sum_e w^e + w^C(N_j)),      (D1)

q_ddot_j = (S^T I S)^-1 S^T (N^T w - h - I S_dot q_dot) makes S^T e_j = 0, and the remainder
e_j is a combination of the contact constraint wrenches (the normal loads N_j = (N_l, N_r)
through the constraint Jacobian J_c), the torque holding the prescribed spin (s0) and the
reactions of locked coordinates (the textbook twin's x: the columns of S not kept):

    e_j = [J_c^T, s0, S_locked] lambda,   lambda = (N_l, N_r, T, R_locked)             (D2)

solved in least squares over the six joints (the norm of the remainder is the balance residual,
rounding level when the chain is consistent). With a saturating law w^C depends on N_j, so
(D1)-(D2) are iterated from N_j = W_j / 2 until N_j changes by less than ``tol`` relative (about
three passes warm-started along a run, up to ~10 from W_j / 2 at strongly saturated states); a
lifted wheel is clipped to zero load. Textbook kinematics keeps
W_j / 2 (its contact parameters are constant), as the suspended wheelset does.

Frames and the carbody carry no contact: their accelerations are one solve of their block.

Maxwell yaw dampers (``docs/vehicle_model.md``, "Yaw dampers", Y1-Y3) add their dashpot
elongations s to the state, [q; q_dot; s]: at the given s their wrenches join the force elements'
on the two bodies (:func:`native_model.vehicle.maxwell.add_damper_wrenches`, the function the
linearization differentiates), and :attr:`VehicleDynamics.s_dot` is (Y3)
(:func:`~native_model.vehicle.maxwell.damper_rates`). The dampers act on frames and carbody only,
so a wheelset's load iteration sees them through nothing but its own element wrenches.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from native_model.denoc import convective_inertia, generalized_forces, generalized_inertia
from native_model.vehicle.equations_of_motion import BodyState, body_state, element_sides, states
from native_model.vehicle.force_elements import element_wrenches, gravity_wrench
from native_model.vehicle.maxwell import add_damper_wrenches, damper_forces, damper_rates
from native_model.vehicle.model import VehicleModel
from native_model.vehicle.wheelset_linkage import linkage_on_track, rail_frame
from railcore.rail_velocity import MATERIAL, creep_velocity_code
from railcore.track_input import rail_pose, wheelset_arms, wheelset_distance
from native_model.wheelset.equations_of_motion import (
    contact_wrenches,
    convective_joint_acceleration,
    reaction_matrix,
)
from native_model.wheelset.mechanism import ROTOR_LINK

#: Default iteration budget and relative tolerance of the load fixed point. The fixed point
#: contracts by ~0.1 per pass at strongly saturated, yawed states (measured on the Manchester
#: bogie at 3 mm / 8 mrad), so the suspended wheelset's 8 passes would stop at ~1e-8; 20 reach
#: 1e-9 there, and a warm-started time step needs 2-3.
MAX_ITER = 20
TOL = 1e-9


@dataclass(frozen=True)
class VehicleDynamics:
    """The forward dynamics at one state.

    Attributes
    ----------
    q_ddot : ndarray (n_dof,)
        Accelerations in ``model.coordinates`` order, m/s^2 and rad/s^2.
    normal_loads : ndarray (n_wheelsets, 2)
        Normal loads (left, right) of each wheelset, front first, N.
    balance : ndarray (n_wheelsets,)
        Norm of the remainder of (D2) per wheelset, N (0 where the loads are not solved).
    iterations : ndarray (n_wheelsets,) of int
        Passes of the load fixed point per wheelset (1 where the loads are not iterated).
    converged : bool
        Every wheelset's loads changed by less than the tolerance on the last pass.
    s_dot : ndarray (n_dampers,)
        Rates of the yaw dampers' dashpot elongations (Y3), m/s, ``model.dampers`` order (empty
        without dampers).
    damper_force : ndarray (n_dampers,)
        Their axial forces on the frames, -k (d - s), N (:func:`~native_model.vehicle.maxwell.damper_forces`).
    """

    q_ddot: np.ndarray
    normal_loads: np.ndarray
    balance: np.ndarray
    iterations: np.ndarray
    converged: bool
    s_dot: np.ndarray = field(default_factory=lambda: np.zeros(0))
    damper_force: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: (n_wheelsets, 2): the lateral forces of the rails on the wheels (left, right) in the track
    #: plane, Y_left and Y_right, N, +y left (eq. T14; None unless the loads were solved)
    guiding: np.ndarray | None = None


def static_normal_loads(model: VehicleModel) -> np.ndarray:
    """W_j / 2 per wheel (n_wheelsets x 2), N: the loads the iteration starts from."""
    W = np.array([p.wheelset.case.wheelset.W for p in model.parts if p.is_wheelset])
    return np.column_stack([0.5 * W, 0.5 * W])


def loads_iterate(model: VehicleModel) -> bool:
    """Whether the normal loads are solved (a saturating or load-dependent contact law on
    linkage kinematics other than the textbook one)."""
    return model.forces.needs_normal_loads and model.assembly.kinematics != "textbook"


def _padded(part, q, q_dot):
    """The wheelset body's coordinates on the linkage's (x, y, psi), locked ones at zero."""
    q3, qd3 = np.zeros(3), np.zeros(3)
    q3[list(part.free)] = q
    qd3[list(part.free)] = q_dot
    return q3, qd3


def track_frames(model: VehicleModel, track, x: float, V: float, rate: float = 0.0) -> list:
    """The :class:`~native_model.vehicle.wheelset_linkage.RailFrame` under every wheelset (front
    first) when the vehicle reference has run ``x`` m along ``track`` (a
    :class:`railcore.track_input.TrackInput`) at speed V (m/s) and acceleration ``rate`` (m/s^2):
    wheelset j at s_j = s0 + x + (a_j - a_lead), eq. (T7)."""
    out = np.empty((4, 3))
    frames = []
    for arm in wheelset_arms(model.assembly):
        rail_pose(track.coef, track.grid, wheelset_distance(track, x, arm), out)
        frames.append(rail_frame(out, V, rate))
    return frames


def _track_states(model: VehicleModel, q, q_dot, V: float, frames, creep_velocity: int = MATERIAL,
                  gauge_pose: str = "pair"):
    """:func:`~native_model.vehicle.equations_of_motion.states` with every wheelset's linkage on
    its rails (:func:`~native_model.vehicle.wheelset_linkage.linkage_on_track`); the
    :class:`TrackLinkage` of each wheelset by part index."""
    sl = model.slices()
    sts, links, j = [], {}, 0
    for i, p in enumerate(model.parts):
        s = sl[p.body.name]
        if p.is_wheelset:
            tl = linkage_on_track(p.wheelset, p.free, q[s], q_dot[s], V, frames[j], creep_velocity, gauge_pose)
            sts.append(BodyState(tl.mechanism.data, tl.S, tl.mechanism))
            links[i] = tl
            j += 1
        else:
            sts.append(body_state(p, q[s], q_dot[s], V))
    return sts, links


def _non_contact_wrenches(model: VehicleModel, sts, s=None) -> list[np.ndarray]:
    """Link wrenches (n_links x 6) of gravity, every force element and every yaw damper (at its
    dashpot elongation ``s``, m) on each body."""
    wrenches = [gravity_wrench(p, model.g) for p in model.parts]
    for element in model.elements:
        (pl, stl), upper = element_sides(model, element, sts)
        w_l, w_u = element_wrenches(element, (pl, stl.data), None if upper is None else (upper[0], upper[1].data))
        wrenches[model.index(element.lower)][pl.link] += w_l
        if upper is not None:
            wrenches[model.index(element.upper)][upper[0].link] += w_u
    if model.dampers:
        wrenches = add_damper_wrenches(model, sts, s, wrenches)
    return wrenches


def dynamics(model: VehicleModel, q, q_dot, V: float, normal_loads=None, max_iter: int = MAX_ITER,
             tol: float = TOL, solve_loads: bool | None = None, s=None, track=None, x: float = 0.0,
             rate: float = 0.0, creep_velocity: str = "material", gauge_pose: str = "pair") -> VehicleDynamics:
    """Forward dynamics of (V2) with the wheelsets' normal loads (module docstring, D1-D2).

    Parameters
    ----------
    model : VehicleModel
        Any contact-force model: linear creep, saturation, load-dependent coefficients, the
        flange spring.
    q, q_dot : array_like (n_dof,)
        Vehicle coordinates (m, rad) and rates (m/s, rad/s), ``model.coordinates`` order.
    V : float
        Forward speed, m/s.
    normal_loads : array_like (n_wheelsets, 2), optional
        Start of the load fixed point, N (default W_j / 2; a time integrator may pass the last
        step's loads).
    max_iter : int
        Largest number of passes per wheelset.
    tol : float
        Stop when the loads change by at most ``tol`` times the largest load.
    solve_loads : bool, optional
        Solve (D2) for the loads. Default: when the creep law needs them (:func:`loads_iterate`).
        True with linear creep solves them once, for output (the accelerations do not use them);
        textbook kinematics always reports W_j / 2.
    s : array_like (n_dampers,), optional
        Dashpot elongations of the Maxwell yaw dampers, m, ``model.dampers`` order (default 0,
        the reference's).
    track : railcore.track_input.TrackInput, optional
        Irregular track: every wheelset's contact on its displaced rails (eqs. T8-T13 of
        ``docs/track_irregularities.md``). None: the nominal rails (the equations as before).
    x : float
        Distance run by the vehicle reference, m (with ``track``; T7).
    rate : float
        dV/dt, m/s^2 (with ``track``: the rails' rheonomic acceleration, T8).
    creep_velocity : {"material", "rail_geometry"}
        With ``track``: the rails' velocity the creepages are measured against (eq. T15 of
        ``docs/track_irregularities.md``): their material's -V e_x (default), or their moving
        shape's, the exact twin to first order.
    gauge_pose : {"pair", "per_side"}
        With a gauge change: the pair's pose at y_r with each contact at y_r -+ g/2 (default, the
        simplification T13), or the pose where both wheels touch their own rails (the exact twin,
        T16-T18; tabulated kinematics).

    Returns
    -------
    VehicleDynamics
        With the dampers' rates ``s_dot`` and forces; with the loads solved, the guiding forces.
    """
    q, q_dot = np.asarray(q, dtype=float), np.asarray(q_dot, dtype=float)
    s_d = None if s is None else np.asarray(s, dtype=float)  # (``s`` names each body's slice below)
    sl = model.slices()
    mode = creep_velocity_code(creep_velocity)
    if track is None:
        sts, links = states(model, q, q_dot, V), {}
    else:
        sts, links = _track_states(model, q, q_dot, V, track_frames(model, track, x, V, rate), mode, gauge_pose)
    wrenches = _non_contact_wrenches(model, sts, s_d)
    loads0 = static_normal_loads(model) if normal_loads is None else np.asarray(normal_loads, dtype=float)
    needs = model.forces.needs_normal_loads
    textbook = model.assembly.kinematics == "textbook"
    solve = loads_iterate(model) if solve_loads is None else (bool(solve_loads) and not textbook)
    n_w = loads0.shape[0]
    loads_out = static_normal_loads(model) if textbook else loads0.copy()
    balance, passes = np.zeros(n_w), np.ones(n_w, dtype=int)
    guiding = np.zeros((n_w, 2)) if solve else None
    tangential = np.zeros((2, 3))
    converged = True
    q_ddot = np.zeros_like(q)
    j = 0
    for i, p in enumerate(model.parts):
        s, st = sl[p.body.name], sts[i]
        I = generalized_inertia(p.chain, st.data)
        h = convective_inertia(p.chain, st.data)
        M = st.S.T @ I @ st.S
        if not p.is_wheelset:
            tau = generalized_forces(p.chain, st.data, wrenches[i])
            q_ddot[s] = np.linalg.solve(M, st.S.T @ (tau - h))
            continue
        wm, mech = p.wheelset, st.mechanism
        tl = links.get(i)
        contacts = lateral = None
        creep_st = mech
        if tl is None:
            sdot = convective_joint_acceleration(wm, *_padded(p, q[s], q_dot[s]), V)
        else:
            sdot, contacts, lateral, creep_st = tl.sdot, tl.contacts, tl.lateral, tl.creep
        loads = loads_out[j].copy()
        if solve:
            locked = [k for k in range(3) if k not in p.free]
            A = np.column_stack([reaction_matrix(wm, mech, contacts), mech.S[:, locked]])  # fixed during the passes
        for n in range(1, (max_iter if solve and needs else 1) + 1):
            w = contact_wrenches(wm, creep_st, V, loads if needs else None, out=wrenches[i].copy(), contacts=contacts,
                                 lateral=lateral, forces_out=tangential)
            tau = generalized_forces(p.chain, st.data, w)
            qdd = np.linalg.solve(M, st.S.T @ (tau - h - I @ sdot))
            if not solve:
                break
            e = I @ (st.S @ qdd + sdot) + h - tau
            sol, *_ = np.linalg.lstsq(A, e, rcond=None)
            balance[j] = float(np.linalg.norm(A @ sol - e))
            new = np.maximum(sol[:2], 0.0)  # a lifted wheel carries no load (and so no creep force)
            done = np.max(np.abs(new - loads)) <= tol * np.max(np.abs(sol[:2]))
            loads = new
            if done or not needs:  # linear creep: the loads do not feed back, one pass is exact
                break
        else:
            converged = False
        # q_ddot of the last pass belongs to the loads before the last update; they differ by
        # at most tol relative, and so do the creep forces
        q_ddot[s] = qdd
        loads_out[j], passes[j] = loads, n
        if solve:
            guiding[j] = guiding_forces(wm, mech, loads, tangential, contacts, tl)
        j += 1
    if not model.dampers:
        return VehicleDynamics(q_ddot, loads_out, balance, passes, converged, guiding=guiding)
    return VehicleDynamics(q_ddot, loads_out, balance, passes, converged, damper_rates(model, sts, s_d),
                           damper_forces(model, sts, s_d), guiding=guiding)


def guiding_forces(wm, mech, loads, tangential, contacts=None, link=None) -> np.ndarray:
    """Y_left, Y_right of one wheelset (N, +y left), eq. (T14): each wheel's rail force, its
    normal load along its contact normal plus its tangential force (``tangential``, 2 x 3, from
    :func:`~native_model.wheelset.equations_of_motion.contact_wrenches`), along the track plane's
    lateral axis R e_y (e_y on nominal rails)."""
    if contacts is None:
        contacts = wm.kinematics.contacts(_padded_theta(mech), mech.theta)
    e_lat = np.array([0.0, 1.0, 0.0]) if link is None else link.R[:, 1]
    return np.array([float((loads[k] * c.normal + tangential[k]) @ e_lat) for k, c in enumerate(contacts)])


def _padded_theta(mech):
    """(x, y, psi) of the chain's joints."""
    return np.array([mech.theta[0], mech.theta[1], mech.theta[3]])


def rail_forces(model: VehicleModel, q, q_dot, V: float, normal_loads) -> np.ndarray:
    """Total force of the rails on each wheelset (n_wheelsets x 3, vehicle axes), N.

    The normal loads along the two contact normals plus the creep forces (the rotor-link force
    of :func:`~native_model.wheelset.equations_of_motion.contact_wrenches`) plus the flange
    spring (frame link). For the vehicle's momentum balance and for output; the accelerations
    do not use it.
    """
    q, q_dot = np.asarray(q, dtype=float), np.asarray(q_dot, dtype=float)
    sl = model.slices()
    loads = np.asarray(normal_loads, dtype=float)
    out, j = [], 0
    for p in model.parts:
        if not p.is_wheelset:
            continue
        s = sl[p.body.name]
        mech = body_state(p, q[s], q_dot[s], V).mechanism
        wm = p.wheelset
        q3 = _padded(p, q[s], q_dot[s])[0]
        contacts = wm.kinematics.contacts(q3, mech.theta)
        f = sum(N * c.normal for N, c in zip(loads[j], contacts))
        w = contact_wrenches(wm, mech, V, loads[j] if wm.forces.needs_normal_loads else None)
        out.append(f + w[ROTOR_LINK, 3:] + w[p.link, 3:])
        j += 1
    return np.array(out)


__all__ = ["MAX_ITER", "TOL", "VehicleDynamics", "dynamics", "guiding_forces", "loads_iterate", "rail_forces",
           "static_normal_loads", "track_frames"]
