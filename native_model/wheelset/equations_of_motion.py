"""Equations of motion of the suspended wheelset by DeNOC on its linkage mechanism.

With the joint values theta(q) and rates theta_dot = S(q) q_dot + s0 Omega of the
chain in :mod:`native_model.wheelset.mechanism` (s0 selects the spin joint,
Omega = V / r_c is prescribed, r_c the centred rolling radius: r_0 for cones), the
DeNOC equations of the chain,
I theta_ddot + h = N^T w^E + N^T w^C (Saha 1999, eq. 20), are projected on the
independent coordinates q = (x, y, psi) with S^T, which removes the contact
constraint wrenches w^C (S spans the motions they do no work on):

    S^T [ I (S q_ddot + S_dot q_dot) + h - N^T w^E ] = 0.                     (E1)

The external wrenches w^E are: the axle load W at the wheelset centre, the
primary suspension at the axleboxes (frame link), and the linear Kalker creep
forces and spin moments at the contact points (rotor link), with the creepages
taken from the velocity of the wheel's material point at the contact relative
to the rail (``docs/linkage.md``, section 4), by the one per-contact law of
:mod:`railcore.contact_law` (``docs/contact_law.md``).

The linkage is a sub-assembly: :func:`contact_wrenches` (creep, flange) is the rails' part and
:func:`suspension_wrenches` (axle load, primary to the moving frame) the suspended wheelset's
own; a vehicle (:mod:`native_model.vehicle`, ``docs/vehicle_model.md``) keeps the first and puts
its force elements and gravity in place of the second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from native_model.denoc import (
    convective_inertia,
    forward_kinematics,
    generalized_forces,
    generalized_inertia,
    natural_orthogonal_complement,
)
from native_model.wheelset.mechanism import (
    FRAME_LINK,
    PHI,
    PSI,
    ROTOR_LINK,
    THETA,
    ExactConeKinematics,
    TextbookKinematics,
    constraint_jacobian,
    rot_x,
    rot_z,
    wheelset_chain,
)
from native_model.wheelset.profile_kinematics import TabulatedProfileKinematics, refined_contact_table
from railcore.geometry.cone_knife_edge import cross3
from railcore.contact_model import ContactForceModel, law_of
from railcore.errors import ModelError
from railcore.contact_law import contact_wrench, creep_forces, creepages
from railcore.parameters import SuspendedWheelsetCase, WheelRailProfiles, Wheelset
from railcore.vehicle import SidedWheelProfiles


@dataclass(frozen=True)
class WheelsetModel:
    """Constant description of the native suspended-wheelset model.

    Build it with :func:`wheelset_model`; the algorithms in this package are
    plain functions of it.
    """

    case: SuspendedWheelsetCase
    chain: object
    kinematics: object
    z_ref: float  #: centre height at the centred run, m (suspension unstretched there)
    forces: ContactForceModel = ContactForceModel()  #: saturation and flange (default: linear, none)
    rolling_radius: float = 0.0  #: centred rolling radius r_c, m; the spin is V / r_c (r_0 for cones)
    #: per-contact creep coefficients along the table (``forces.creep_coefficients == "hertz"``), or None
    creep_table: object = None
    #: (left, right) linear creep coefficients when the two contacts differ (a vehicle's wheelset,
    #: ``railcore.vehicle.SideCreep``); None: ``case.creep`` at both
    side_creep: tuple | None = None

    @property
    def coordinates(self) -> tuple[str, ...]:
        return ("x", "y", "psi")


def make_kinematics(wheelset: Wheelset, kinematics: str):
    """The kinematics object for ``"textbook"`` or ``"exact"``.

    Conical treads: the textbook linkage or the exact cone/knife-edge geometry
    (:mod:`native_model.wheelset.mechanism`). Real profiles (``profile = "profiles"``): the
    instantaneous linkage on the tabulated 2-D contact (:mod:`native_model.wheelset.profile_kinematics`);
    textbook kinematics has no meaning there.
    """
    if isinstance(wheelset.profile, SidedWheelProfiles):
        if kinematics != "exact":
            raise ModelError(f"kinematics {kinematics!r} needs conical treads; a wheelset with a different "
                             "profile per side has only the tabulated (exact 2-D) contact kinematics")
        # the asymmetric pair's own table (left wheel on the left rail, right on the right)
        return TabulatedProfileKinematics(wheelset.profile.table())
    if isinstance(wheelset.profile, WheelRailProfiles):
        if kinematics != "exact":
            raise ModelError(f"kinematics {kinematics!r} needs conical treads; a profile case has only the "
                             "tabulated (exact 2-D) contact kinematics")
        p = wheelset.profile
        return TabulatedProfileKinematics(refined_contact_table(p.wheel, p.rail, p.layout, p.y_values))
    if kinematics == "textbook":
        return TextbookKinematics(wheelset)
    if kinematics == "exact":
        return ExactConeKinematics(wheelset)
    raise ValueError(f"unknown kinematics {kinematics!r}; expected 'exact' or 'textbook'")


def wheelset_model(case: SuspendedWheelsetCase, forces: ContactForceModel | None = None) -> WheelsetModel:
    """The native model of a suspended-wheelset case (its ``kinematics`` selects the linkage).

    ``forces`` overrides the case's nonlinear contact-force options (saturation, flange).
    """
    kin = make_kinematics(case.wheelset, case.kinematics)
    z_ref, _ = kin.dependent(np.zeros(3))
    if forces is None:
        forces = getattr(case, "contact_forces", None) or ContactForceModel()
    creep_table = None
    if forces.creep_coefficients == "hertz":
        from railcore.contact_loads import case_creep_coefficients

        if not isinstance(kin, TabulatedProfileKinematics):
            raise ModelError(f"case {case.name!r}: creep coefficients that follow the contact need real "
                             "profiles (a contact table); cones keep the case's coefficients")
        if isinstance(case.wheelset.profile, SidedWheelProfiles):
            raise ModelError(f"case {case.name!r}: creep coefficients that follow the contact (creep_coefficients "
                             "= 'hertz') are not built for a wheelset with a different profile per side; use the "
                             "frozen coefficients of each side (creep_coefficients = 'frozen')")
        creep_table = case_creep_coefficients(case, kin.table)
    if isinstance(case.wheelset.profile, SidedWheelProfiles):
        # the mean perpendicular radius of the two centred contacts (as the Exudyn model's): the
        # axle is rolled at y = 0, where z_ref - Z_s is not the radius (docs/vehicle_model.md, U3)
        r_c = 0.5 * float(kin.table.r_l[_centre(kin.table)] +
                          kin.table.r_r[_centre(kin.table)])
    else:
        r_c = centred_rolling_radius(kin, float(z_ref))
    return WheelsetModel(case=case, chain=wheelset_chain(case.wheelset), kinematics=kin, z_ref=float(z_ref),
                         forces=forces, rolling_radius=r_c, creep_table=creep_table)


def _centre(table) -> int:
    """Index of the table entry at y = 0 (every case grid holds it exactly)."""
    k = int(np.argmin(np.abs(np.asarray(table.y))))
    if table.y[k] != 0.0:
        raise ModelError("the contact table has no entry at y = 0; its centred rolling radius is undefined")
    return k


def centred_rolling_radius(kinematics, z_ref: float) -> float:
    """Rolling radius of the centred run: the height of the centre above the contact points.

    The spin is prescribed at V / r_c so that the centred run rolls without
    longitudinal creep; r_c = r_0 for cones, and for real profiles it is the
    table's rolling radius at y = 0 (S1002 on UIC60: 459.906 mm for r_0 = 460 mm).
    """
    theta = np.array([0.0, 0.0, z_ref, 0.0, 0.0, 0.0])
    left, right = kinematics.contacts(np.zeros(3), theta)
    return float(z_ref - 0.5 * (left.point[2] + right.point[2]))


@dataclass(frozen=True)
class MechanismState:
    """Joint values, rates and DeNOC matrices of the chain at one instant."""

    theta: np.ndarray
    theta_dot: np.ndarray
    S: np.ndarray      #: d(theta)/dq, 6 x 3
    N: np.ndarray      #: DeNOC matrix N = N_l N_d, 36 x 6
    data: object       #: ChainData after forward kinematics
    twists: np.ndarray  #: link twists [omega; v_C], 6 x 6


def spin_rate(model: WheelsetModel, V: float) -> float:
    """Prescribed spin rate Omega = V / r_c (rad/s), r_c the centred rolling radius."""
    return V / (model.rolling_radius or model.case.wheelset.r_0)


def joint_map(model: WheelsetModel, q):
    """Joint values theta(q), the chain workspace after forward kinematics, N and S(q)."""
    q = np.asarray(q)
    z, phi = model.kinematics.dependent(q)
    dtype = np.result_type(q, z, float)
    theta = np.array([q[0], q[1], z, q[2], phi, 0.0], dtype=dtype)
    data = model.chain.create_data()
    forward_kinematics(model.chain, data, theta)
    N = natural_orthogonal_complement(model.chain, data)
    frame_rows = slice(6 * FRAME_LINK, 6 * FRAME_LINK + 6)
    S = model.kinematics.coupling(q, theta, N[frame_rows])
    return theta, data, N, S


def mechanism_state(model: WheelsetModel, q, q_dot, V: float) -> MechanismState:
    """Solve the linkage for the joint values and rates at (q, q_dot)."""
    theta, data, N, S = joint_map(model, q)
    theta_dot = S @ np.asarray(q_dot) + 0.0 * theta
    theta_dot[THETA] = theta_dot[THETA] + spin_rate(model, V)
    forward_kinematics(model.chain, data, theta, theta_dot)
    twists = (N @ theta_dot).reshape(-1, 6)
    return MechanismState(theta, theta_dot, S, N, data, twists)


def external_wrenches(model: WheelsetModel, st: MechanismState, V: float, normal_loads=None) -> np.ndarray:
    """Link wrenches [moment about C_i; force] of load, suspension, flange and creep (6 x 6).

    The suspended wheelset's own loads (:func:`suspension_wrenches`) plus the rails' forces on
    the linkage (:func:`contact_wrenches`). ``normal_loads`` (left, right), N, are needed only by
    a saturating creep law (the model's ``forces.saturation``); the linear law does not depend
    on them.
    """
    return contact_wrenches(model, st, V, normal_loads, out=suspension_wrenches(model, st))


def suspension_wrenches(model: WheelsetModel, st: MechanismState) -> np.ndarray:
    """Link wrenches (6 x 6) of the suspended wheelset's own loads: the axle load W at the centre
    and the primary suspension from the moving frame to the axleboxes (frame link).

    These are what make the linkage a *suspended wheelset*; a vehicle
    (:mod:`native_model.vehicle`) replaces them by its gravity and force elements and keeps
    :func:`contact_wrenches`.
    """
    case = model.case
    theta, tw = st.theta, st.twists
    w = np.zeros((6, 6), dtype=np.result_type(theta, tw, float))
    G = theta[:3]

    # axle load, a dead load at the centre (equivalent to W/2 at each axlebox)
    w[FRAME_LINK, 5] = -case.wheelset.W

    # primary suspension: springs and dampers from the track frame to the axleboxes
    p = case.primary
    k = np.array([p.k_x_p, p.k_y_p, p.k_z_p])
    c = np.array([p.c_x_p, p.c_y_p, p.c_z_p])
    R_frame = rot_z(theta[PSI]) @ rot_x(theta[PHI])
    omega_f, v_G = tw[FRAME_LINK, :3], tw[FRAME_LINK, 3:]
    for side in (1.0, -1.0):
        arm = R_frame @ np.array([0.0, side * p.d_p, 0.0])
        rest = np.array([0.0, side * p.d_p, model.z_ref])
        f = -k * (G + arm - rest) - c * (v_G + cross3(omega_f, arm))
        w[FRAME_LINK, :3] += cross3(arm, f)
        w[FRAME_LINK, 3:] += f
    return w


def contact_wrenches(model: WheelsetModel, st: MechanismState, V: float, normal_loads=None,
                     out=None, contacts=None, lateral=None, forces_out=None) -> np.ndarray:
    """Link wrenches (6 x 6) of the rails on the linkage: the flange spring on the frame link and
    the creep forces and spin moments at the contacts on the rotor link.

    The normal loads are constraint reactions of the linkage and so not among these wrenches.
    Creep coefficients: ``model.side_creep`` (left, right) when set (a vehicle's wheelset), else
    the case's, both contacts.

    Parameters
    ----------
    normal_loads : (N_l, N_r), N, optional
        Only a saturating law or load-dependent coefficients need them.
    out : ndarray (6, 6), optional
        Wrenches to add to (returned); default zeros.
    contacts : (ContactKinematics, ContactKinematics), optional
        The two contacts in the chain's axes (default: the kinematics' at ``st``); a vehicle on
        irregular track passes its contacts on the displaced rails (``docs/track_irregularities.md``).
    lateral : (float, float), optional
        Each wheel's lateral displacement against its own rail (left, right), m, for the flange
        spring and the contact-following creep coefficients (default: both ``st.theta[1]``).
    forces_out : ndarray (2, 3), optional
        Filled with each wheel's tangential force of the rail (left, right; N, chain axes): its
        creep force plus its flange's share of the flange spring.
    """
    theta, tw = st.theta, st.twists
    w = np.zeros((6, 6), dtype=np.result_type(theta, tw, float)) if out is None else out
    G = theta[:3]

    # dead-band flange spring, a lateral force on the wheelset (Cooperrider's model)
    if forces_out is not None:
        forces_out[:] = 0.0
    if model.forces.flange is not None:
        if lateral is None:
            f_flange = model.forces.flange.force(theta[1])
            w[FRAME_LINK, 4] += f_flange
            if forces_out is not None:
                forces_out[0 if np.real(theta[1]) > 0 else 1, 1] += f_flange
        else:  # each flange against its own rail: the left one at y > 0, the right one at y < 0
            y_l, y_r = lateral
            f_l = model.forces.flange.force(y_l) if np.real(y_l) > 0 else 0.0
            f_r = model.forces.flange.force(y_r) if np.real(y_r) < 0 else 0.0
            w[FRAME_LINK, 4] += f_l + f_r
            if forces_out is not None:
                forces_out[0, 1] += f_l
                forces_out[1, 1] += f_r

    # creep forces at the contacts, from the material velocity of the wheel: the one per-contact
    # law of railcore.contact_law (creepages L1, Kalker L2, saturation L3, wrench L4)
    sides = model.side_creep or (model.case.creep.coefficients,) * 2
    saturate = model.forces.needs_normal_loads
    if saturate and normal_loads is None:
        raise ValueError(f"the contact-force model {model.forces!r} needs the normal loads (saturation or "
                         "load-dependent creep coefficients)")
    law, mu = law_of(model.forces)
    omega_r, v_G = tw[ROTOR_LINK, :3], tw[ROTOR_LINK, 3:]
    rail_velocity = np.array([-V, 0.0, 0.0])  # the rails run backwards in the moving frame
    if contacts is None:
        contacts = model.kinematics.contacts(_q_of(theta), theta)
    for k_side, ck in enumerate(contacts):
        arm = ck.point - G
        slip = v_G + cross3(omega_r, arm) - rail_velocity
        xi_x, xi_y, phi_sp = creepages(slip, omega_r, ck.t_x, ck.t_y, ck.spin_normal, V)
        coeff = sides[k_side]
        if model.creep_table is not None:  # Hertz at this contact's curvatures and load (H1)
            y_k = theta[1] if lateral is None else lateral[k_side]
            coeff = model.creep_table.at(y_k, 1 if k_side == 0 else -1, normal_loads[k_side])
        N_k = normal_loads[k_side] if saturate else 0.0
        F_x, F_y, M_z = creep_forces(coeff.f11, coeff.f12, coeff.f22, coeff.f33, xi_x, xi_y, phi_sp,
                                     N_k, mu, law)
        F, M = contact_wrench(arm, ck.t_x, ck.t_y, ck.normal, 0.0, F_x, F_y, M_z)
        w[ROTOR_LINK, :3] += M
        w[ROTOR_LINK, 3:] += F
        if forces_out is not None:
            forces_out[k_side] += F
    return w


def _q_of(theta):
    return np.array([theta[0], theta[1], theta[PSI]])


def residual(model: WheelsetModel, q, q_dot, q_ddot, V: float, sdot_qdot=None) -> np.ndarray:
    """Left-hand side of (E1); zero on a solution.

    Parameters
    ----------
    q, q_dot, q_ddot : array_like (3,)
        Independent coordinates (x, y, psi) in m, m, rad and their rates.
    V : float
        Forward speed, m/s.
    sdot_qdot : array_like (6,), optional
        The convective joint acceleration S_dot q_dot. It is quadratic in q_dot,
        so linearization about q_dot = 0 may omit it (default: zero).
    """
    st = mechanism_state(model, q, q_dot, V)
    theta_ddot = st.S @ np.asarray(q_ddot)
    if sdot_qdot is not None:
        theta_ddot = theta_ddot + sdot_qdot
    I = generalized_inertia(model.chain, st.data)
    h = convective_inertia(model.chain, st.data)
    tau = generalized_forces(model.chain, st.data, external_wrenches(model, st, V))
    return st.S.T @ (I @ theta_ddot + h - tau)


def convective_joint_acceleration(model: WheelsetModel, q, q_dot, V: float) -> np.ndarray:
    """S_dot q_dot = (dS/dq . q_dot) q_dot, the joint acceleration at zero q_ddot.

    Taken by complex step along q_dot (exact to rounding): the linkage coupling S
    is analytic in q.
    """
    step = 1e-30
    q = np.asarray(q, dtype=float)
    q_dot = np.asarray(q_dot, dtype=float)
    S = joint_map(model, q + 1j * step * q_dot)[3]
    return (S.imag / step) @ q_dot


def reaction_matrix(model: WheelsetModel, st: MechanismState, contacts=None) -> np.ndarray:
    """[J_c^T, s0] (6 x 3): joint-space directions of the two normal loads and the spin torque
    (``contacts`` as in :func:`contact_wrenches`)."""
    rotor_rows = st.N[6 * ROTOR_LINK:6 * ROTOR_LINK + 6]
    if contacts is None:
        contacts = model.kinematics.contacts(_q_of(st.theta), st.theta)
    Jc = constraint_jacobian(contacts, st.theta[:3], rotor_rows)
    return np.column_stack([Jc.T, np.eye(6)[:, THETA]])


def contact_reactions(model: WheelsetModel, st: MechanismState, joint_residual,
                      A=None) -> tuple[np.ndarray, float, float]:
    """Normal loads (left, right) and spin torque that balance ``joint_residual``.

    ``joint_residual`` = I theta_ddot + h - N^T w^E is, by (E1), a combination of
    the contact constraint wrenches (the normal forces, through the constraint
    Jacobian J_c of the rotor link) and the torque holding the prescribed spin:
    it is solved for them in least squares over the six joints; the residual
    norm (N) measures how well the balance holds. ``A`` is :func:`reaction_matrix`
    of ``st`` if the caller already has it.
    """
    A = reaction_matrix(model, st) if A is None else A
    sol, *_ = np.linalg.lstsq(A, joint_residual, rcond=None)
    return sol[:2], float(sol[2]), float(np.linalg.norm(A @ sol - joint_residual))


def dynamics(model: WheelsetModel, q, q_dot, V: float, normal_loads=None, max_iter: int = 8,
             tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray, float]:
    """Forward dynamics of (E1) with the normal loads: (q_ddot, (N_l, N_r), balance residual).

    q_ddot = (S^T I S)^-1 S^T (N^T w^E - h - I S_dot q_dot). With a saturating creep
    law the creep forces depend on the normal loads, which are the contact
    reactions of the mechanism (:func:`contact_reactions`) and depend on the
    accelerations: the two are solved together by fixed-point iteration from
    ``normal_loads`` (default W/2 per wheel) until the loads change by less than
    ``tol`` relative. Textbook kinematics keeps the loads at W/2 (constant contact
    parameters).
    """
    st = mechanism_state(model, q, q_dot, V)
    sdot = convective_joint_acceleration(model, q, q_dot, V)
    I = generalized_inertia(model.chain, st.data)
    h = convective_inertia(model.chain, st.data)
    M = st.S.T @ I @ st.S
    loads = np.full(2, 0.5 * model.case.wheelset.W) if normal_loads is None else np.asarray(normal_loads, float)
    iterate = model.forces.needs_normal_loads and model.kinematics.name != "textbook"
    A = reaction_matrix(model, st) if iterate else None  # fixed during the iteration
    for _ in range(max_iter if iterate else 1):
        tau = generalized_forces(model.chain, st.data, external_wrenches(model, st, V, loads))
        q_ddot = np.linalg.solve(M, st.S.T @ (tau - h - I @ sdot))
        if not iterate:
            return q_ddot, loads, 0.0
        new, _, res = contact_reactions(model, st, I @ (st.S @ q_ddot + sdot) + h - tau, A)
        clipped = np.maximum(new, 0.0)  # a lifted wheel carries no load (and so no creep force)
        converged = np.max(np.abs(clipped - loads)) <= tol * np.max(np.abs(new))
        loads = clipped
        if converged:
            break
    return q_ddot, loads, res


def accelerations(model: WheelsetModel, q, q_dot, V: float, normal_loads=None) -> np.ndarray:
    """q_ddot of (E1) (see :func:`dynamics`, which also returns the normal loads)."""
    return dynamics(model, q, q_dot, V, normal_loads)[0]
