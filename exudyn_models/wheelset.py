"""Exudyn rigid-body model of a suspended wheelset with elastic cone-on-knife-edge contact.

This model is the independent cross-check of the native DeNOC (constrained) model: it
shares only the case data (:mod:`railcore.parameters`), the contact geometry
(:func:`railcore.geometry.cone_knife_edge.cone_rail_contact`) and the per-contact law
(:mod:`railcore.contact_law`: creepages, Kalker's linear law, saturation, contact wrench; the
native model calls the same functions). Everything else -- the rigid-body
equations, the gyroscopic terms, the linearization -- is Exudyn's; the creepages are
derived here from the velocity of the Exudyn body's material point at the contact.

Frames and the moving rails
---------------------------
The track frame moves with the vehicle at the speed V and is treated as inertial
(straight, level track at constant speed): x forward, y to the left, z up. The rails are
the knife-edge lines (t, +-a, 0). The wheelset centre stays near the origin of this frame
(x ~ 0, z ~ r_0) while the rail *material* moves under it at -V e_x. A straight knife edge
is invariant under a translation along itself, so the contact geometry does not depend
on time; the rail speed enters only the relative velocity (the creepages). This is why
no growing coordinate x = V t appears: the centred run is a true equilibrium (no
time-dependent reference, no loss of precision in x), so a static Newton solve and
Exudyn's linearization apply directly.

Body and coordinates
--------------------
One ``NodeRigidBodyRxyz`` (Tait-Bryan x-y-z angles, added to the reference angles) with
``referenceRotationMatrix = RotationMatrixX(-pi/2)``: the axle is the node's LOCAL z axis
(local z -> track +y, local y -> track -z). The node's ODE2 coordinates are

    q_exu = (x, y, z - r_0, theta1, theta2, theta3),   angles = (-pi/2 + theta1, theta2, theta3).

theta1 is a rotation about track +x (roll phi); theta2 about Rx(-pi/2 + theta1) e_y,
which is track -z at the centred pose, so psi = -theta2 to first order; theta3 is the spin
about the axle (the LAST Tait-Bryan axis: the equations of an axisymmetric body do not
depend on it, and spinning about the middle axis is singular-prone, see docs/references.md,
Exudyn).
Rolling forward needs omega = +Omega e_y, i.e. theta3_t = +Omega = V / r_0.

The spin rate is prescribed, as in the native model: in time integration a velocity-level
``CoordinateConstraint`` holds theta3_t = Omega (its reaction is the axle torque that keeps
the spin). For the linearization the theta3 row (the spin equation, replaced by the
constraint) and column (the equations do not depend on theta3, and its rate is not
perturbed) are dropped; the remaining five are mapped to the track coordinates
(x, y, z, phi, psi) with T = diag(1, 1, 1, 1, -1): M_t = T M T, C_t = T C T, K_t = T K T.

Forces
------
* Dead load: the axle load W acts as a constant vertical force -W at the centre
  (``LoadForceVector``, no user function, no Jacobian needed); m_w is only inertia.
* Primary suspension: per axlebox a ``CartesianSpringDamper`` (k_x_p, k_y_p, k_z_p;
  c_x_p, c_y_p, c_z_p in track axes) between the ground point (0, +-d_p, r_0) and the body
  point on the axle axis at +-d_p (local (0, 0, +-d_p); on the axis, so the spin does not
  move it). Unstretched at the centred pose with zero penetration.
* Wheel-rail contact: an ``ObjectGenericODE2`` with a zero mass matrix whose
  ``forceUserFunction`` (Python) returns the generalized contact forces of the node's six
  coordinates (``user_functions="symbolic"``: the same law as Exudyn symbolic expressions,
  :mod:`exudyn_models.symbolic_contact`). Exudyn includes this function in its Jacobians (numerical differentiation)
  -- unlike load user functions, which ``ComputeLinearizedSystem`` ignores.

Contact law (per wheel, s = +1 left, -1 right; see :class:`ContactSettings`)
  From the node's current position G and rotation R: ``cone_rail_contact`` -> gap g,
  contact point P (on the rail), unit normal n (rail -> wheel, n . e_x = 0 exactly at the
  nearest point). Material-point velocity v_P = v_G + omega x (P - G), omega the full
  angular velocity including spin; gdot = n . v_P (the rail's velocity -V e_x is tangent).

  N = k_n (-g) - d_n gdot   (law "linear"),   N = k_h (-g)^1.5 - d_n gdot   ("hertz"),

  applied only while g < 0 and clipped at N >= 0 (no adhesion); for g >= 0 the wheel
  carries no load and no creep force. This switch is not smooth, but near the centred run
  both wheels are always well inside contact (static penetration ~ 7e-6 m at the default
  stiffness), so the linearization and the small-amplitude simulations never reach it.

  Creepages relative to the rail moving at -V e_x, with t_x = e_x, t_y = n x t_x:
  xi_x = (v_P + V e_x) . t_x / V, xi_y = (v_P + V e_x) . t_y / V, phi_sp = omega . n / V.
  Creep forces from :func:`railcore.contact_law.creep_forces` with the case's coefficients
  frozen at the nominal load: F = F_x t_x + F_y t_y at P, spin moment M_z n, plus N n at P
  (:func:`railcore.contact_law.contact_wrench`).
  Generalized forces: Q_trans = F_tot, Q_rot = G(angles)^T (r x F_tot + M_z n) with
  r = P - G and G the matrix with omega = G theta_t in TRACK axes (virtual power
  Q . q_t = F_tot . v_P + M_z n . omega; tested).

Nonlinear contact forces (``forces=``, a :class:`railcore.contact_model.ContactForceModel`)
  Default: the case's ``contact_forces`` attribute if it has one, else linear creep and no
  flange. The saturation law (by name, with mu) is applied per wheel to the linear Kalker
  forces (spin part included in F_y) with THAT wheel's own normal force N from the
  penetration (elastic, damping included, clipped at 0; no W/2). The dead-band flange spring
  is a lateral force ``flange.force(y)`` at the centre, y = q[1] the lateral position relative
  to the track (as the native model applies it). Python user function only.

Profile cases (``WheelRailProfiles``) and ``table=``
  The contact is evaluated from the railcore 2-D contact table (the native model's refined
  table): :mod:`exudyn_models.profile_contact` (gap (T1), gap rate (T3), yaw-shifted creep
  point (T2)). The reference height is the table's centred height z_t(0) and the spin
  V / r_c with r_c the table's centred rolling radius (S1002/UIC60: 459.906 mm), so the
  centred rigid run rolls without longitudinal creep; for cones (no table) z_ref = r_c = r_0.

Steady state and linearization
------------------------------
The centred run (y = phi = psi = 0, spin Omega, other rates zero) is solved by Newton on
Exudyn's ODE2 right-hand side (``MainSolverStatic.ComputeODE2RHS``) with Exudyn's own
Jacobian, over the five non-spin coordinates. Its static penetration lowers the centre by
about W / (2 k_n cos^2 delta0) and the longitudinal creepage xi_x = (r_0 - z)/r_0 it
causes gives a tiny static x offset. M, K, D are then the solver pieces
(``ComputeMassMatrix``, ``ComputeJacobianODE2RHS``) AT that equilibrium (state written to
the initial and current configurations before ``InitializeSolver``): Exudyn's Jacobian
is d(RHS)/dq, and the RHS is the force side, so K = -dRHS/dq, C = -dRHS/dq_t (checked on a
spring-mass-damper in the tests).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

import exudyn as exu
import exudyn.itemInterface as eii
from exudyn.utilities import RotationMatrixX  # noqa: F401  (re-exported helper)

from railcore.contact_model import ContactForceModel, law_of
from railcore.creep.coefficients import CreepCoefficients
from railcore import contact_law
from railcore.contact_law import creep_forces, creepages
from railcore.errors import ModelError, SimulationError
from railcore.parameters import ConicalProfile, WheelRailProfiles
from railcore.geometry.cone_knife_edge import cone_rail_contact, cross3
from railcore.linear_system import LinearSystem

from exudyn_models.node_rotations import REF_ANGLES as _REF_ANGLES  # noqa: F401 - re-exported
from exudyn_models.node_rotations import angular_velocity_matrix, rotation_xyz  # noqa: F401 - re-exported
from exudyn_models.pose_contact import PoseProfileContact, pose_wrench
from exudyn_models.profile_contact import TableContact, table_for_case, table_wrench
from exudyn_models.wheel_contact import WheelContact

__all__ = [
    "ContactSettings",
    "WheelsetModel",
    "SteadyState",
    "ExudynResponse",
    "ExudynSpeedFamily",
    "SimulationError",
    "check_case",
    "build_wheelset",
    "steady_state",
    "linearize",
    "simulate",
    "rotation_xyz",
    "angular_velocity_matrix",
    "contact_wrench",
    "generalized_contact_forces",
    "COORDINATES",
    "NEWTON_LOAD_FRACTION",
    "USER_FUNCTIONS",
    "newton_tolerance",
]

#: Coordinates of the returned linear systems (track axes, SI: m and rad).
COORDINATES = ("x", "y", "z", "phi", "psi")

#: Node coordinates kept in the linearization and their signs relative to (x, y, z, phi, psi).
_KEEP = np.array([0, 1, 2, 3, 4])
_SIGNS = np.array([1.0, 1.0, 1.0, 1.0, -1.0])
_SPIN = 5
#: Wheelset axes (xi, eta = axle, zeta) of cone_rail_contact in the node's body axes
#: (xi = local x, eta = local z, zeta = -local y): R_wheelset = R_body @ _BODY_TO_WHEELSET.
_BODY_TO_WHEELSET = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

#: Newton's absolute tolerance of the time runs, as a fraction of the largest static axle load
#: (:func:`newton_tolerance`; docs/vehicle_model.md, "Newton's tolerance in the time runs")
NEWTON_LOAD_FRACTION = 1e-6


def newton_tolerance(case) -> float:
    """Newton's absolute tolerance of a time run of ``case`` (a wheelset, bogie, car or trainset),
    N: :data:`NEWTON_LOAD_FRACTION` times its largest static axle load W_j.

    Exudyn's Newton stops when the residual's L2 norm r (N and N m) meets r <= r_0 relTol
    (r_0 the step's first residual, relTol 1e-8) or r <= absTol. The residual has a rounding
    floor of k_n ulp(z) per contact (the penetration is formed from positions of order r_0:
    4e10 N/m x 5.6e-17 m = 2e-6 N per wheel), ~1e-5 N over a car's wheels, measured: once a run
    decays, r_0 falls to 1e2-1e3 N, r_0 relTol below that floor, and the fixed 1e-5 N sat on it, so
    Newton stalled there (Jacobian updates, restarts, halved steps). A tolerance in proportion to
    the loads the residual balances (0.11 N for 109 kN) stays four orders above that floor at
    k_n = 4e10 N/m (two at 1e12 N/m) and costs fewer iterations while the motion is large; its
    effect on the histories stays orders below the fixed step's own error (measured:
    docs/vehicle_model.md, "Newton's tolerance in the time runs").
    """
    wheelsets = case.vehicle.wheelsets if hasattr(case, "vehicle") else (case.wheelset,)
    return NEWTON_LOAD_FRACTION * max(float(w.W) for w in wheelsets)


@dataclass(frozen=True)
class ContactSettings:
    """Elastic wheel-rail contact.

    Attributes
    ----------
    k_n : float
        Normal contact stiffness per wheel, N/m (law "linear"). For law "hertz" it is the
        tangent stiffness at the nominal wheel load that fixes ``k_h`` when that is None.
        The default 1e10 N/m puts the critical speed of ``suspended_wheelset_exact``
        within 0.004 % of its rigid-contact limit. Measured (Richardson limit from 1e10 and
        1e11, 93.5013 m/s): relative error 5.6e-3 at 1e8, 4.0e-4 at 1e9, 3.9e-5 at 1e10,
        3.9e-6 at 1e11 N/m, i.e. proportional to 1/k_n.
    d_n : float
        Normal contact damping per wheel, N s/m. The default, 1e5 N s/m, damps the stiff
        vertical/roll contact modes (eigenvalues about -130 +- 3760j 1/s at the default
        k_n); it hardly affects the hunting mode (the hunting motion has no normal velocity
        at the contacts): d_n = 0 or 1e6 changes the critical speed by < 1e-6 relative.
    law : {"linear", "hertz"}
        Normal force law: N = k_n (-g) or N = k_h (-g)^1.5, plus -d_n gdot, for g < 0.
    k_h : float or None
        Hertz constant, N/m^1.5 (law "hertz" only). None: chosen so that the tangent
        stiffness at the nominal wheel load W / (2 cos delta0) equals ``k_n``.
    """

    k_n: float = 1.0e10
    d_n: float = 1.0e5
    law: str = "linear"
    k_h: float | None = None

    def __post_init__(self) -> None:
        if self.law not in ("linear", "hertz"):
            raise ModelError(f"ContactSettings.law must be 'linear' or 'hertz', got {self.law!r}")
        if not (math.isfinite(self.k_n) and self.k_n > 0):
            raise ModelError(f"ContactSettings.k_n must be finite and > 0 (N/m), got {self.k_n!r}")
        if not (math.isfinite(self.d_n) and self.d_n >= 0):
            raise ModelError(f"ContactSettings.d_n must be finite and >= 0 (N s/m), got {self.d_n!r}")
        if self.k_h is not None and not (math.isfinite(self.k_h) and self.k_h > 0):
            raise ModelError(f"ContactSettings.k_h must be finite and > 0 (N/m^1.5), got {self.k_h!r}")


# --------------------------------------------------------------------------------------
# Case checks
# --------------------------------------------------------------------------------------

def check_case(case, *, allow_profiles: bool = False) -> None:
    """Raise :class:`ModelError` unless the Exudyn model can represent ``case``.

    The model is an axisymmetric spinning body whose equations must not depend on the
    spin angle: it needs ``I_x_w == I_z_w`` and a spinning inertia ``I_y_w > 0``; and all
    four creep coefficients.

    Profile cases (``WheelRailProfiles``) are represented by the tabulated contact
    (:mod:`exudyn_models.profile_contact`); the model's own entry points (build_wheelset,
    linearize, ExudynSpeedFamily, simulate, ...) accept them. ``check_case`` itself refuses
    them unless ``allow_profiles=True``, so that callers that use it as the gate of the
    cone-model comparison (``validation.exudyn_comparison``) keep reporting them as not
    applicable until they opt in.
    """
    w = case.wheelset
    if isinstance(w.profile, WheelRailProfiles):
        if not allow_profiles:
            raise ModelError(
                f"case {case.name!r} ({case.origin}): a profile case; the Exudyn wheelset model represents it "
                "with the tabulated profile contact (exudyn_models.profile_contact), which check_case accepts "
                "only with allow_profiles=True (the native-vs-Exudyn validation does not include profile cases yet)"
            )
    elif not isinstance(w.profile, ConicalProfile):
        raise ModelError(f"case {case.name!r} ({case.origin}): unknown wheel/rail profile {w.profile!r}")
    if not math.isclose(w.I_x_w, w.I_z_w, rel_tol=1e-12, abs_tol=0.0):
        raise ModelError(
            f"case {case.name!r} ({case.origin}): the Exudyn wheelset model needs an axisymmetric "
            f"wheelset, I_x_w == I_z_w, got I_x_w = {w.I_x_w!r} kg m^2 and I_z_w = {w.I_z_w!r} kg m^2"
        )
    if not w.I_y_w > 0.0:
        raise ModelError(
            f"case {case.name!r} ({case.origin}): the Exudyn wheelset model spins the axle and needs "
            f"a spin inertia I_y_w > 0, got I_y_w = {w.I_y_w!r} kg m^2 (a non-spinning wheelset "
            "has no rigid-body equivalent here; use the native model)"
        )
    c = case.creep.coefficients
    if c.f22 is None:
        raise ModelError(f"case {case.name!r} ({case.origin}): creep coefficient f22 is missing")


# --------------------------------------------------------------------------------------
# Kinematics helpers (pure numpy, also used by the tests; the node rotations are in
# exudyn_models.node_rotations)
# --------------------------------------------------------------------------------------

def _normal_force(contact: ContactSettings, k_h: float, gap: float, gap_t: float) -> float:
    if gap >= 0.0:
        return 0.0
    if contact.law == "linear":
        elastic = contact.k_n * (-gap)
    else:
        elastic = k_h * (-gap) ** 1.5
    return max(elastic - contact.d_n * gap_t, 0.0)


def hertz_constant(case, contact: ContactSettings) -> float:
    """k_h (N/m^1.5) of the "hertz" law: given, or matching k_n at the nominal wheel load."""
    if contact.k_h is not None:
        return float(contact.k_h)
    N0 = case.wheelset.W / (2.0 * math.cos(case.wheelset.profile.contact_angle))
    p0 = 1.5 * N0 / contact.k_n
    return N0 / p0 ** 1.5


def contact_wrench(case, contact: ContactSettings, V: float, centre, rotation, v_G, omega,
                   k_h: float | None = None, forces: ContactForceModel | None = None, creep_state=None
                   ) -> tuple[WheelContact, WheelContact]:
    """Both wheels' contact forces for a wheelset pose and velocity (track axes).

    Parameters
    ----------
    centre, rotation : the wheelset centre G (m) and the rotation matrix wheelset -> track
        in the convention of ``cone_rail_contact`` (second axis = axle).
    v_G, omega : velocity of G (m/s) and full angular velocity incl. spin (rad/s).
    V : forward speed, m/s (the rail material moves at -V e_x).
    forces : ContactForceModel or None
        Creep saturation (its law and mu, applied with this wheel's own normal force N);
        None or "linear": Kalker's linear law. The flange is not part of this wrench (see
        :func:`generalized_contact_forces`).
    creep_state : (v_G, omega) or None
        The centre's velocity and angular velocity the creepages are taken from where they
        differ from those of the gap rate (the material velocities on moving rails,
        :mod:`exudyn_models.track_contact`); None: ``v_G``, ``omega``.
    """
    w = case.wheelset
    coeffs: CreepCoefficients = case.creep.coefficients
    if k_h is None and contact.law == "hertz":
        k_h = hertz_constant(case, contact)
    G = np.asarray(centre, dtype=float)
    v_G = np.asarray(v_G, dtype=float)
    omega = np.asarray(omega, dtype=float)
    v_c, omega_c = (v_G, omega) if creep_state is None else (np.asarray(v, dtype=float) for v in creep_state)
    law, mu = law_of(forces)
    out = []
    for s in (1, -1):
        c = cone_rail_contact(G, rotation, s, w.r_0, w.a, w.profile.gamma)
        gap = float(np.real(c.gap))
        P = np.real(c.point)
        n = np.real(c.normal)
        r = P - G
        v_P = v_G + cross3(omega, r)
        gap_t = float(n @ v_P)
        N = _normal_force(contact, k_h, gap, gap_t)
        t_x = np.array([1.0, 0.0, 0.0])
        t_y = cross3(n, t_x)
        v_rel = (v_P if creep_state is None else v_c + cross3(omega_c, r)) + np.array([V, 0.0, 0.0])
        # the one per-contact law (railcore.contact_law): creepages, Kalker, saturation, wrench
        xi_x, xi_y, phi_sp = (float(v) for v in creepages(v_rel, omega_c, t_x, t_y, n, V))
        if gap < 0.0:
            F_x, F_y, M_z = creep_forces(coeffs.f11, coeffs.f12, coeffs.f22, coeffs.f33, xi_x, xi_y, phi_sp,
                                         N, mu, law)
        else:  # lifted wheel: no normal load, no creep force
            F_x = F_y = M_z = 0.0
        force, moment = contact_law.contact_wrench(r, t_x, t_y, n, N, F_x, F_y, M_z)
        out.append(WheelContact(s, gap, P, n, N, xi_x, xi_y, phi_sp, float(F_x), float(F_y),
                                float(M_z), force, moment))
    return out[0], out[1]


def node_pose(case, q, q_t, z_ref: float | None = None):
    """Centre, wheelset rotation (axle = 2nd axis), v_G, omega, angles and G of a node state.

    ``q``, ``q_t``: node coordinates and rates without reference values; ``z_ref`` the
    reference height of the centre (default r_0; the table's centred height for the
    tabulated contact).
    """
    q = np.asarray(q, dtype=float)
    q_t = np.asarray(q_t, dtype=float)
    centre = np.array([q[0], q[1], (case.wheelset.r_0 if z_ref is None else z_ref) + q[2]])
    angles = _REF_ANGLES + q[3:6]
    R = rotation_xyz(angles) @ _BODY_TO_WHEELSET
    Gm = angular_velocity_matrix(angles)
    omega = Gm @ q_t[3:6]
    return centre, R, q_t[0:3], omega, angles, Gm


def contact_sides(case, contact: ContactSettings, V: float, q, q_t, k_h: float | None = None,
                  forces: ContactForceModel | None = None, table=None, z_ref: float | None = None,
                  creep_state=None):
    """Both wheels' contact states at node state (q, q_t): cone model, or tabulated if ``table``.

    ``table``: a :class:`exudyn_models.profile_contact.TableContact` (tabulated contact,
    ``z_ref`` its centred height) or None (cone on knife edge, z_ref = r_0). ``creep_state``:
    (v_G, omega) for the creepages where they differ from the rates of q_t (see
    :func:`contact_wrench`).
    """
    if k_h is None and contact.law == "hertz":
        k_h = hertz_constant(case, contact)
    centre, R, v_G, omega, _, Gm = node_pose(case, q, q_t, z_ref)
    if table is None:
        return contact_wrench(case, contact, V, centre, R, v_G, omega, k_h, forces, creep_state), Gm

    def normal_force(gap, gap_t):
        return _normal_force(contact, k_h, gap, gap_t)

    if isinstance(table, PoseProfileContact):
        return pose_wrench(table, case.creep.coefficients, normal_force, V, forces, q,
                           table.z_centred if z_ref is None else z_ref, v_G, omega, creep_state), Gm
    return table_wrench(table, case.creep.coefficients, normal_force, V, forces, q,
                        table.z_centred if z_ref is None else z_ref, v_G, omega, q_t, creep_state), Gm


def generalized_contact_forces(case, contact: ContactSettings, V: float, q, q_t,
                               k_h: float | None = None, forces: ContactForceModel | None = None,
                               table=None, z_ref: float | None = None) -> np.ndarray:
    """Generalized contact forces of the six node coordinates (q, q_t without reference).

    ``forces``: saturation (per wheel, with its own normal force) and the optional flange
    spring, a lateral force ``forces.flange.force(y)`` at the centre (y = q[1], the lateral
    position relative to the track), as in the native model. ``table``: see
    :func:`contact_sides`.
    """
    (left, right), Gm = contact_sides(case, contact, V, q, q_t, k_h, forces, table, z_ref)
    F = left.force + right.force
    M = left.moment + right.moment
    Q = np.empty(6)
    Q[0:3] = F
    Q[3:6] = Gm.T @ M
    if forces is not None and forces.flange is not None:
        Q[1] += float(forces.flange.force(float(q[1])))
    return Q


# --------------------------------------------------------------------------------------
# Model building
# --------------------------------------------------------------------------------------

@dataclass
class _Params:
    """Mutable parameters read by the user function (change V without rebuilding)."""

    V: float
    calls: int = 0


@dataclass
class WheelsetModel:
    """A built Exudyn wheelset: system container, system and the item indices."""

    case: object
    contact: ContactSettings
    SC: object
    mbs: object
    node: int
    body: int
    contact_object: int
    spin_constraint: int
    params: _Params
    k_h: float | None
    user_function: object = field(repr=False)
    sensors: dict = field(default_factory=dict)
    #: "python" or "symbolic" (see :mod:`exudyn_models.symbolic_contact`)
    user_functions: str = "python"
    #: the recorded :class:`~exudyn_models.symbolic_contact.SymbolicContact` (symbolic only;
    #: owns the expression trees, keep alive with the model)
    symbolic: object = field(default=None, repr=False)
    #: nonlinear contact-force options (saturation, flange)
    forces: ContactForceModel = field(default_factory=ContactForceModel)
    #: the tabulated contact (:class:`~exudyn_models.profile_contact.TableContact`) or None (cone)
    table: object = field(default=None, repr=False)
    #: reference height of the centre, m (r_0; the table's centred height z_t(0) if tabulated)
    z_ref: float = 0.0
    #: centred rolling radius r_c, m: the spin is V / r_c (r_0 for the cone model)
    rolling_radius: float = 0.0

    @property
    def V(self) -> float:
        return self.params.V

    @property
    def Omega(self) -> float:
        return self.params.V / self.rolling_radius

    @property
    def contact_angle(self) -> float:
        """Contact angle of the centred run, rad (cone: atan gamma; tabulated: the table's)."""
        if self.table is not None:
            return self.table.contact_angle
        return self.case.wheelset.profile.contact_angle

    def sides(self, q, q_t):
        """Both wheels' contact states (left, right) at node state (q, q_t)."""
        return contact_sides(self.case, self.contact, self.params.V, q, q_t, self.k_h, self.forces,
                             self.table, self.z_ref)[0]

    def set_speed(self, V: float) -> None:
        """Change the forward speed read by the contact law and the prescribed spin rate."""
        V = float(V)
        if not (math.isfinite(V) and V > 0):
            raise ValueError(f"speed must be finite and positive (m/s), got {V!r}")
        self.params.V = V
        if self.symbolic is not None:
            self.symbolic.set_speed(V)
        self.mbs.SetObjectParameter(self.spin_constraint, "offset", V / self.rolling_radius)

    def set_state(self, q, q_t) -> None:
        """Write node coordinates and rates (no reference) to the initial and current states."""
        q = np.asarray(q, dtype=float)
        q_t = np.asarray(q_t, dtype=float)
        sd = self.mbs.systemData
        for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            sd.SetODE2Coordinates(q, cfg)
            sd.SetODE2Coordinates_t(q_t, cfg)

    def generalized_contact_forces(self, q, q_t) -> np.ndarray:
        return generalized_contact_forces(self.case, self.contact, self.params.V, q, q_t, self.k_h,
                                          self.forces, self.table, self.z_ref)

    def jacobians(self, q, q_t):
        """M, K, C and the ODE2 RHS (6 x 6 / 6) at the given node state, see :func:`solver_matrices`."""
        self.set_state(q, q_t)
        return solver_matrices(self.mbs)


def _settings():
    sim = exu.SimulationSettings()
    sim.solution.file.write = False
    sim.linearSolver.solverType = exu.LinearSolverType.EXUdense
    sim.parallel.numberOfThreads = 1  # Python user function: never more than one thread
    sim.staticSolver.verboseMode = 0
    sim.show.statistics = False
    sim.show.computationTime = False
    return sim


def solver_matrices(mbs, loads_jacobian: int = 0):
    """M, K, C and RHS of the ODE2 equations of ``mbs`` at its INITIAL state.

    ``loads_jacobian``: Exudyn's ``computeLoadsJacobian`` (0: loads not differentiated, right
    for constant loads at node positions; 2: loads at body points differentiated numerically
    with respect to their marker's coordinates, needed when they turn with the body).

    Exudyn writes the ODE2 equations as M q_tt = RHS(q, q_t) (forces on the right), and
    ``ComputeJacobianODE2RHS(mbs, f_q, f_qt, ...)`` stores f_q dRHS/dq + f_qt dRHS/dq_t;
    so K = -dRHS/dq and C = -dRHS/dq_t are obtained with the factors -1. The user function
    of the contact object is included by numerical differentiation. Constraints (the spin
    constraint) are not part of these ODE2 blocks.
    """
    sim = _settings()
    ss = exu.MainSolverStatic()
    ss.InitializeSolver(mbs, sim)
    try:
        n2 = ss.GetODE2size()
        ss.ComputeMassMatrix(mbs)
        M = np.array(ss.GetSystemMassMatrix())[:n2, :n2].copy()
        ss.ComputeJacobianODE2RHS(mbs, -1.0, 0.0, 0.0, loads_jacobian)
        K = np.array(ss.GetSystemJacobian())[:n2, :n2].copy()
        ss.ComputeJacobianODE2RHS(mbs, 0.0, -1.0, 0.0, loads_jacobian)
        C = np.array(ss.GetSystemJacobian())[:n2, :n2].copy()
        ss.ComputeODE2RHS(mbs)
        rhs = np.array(ss.GetSystemResidual())[:n2].copy()
    finally:
        ss.FinalizeSolver(mbs, sim)
    return M, K, C, rhs


USER_FUNCTIONS = ("python", "symbolic")


def _check_user_functions(user_functions: str) -> str:
    if user_functions not in USER_FUNCTIONS:
        raise ModelError(f"user_functions must be one of {USER_FUNCTIONS}, got {user_functions!r}")
    return user_functions


def _forces_of(case, forces):
    """The ContactForceModel to use: ``forces``, else the case's ``contact_forces``, else linear."""
    if forces is None:
        forces = getattr(case, "contact_forces", None) or ContactForceModel()
    if not isinstance(forces, ContactForceModel):
        raise ModelError(f"forces must be a railcore.contact_model.ContactForceModel, got {forces!r}")
    return forces


def _table_of(case, table, forces: ContactForceModel | None = None):
    """The contact geometry to use: ``table`` (ContactTable, TableContact, or ``"pose"`` for the
    body-pose contact of :mod:`exudyn_models.pose_contact`), the profile case's own table, or None."""
    hertz = forces is not None and forces.creep_coefficients == "hertz"
    if isinstance(table, str):
        if table != "pose" or case.wheelset.is_conical:
            raise ModelError(f"table: got {table!r}; the only named contact is 'pose' (the body-pose contact "
                             "of a profile case)")
        if hertz:
            raise ModelError("creep coefficients that follow the contact are tabulated: use the table contact, "
                             "not 'pose'")
        return PoseProfileContact(case)
    if isinstance(table, (TableContact, PoseProfileContact)):
        if hertz and getattr(table, "creep", None) is None:
            raise ModelError("creep_coefficients 'hertz' needs a TableContact built with its creep table")
        return table
    if table is None and case.wheelset.is_conical:
        if hertz:
            raise ModelError(f"case {case.name!r}: creep coefficients that follow the contact need real "
                             "profiles (a contact table); cones keep the case's coefficients")
        return None
    table = table_for_case(case) if table is None else table
    if not hertz:
        return TableContact(table)
    from railcore.contact_loads import case_creep_coefficients

    return TableContact(table, case_creep_coefficients(case, table))


@dataclass(frozen=True)
class WheelsetContactSetup:
    """What one wheelset's contact needs, resolved from its case (shared by the wheelset and
    the vehicle builders).

    Attributes
    ----------
    forces : ContactForceModel
        Saturation and flange (see :func:`build_wheelset`).
    table : TableContact, PoseProfileContact or None
        The tabulated contact, or None for the cone on knife edge.
    z_ref : float
        Reference height of the wheelset centre, m (r_0; the table's centred height z_t(0)).
    rolling_radius : float
        Centred rolling radius r_c, m: the spin rate is V / r_c.
    k_h : float or None
        Hertz constant, N/m^1.5 (law "hertz" only).
    """

    forces: ContactForceModel
    table: object
    z_ref: float
    rolling_radius: float
    k_h: float | None


def wheelset_contact_setup(case, contact: ContactSettings, user_functions: str = "python",
                           forces: ContactForceModel | None = None, table=None) -> WheelsetContactSetup:
    """Check ``case`` and resolve its contact (``forces``, ``table``: see :func:`build_wheelset`).

    ``case`` needs ``name``, ``origin``, ``wheelset`` and ``creep`` (and may have
    ``contact_forces``): a suspended-wheelset case, or one wheelset of a vehicle.
    """
    check_case(case, allow_profiles=True)
    _check_user_functions(user_functions)
    forces = _forces_of(case, forces)
    tab = _table_of(case, table, forces)
    w = case.wheelset
    if user_functions == "symbolic" and tab is not None:
        raise ModelError(f"case {case.name!r}: the symbolic contact user function has the cone/knife-edge "
                         "contact only; use user_functions='python' for the tabulated profile contact")
    return WheelsetContactSetup(forces=forces, table=tab,
                                z_ref=float(w.r_0 if tab is None else tab.z_centred),
                                rolling_radius=float(w.r_0 if tab is None else tab.rolling_radius),
                                k_h=hertz_constant(case, contact) if contact.law == "hertz" else None)


def add_wheelset_body(mbs, wheelset, reference_position, Omega: float):
    """Add the wheelset's rigid body (axle on the node's local z) to ``mbs``; no gravity.

    Parameters
    ----------
    wheelset : railcore.parameters.Wheelset
        Mass (kg) and inertia (kg m^2).
    reference_position : array_like (3,)
        Reference position of the centre, track axes, m.
    Omega : float
        Initial spin rate, rad/s.

    Returns
    -------
    (node, body) : item numbers.
    """
    from exudyn.utilities import RigidBodyInertia

    w = wheelset
    # inertia in body axes: local z is the axle
    inertia = RigidBodyInertia(mass=w.m_w, inertiaTensor=np.diag([w.I_x_w, w.I_z_w, w.I_y_w]))
    b = mbs.CreateRigidBody(inertia=inertia, referencePosition=[float(v) for v in reference_position],
                            referenceRotationMatrix=RotationMatrixX(-0.5 * math.pi),
                            initialAngularVelocity=[0.0, Omega, 0.0],
                            nodeType=exu.NodeType.RotationRxyz, gravity=[0.0, 0.0, 0.0],
                            returnDict=True)
    return b["nodeNumber"], b["bodyNumber"]


def add_contact_object(mbs, node: int, case, contact: ContactSettings, setup: WheelsetContactSetup,
                       params: "_Params", user_functions: str = "python", rails=None, creep_velocity: str = "material"):
    """Add the wheel-rail contact of one wheelset node as an ``ObjectGenericODE2`` force user function.

    The user function reads the speed from ``params.V`` (and counts its calls there); its ``q``
    are the node's coordinates without reference values, so the contact sees the centre's
    displacement from its reference (the knife edges and the tables do not depend on x).
    ``rails``: None (perfect track), or ``rails(t)`` giving the wheelset's displaced rails at time
    t (a :class:`exudyn_models.track_contact.RailPose`, or None for perfect track): the contact
    against them (:func:`exudyn_models.track_contact.track_generalized_forces`, ``creep_velocity``
    there; Python user functions only).

    Returns
    -------
    (contact_object, user_function, symbolic) : the object number, the Python function or the
        recorded symbolic one, and the :class:`~exudyn_models.symbolic_contact.SymbolicContact`
        (None for Python; keep it alive with the model).
    """
    forces, tab, z_ref, k_h = setup.forces, setup.table, setup.z_ref, setup.k_h

    if rails is None:
        def contact_force(mbs_, t, itemNumber, q, q_t):
            params.calls += 1
            return generalized_contact_forces(case, contact, params.V, q, q_t, k_h, forces, tab, z_ref).tolist()
    else:
        if user_functions != "python":
            raise ModelError(f"case {case.name!r}: track irregularities need the Python contact user function "
                             f"(user_functions='python'), got {user_functions!r}")
        from exudyn_models.track_contact import track_generalized_forces

        def sides_of(q, q_t, creep_state=None):
            return contact_sides(case, contact, params.V, q, q_t, k_h, forces, tab, z_ref, creep_state)

        def contact_force(mbs_, t, itemNumber, q, q_t):
            params.calls += 1
            return track_generalized_forces(sides_of, q, q_t, z_ref, rails(t), forces.flange, creep_velocity)[0].tolist()

    symbolic = None
    contact_object = mbs.AddObject(eii.ObjectGenericODE2(
        nodeNumbers=[node], massMatrix=np.zeros((6, 6)),
        forceUserFunction=contact_force if user_functions == "python" else 0,
        visualization=eii.VObjectGenericODE2(show=False)))
    if user_functions == "symbolic":
        from exudyn_models.symbolic_contact import record_contact_force
        symbolic = record_contact_force(case, contact, params.V, k_h, forces=forces)
        symbolic.attach(mbs, contact_object)
    return contact_object, (contact_force if symbolic is None else symbolic.user_function), symbolic


def add_spin_constraint(mbs, node: int, Omega: float) -> int:
    """Hold the spin rate theta3_t = Omega (rad/s): a velocity-level coordinate constraint to ground."""
    gnode = mbs.AddNode(eii.NodePointGround())
    m_ground = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=gnode, coordinate=0))
    m_spin = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=_SPIN))
    return mbs.AddObject(eii.CoordinateConstraint(markerNumbers=[m_ground, m_spin],
                                                  offset=Omega, velocityLevel=True))


def build_wheelset(case, V: float, contact: ContactSettings | None = None,
                   initial=None, user_functions: str = "python", *,
                   forces: ContactForceModel | None = None, table=None) -> WheelsetModel:
    """Build the Exudyn model of ``case`` at forward speed ``V`` (m/s).

    Parameters
    ----------
    user_functions : {"python", "symbolic"}
        The contact object's ``forceUserFunction``: the Python closure around
        :func:`generalized_contact_forces` (default) or the same law recorded as Exudyn
        symbolic expressions (:mod:`exudyn_models.symbolic_contact`; about 3x cheaper per
        call, no Python in the solver loop; ``params.calls`` is not counted).
    initial : (q, q_t) or None
        Initial node coordinates and rates (6 each, without reference values; q[2] is
        z - z_ref, angles as in the module docstring). None: centred at zero penetration,
        spin rate V / r_c.
    forces : ContactForceModel or None
        Creep saturation (per wheel, with that wheel's own normal force from the
        penetration) and the optional dead-band flange spring (a lateral force at the
        centre). None: the case's ``contact_forces`` attribute if it has one, else linear
        creep and no flange.
    table : railcore ContactTable, TableContact, "pose" or None
        Use the tabulated 2-D contact (:mod:`exudyn_models.profile_contact`) with this
        table; "pose" (profile cases): the contact found from the body's full 3-D pose at every
        evaluation (:mod:`exudyn_models.pose_contact`, slow: for linearizations and short runs). None: the case's own (refined) table for profile cases, the cone on knife
        edge for conical cases. With a table the centre's reference height is the table's
        centred height z_t(0) (q[2] = z - z_t(0)) and the spin V / r_c with r_c the
        table's centred rolling radius.
    """
    contact = ContactSettings() if contact is None else contact
    setup = wheelset_contact_setup(case, contact, user_functions, forces, table)
    V = float(V)
    if not (math.isfinite(V) and V > 0):
        raise ValueError(f"speed must be finite and positive (m/s), got {V!r}")
    forces, tab, z_ref, r_c, k_h = setup.forces, setup.table, setup.z_ref, setup.rolling_radius, setup.k_h
    w, p = case.wheelset, case.primary
    Omega = V / r_c

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(eii.ObjectGround())
    node, body = add_wheelset_body(mbs, w, [0.0, 0.0, z_ref], Omega)

    # dead axle load
    m_centre = mbs.AddMarker(eii.MarkerNodePosition(nodeNumber=node))
    mbs.AddLoad(eii.LoadForceVector(markerNumber=m_centre, loadVector=[0.0, 0.0, -w.W]))

    # primary suspension, one Cartesian spring-damper per axlebox
    k = [p.k_x_p, p.k_y_p, p.k_z_p]
    c = [p.c_x_p, p.c_y_p, p.c_z_p]
    for s in (1.0, -1.0):
        mg = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground,
                                                  localPosition=[0.0, s * p.d_p, z_ref]))
        mb = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body, localPosition=[0.0, 0.0, s * p.d_p]))
        mbs.AddObject(eii.CartesianSpringDamper(markerNumbers=[mg, mb], stiffness=k, damping=c,
                                                offset=[0.0, 0.0, 0.0]))

    params = _Params(V=V)
    contact_object, user_function, symbolic = add_contact_object(mbs, node, case, contact, setup, params,
                                                                 user_functions)
    spin_constraint = add_spin_constraint(mbs, node, Omega)
    mbs.Assemble()
    model = WheelsetModel(case=case, contact=contact, SC=SC, mbs=mbs, node=node, body=body,
                          contact_object=contact_object, spin_constraint=spin_constraint,
                          params=params, k_h=k_h, user_function=user_function,
                          user_functions=user_functions, symbolic=symbolic, forces=forces, table=tab,
                          z_ref=float(z_ref), rolling_radius=float(r_c))
    if initial is None:
        q0 = np.zeros(6)
        qt0 = np.zeros(6)
        qt0[_SPIN] = Omega
    else:
        q0, qt0 = (np.asarray(v, dtype=float) for v in initial)
    model.set_state(q0, qt0)
    return model


# --------------------------------------------------------------------------------------
# Steady state
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SteadyState:
    """Centred steady run (track axes, SI).

    Attributes
    ----------
    x, y, z : centre position (z is the absolute centre height), m.
    phi, psi : roll and yaw, rad.
    penetration : (left, right), -gap, m.
    normal_load : (left, right), N.
    q : node coordinates (6, without reference; spin angle 0).
    residual : max |RHS| of the five non-spin equations at the solution, N or N m.
    iterations : Newton iterations.
    """

    x: float
    y: float
    z: float
    phi: float
    psi: float
    penetration: tuple[float, float]
    normal_load: tuple[float, float]
    q: np.ndarray
    residual: float
    iterations: int


def _spin_rates(model: WheelsetModel) -> np.ndarray:
    qt = np.zeros(6)
    qt[_SPIN] = model.Omega
    return qt


def _nominal_penetration(case, contact: ContactSettings, k_h, contact_angle: float | None = None) -> float:
    """Penetration per wheel carrying W / (2 cos delta0) (first guess of the Newton solve)."""
    delta0 = case.wheelset.profile.contact_angle if contact_angle is None else contact_angle
    N0 = case.wheelset.W / (2.0 * math.cos(delta0))
    if contact.law == "linear":
        return N0 / contact.k_n
    return (N0 / k_h) ** (2.0 / 3.0)


def _solve_equilibrium(model: WheelsetModel, q_guess=None, rtol: float = 1e-9, max_iter: int = 30):
    """Newton on the five non-spin ODE2 equations with Exudyn's RHS and Jacobian.

    Returns (q, M, K, C, residual, iterations) with the Jacobians AT the solution.
    """
    if q_guess is None:
        q = np.zeros(6)
        q[2] = -_nominal_penetration(model.case, model.contact, model.k_h, model.contact_angle) / math.cos(
            model.contact_angle)
    else:
        q = np.array(q_guess, dtype=float)
    qt = _spin_rates(model)
    scale = model.case.wheelset.W
    for it in range(max_iter + 1):
        M, K, C, rhs = model.jacobians(q, qt)
        res = rhs[_KEEP]
        err = float(np.max(np.abs(res)))
        if err <= rtol * scale:
            return q, M, K, C, err, it
        if it == max_iter:
            break
        dq = np.linalg.solve(K[np.ix_(_KEEP, _KEEP)], res)  # RHS(q + dq) ~ RHS - K dq = 0
        q[_KEEP] += dq
    raise ModelError(f"case {model.case.name!r}: steady-state Newton did not converge at V = "
                     f"{model.V:g} m/s (max residual {err:.3e})")


def _steady_from_q(model: WheelsetModel, q, err, it) -> SteadyState:
    centre, R, v_G, omega, angles, _ = node_pose(model.case, q, _spin_rates(model), model.z_ref)
    left, right = model.sides(q, _spin_rates(model))
    axle = R[:, 1]
    psi = math.atan2(-axle[0], axle[1])
    phi = math.atan2(axle[2], math.hypot(axle[0], axle[1]))
    return SteadyState(x=float(centre[0]), y=float(centre[1]), z=float(centre[2]), phi=phi, psi=psi,
                       penetration=(-left.gap, -right.gap),
                       normal_load=(left.normal_force, right.normal_force),
                       q=np.array(q), residual=err, iterations=it)


def steady_state(case, V: float, contact: ContactSettings | None = None,
                 user_functions: str = "python", *, forces: ContactForceModel | None = None,
                 table=None) -> SteadyState:
    """Static equilibrium of the centred run at speed ``V`` (spin V / r_c set).

    ``forces``, ``table``: see :func:`build_wheelset`.
    """
    model = build_wheelset(case, V, contact, user_functions=user_functions, forces=forces, table=table)
    q, M, K, C, err, it = _solve_equilibrium(model)
    return _steady_from_q(model, q, err, it)


# --------------------------------------------------------------------------------------
# Linearization
# --------------------------------------------------------------------------------------

def linearization_forces(forces: ContactForceModel | None) -> ContactForceModel:
    """The contact-force model of a linearization: ``forces``, else linear creep without flange.

    The linear critical speed is defined with Kalker's linear law about the centred run, in both
    models; a case's ``[contact_forces]`` (saturation, flange) are for the time simulations. They
    are not a harmless extra: a coned or profiled wheel's contact carries the spin creep force
    F_y = -f12 phi_sp at the centred run, where a saturated law's tangent is below 1
    (docs/vehicle_model.md, "Exudyn model", "Steady state and linearization").
    """
    return ContactForceModel() if forces is None else forces


def _reduce(M, C, K, V) -> LinearSystem:
    idx = np.ix_(_KEEP, _KEEP)
    T = np.diag(_SIGNS)
    return LinearSystem(T @ M[idx] @ T, T @ C[idx] @ T, T @ K[idx] @ T, COORDINATES, V)


def linearize(case, V: float, contact: ContactSettings | None = None,
              user_functions: str = "python", *, forces: ContactForceModel | None = None,
              table=None) -> LinearSystem:
    """Linear system about the centred steady run, coordinates (x, y, z, phi, psi).

    phi is the roll about +x and psi the yaw about +z (track axes); the prescribed spin
    coordinate is dropped (see module docstring). ``user_functions``: see
    :func:`build_wheelset`; ``forces`` (saturation, flange; default linear creep, see
    :func:`linearization_forces`) and ``table`` (tabulated contact) as there.
    """
    model = build_wheelset(case, V, contact, user_functions=user_functions, forces=linearization_forces(forces),
                           table=table)
    q, M, K, C, err, it = _solve_equilibrium(model)
    return _reduce(M, C, K, float(V))


class CachedSpeedFamily:
    """The caching and timing of an Exudyn :class:`railcore.linear_system.SpeedFamily`.

    Subclasses set ``self._cache = {}``, ``n_linearizations = 0``, ``linearization_time = 0.0``
    and define ``_linearize(V)``; results are cached per speed (m/s), the time spent (s) summed.
    """

    def at(self, V: float) -> LinearSystem:
        V = float(V)
        hit = self._cache.get(V)
        if hit is not None:
            return hit
        t0 = time.perf_counter()
        system = self._linearize(V)
        self.linearization_time += time.perf_counter() - t0
        self.n_linearizations += 1
        if len(self._cache) > 4096:
            self._cache.clear()
        self._cache[V] = system
        return system

    def state_matrix(self, V: float) -> np.ndarray:
        return self.at(V).state_matrix()


class ExudynSpeedFamily(CachedSpeedFamily):
    """:class:`railcore.linear_system.SpeedFamily` of the Exudyn wheelset.

    The model is built once; each speed only changes the V read by the contact user
    function and the spin rate, solves the equilibrium (Newton from the nominal static
    penetration, the same guess at every speed, so that the result does not depend on the
    order of the speeds) and re-linearizes with Exudyn. Results are cached per speed.
    ``forces`` and ``table``: see :func:`build_wheelset` (profile cases use their own
    tabulated contact).
    """

    def __init__(self, case, contact: ContactSettings | None = None, user_functions: str = "python", *,
                 forces: ContactForceModel | None = None, table=None):
        check_case(case, allow_profiles=True)
        self.case = case
        self.contact = ContactSettings() if contact is None else contact
        self.coordinates = COORDINATES
        self.user_functions = _check_user_functions(user_functions)
        self._model = build_wheelset(case, 0.5 * (case.speed.V_min + case.speed.V_max), self.contact,
                                     user_functions=user_functions, forces=linearization_forces(forces),
                                     table=table)
        self.forces = self._model.forces
        self._cache: dict[float, LinearSystem] = {}
        self.n_linearizations = 0
        self.linearization_time = 0.0

    def _linearize(self, V: float) -> LinearSystem:
        self._model.set_speed(V)
        # Newton from the same nominal guess at every speed, not from the last solution: the
        # linearization then does not depend on the order in which speeds are visited (a warm
        # start moved the critical speed by 1.4e-5 relative through Exudyn's numerical Jacobians)
        q, M, K, C, err, it = _solve_equilibrium(self._model, None)
        return _reduce(M, C, K, V)


# --------------------------------------------------------------------------------------
# Time simulation
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ExudynResponse:
    """Time history (track axes, SI): centre x, y, z (absolute height), roll phi, yaw psi."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    stats: dict


def manifold_pose(case, contact: ContactSettings, y0: float, penetration, x0: float = 0.0,
                  z_guess: float | None = None, tol: float = 1e-13, model: WheelsetModel | None = None):
    """Height z and roll phi (no yaw) at lateral displacement y0 with the given gaps.

    Solves gap_left = -penetration[0], gap_right = -penetration[1] by Newton (finite
    differences) on :func:`cone_rail_contact`, or on the contact law of ``model`` if given
    (e.g. the tabulated contact). Returns (z, phi).
    """
    w = case.wheelset
    target = -np.asarray(penetration, dtype=float)

    def gaps(z, phi):
        if model is not None:
            q = np.array([x0, y0, z - model.z_ref, phi, 0.0, 0.0])
            return np.array([c.gap for c in model.sides(q, _spin_rates(model))]) - target
        R = rotation_xyz(_REF_ANGLES + np.array([phi, 0.0, 0.0])) @ _BODY_TO_WHEELSET
        G = np.array([x0, y0, z])
        return np.array([float(np.real(cone_rail_contact(G, R, s, w.r_0, w.a, w.profile.gamma).gap))
                         for s in (1, -1)]) - target

    u = np.array([w.r_0 if z_guess is None else z_guess, 0.0])
    h = 1e-7
    for _ in range(50):
        f = gaps(*u)
        if np.max(np.abs(f)) < tol:
            break
        J = np.column_stack([(gaps(u[0] + h, u[1]) - gaps(u[0] - h, u[1])) / (2 * h),
                             (gaps(u[0], u[1] + h) - gaps(u[0], u[1] - h)) / (2 * h)])
        u = u - np.linalg.solve(J, f)
    else:
        raise ModelError(f"no pose on the contact manifold found for y0 = {y0!r} m")
    return float(u[0]), float(u[1])


def run_dynamic(mbs, case, V: float, t_end: float, step: float, output_period: float, *,
                spectral_radius: float = 0.8, newton_abs_tol: float = 1e-5, modified_newton: bool = True,
                verbose: int = 0, progress=None, initial_accelerations: bool = True) -> float:
    """Integrate the assembled ``mbs`` from its initial state with generalized-alpha (fixed step).

    Options as in :func:`simulate`; ``case`` and ``V`` (m/s) only name the run in errors. Both
    ``simulate`` functions pass :func:`newton_tolerance`; the default here (1e-5 N, tight) serves a
    direct call that compares two runs of one model to rounding.
    ``initial_accelerations`` False: start from the accelerations stored in the initial state
    (a system with massless coordinates, whose M Exudyn cannot invert).
    Returns the CPU time, s; the solver stays in ``mbs.sys["dynamicSolver"]``.

    Raises
    ------
    SimulationError
        If the solver fails (names the speed and the time reached).
    """
    sim = _settings()
    ti = sim.timeIntegration
    ti.endTime = float(t_end)
    ti.numberOfSteps = max(1, int(round(t_end / step)))
    ti.verboseMode = int(verbose)
    ti.generalizedAlpha.spectralRadius = float(spectral_radius)
    ti.generalizedAlpha.computeInitialAccelerations = bool(initial_accelerations)
    ti.newton.useModifiedNewton = bool(modified_newton)
    ti.newton.absoluteTolerance = float(newton_abs_tol)
    sim.solution.sensors.writePeriod = float(output_period)

    reported = [0.0]

    def pre_step(mbs_, t):
        if progress is not None and t - reported[0] >= 0.01 * t_end:
            reported[0] = t
            progress(t / t_end)
        return True

    mbs.SetPreStepUserFunction(pre_step)
    t0 = time.perf_counter()
    # Exudyn writes its warnings (e.g. on memory allocations by user functions) to stdout, which
    # must stay clean for `--json`: console output only when verbose
    printing = exu.config.printToConsole
    exu.config.printToConsole = bool(verbose)
    try:
        mbs.SolveDynamic(sim, solverType=exu.DynamicSolverType.GeneralizedAlpha, storeSolver=True)
    except Exception as exc:  # exu.SolverError, or an error raised in the user function
        solver = mbs.sys.get("dynamicSolver")
        t_fail = solver.it.currentTime if solver is not None else float("nan")
        # keep the reason, drop the Python stack Exudyn appends to a user-function error
        reason = " ".join(line.strip() for line in str(exc).splitlines()
                          if line.strip() and not line.strip().startswith(("/", "At:", ";")))
        if "KeyboardInterrupt" in reason:  # Ctrl-C in a user function: Exudyn reports it as its error
            raise KeyboardInterrupt from None
        raise SimulationError(f"Exudyn generalized-alpha failed for case {case.name!r} at V = {V:g} m/s, "
                              f"t = {t_fail:.6g} s (of {t_end:g} s): {reason}") from exc
    finally:
        exu.config.printToConsole = printing
    return time.perf_counter() - t0


def simulate(case, V: float, y0: float, t_end: float, contact: ContactSettings | None = None,
             step: float = 1e-3, output_period: float = 1e-3, *, spectral_radius: float = 0.8,
             newton_abs_tol: float | None = None, modified_newton: bool = True,
             verbose: int = 0, user_functions: str = "python", forces: ContactForceModel | None = None,
             table=None, progress=None) -> ExudynResponse:
    """Time simulation with Exudyn's implicit generalized-alpha integrator (fixed step).

    Starts on the contact manifold: lateral displacement ``y0`` (m) with the height and roll
    at which both gaps equal the static penetration of the centred run (and its x offset),
    spin rate V / r_c (held by the velocity constraint), all other rates zero.

    Parameters
    ----------
    forces, table : see :func:`build_wheelset` (saturation and flange; tabulated contact).
    step : float
        Time step, s. Generalized-alpha is unconditionally stable; 1 ms resolves the hunting
        mode (a few Hz) well and numerically damps the stiff vertical contact modes.
    output_period : float
        Sensor storage period, s (``sim.solution.sensors.writePeriod``).
    spectral_radius : float
        Generalized-alpha rho_inf (0.8: mild damping of the contact modes only).
    newton_abs_tol : float, optional
        Newton's absolute tolerance, N; default :func:`newton_tolerance` (1e-6 of the axle load,
        the vehicle's too). Exudyn's default (1e-10) is below the rounding floor of the stiff
        contact forces (about 1e-6 in Exudyn's residual measure), which made small-amplitude
        runs cut the step again and again. Against the former fixed 1e-5 N (measured): the cone
        wheelset ``suspended_wheelset_exact`` at 40 m/s from 2 mm, 2 s at 1 ms, the same y to
        1.5e-10 m with 2 480 Newton iterations instead of 5 927; the S1002 wheelset at 60 m/s
        from 1 mm (hunting onto its flange), 0.25 ms, the same y to 3.6e-9 m over the first
        1.3 s, where the flange contact makes the run sensitive (a 0.125 ms step at the fixed
        tolerance parts from the 0.25 ms run by 0.85 mm by then), 24 440 iterations instead of
        35 499.
    user_functions : {"python", "symbolic"}
        Contact user function, see :func:`build_wheelset` (``stats["user_function_calls"]``
        is 0 for "symbolic": the recorded function is not counted).
    progress : callable, optional
        Called with the fraction of t_end done, at most every 1 % of t_end, from a pre-step user
        function (which runs even without ``progress``: it lets Python see a Ctrl-C while the
        solver is in C++, e.g. with symbolic user functions).

    Returns
    -------
    ExudynResponse
        ``stats`` holds the step count, Newton iterations, Jacobian updates, user-function
        calls, CPU time and the largest deviation of the spin rate from V / r_0.

    Raises
    ------
    SimulationError
        If the solver fails (names the speed and the time reached).
    """
    contact = ContactSettings() if contact is None else contact
    if not (t_end > 0 and step > 0 and output_period > 0):
        raise ValueError(f"t_end, step and output_period must be positive, got {t_end!r}, {step!r}, {output_period!r}")
    model = build_wheelset(case, V, contact, user_functions=user_functions, forces=forces, table=table)
    q_eq, *_ = _solve_equilibrium(model)
    eq = _steady_from_q(model, q_eq, 0.0, 0)
    z0, phi0 = manifold_pose(case, contact, y0, eq.penetration, x0=eq.x, z_guess=eq.z,
                             model=model if model.table is not None else None)
    q0 = np.zeros(6)
    q0[0], q0[1], q0[2], q0[3] = eq.x, y0, z0 - model.z_ref, phi0
    qt0 = _spin_rates(model)

    mbs = model.mbs
    sensor = {}
    for name, kind in (("pos", exu.OutputVariableType.Position),
                       ("rot", exu.OutputVariableType.RotationMatrix),
                       ("rates", exu.OutputVariableType.Coordinates_t)):
        sensor[name] = mbs.AddSensor(eii.SensorNode(nodeNumber=model.node, storeInternal=True,
                                                    writeToFile=False, outputVariableType=kind))
    mbs.Assemble()
    model.set_state(q0, qt0)

    calls0 = model.params.calls
    tol = newton_tolerance(case) if newton_abs_tol is None else float(newton_abs_tol)
    cpu = run_dynamic(mbs, case, V, t_end, step, output_period, spectral_radius=spectral_radius,
                      newton_abs_tol=tol, modified_newton=modified_newton, verbose=verbose,
                      progress=progress)
    it = mbs.sys["dynamicSolver"].it
    pos = np.asarray(mbs.GetSensorStoredData(sensor["pos"]))
    rot = np.asarray(mbs.GetSensorStoredData(sensor["rot"]))
    rates = np.asarray(mbs.GetSensorStoredData(sensor["rates"]))
    t = pos[:, 0]
    axle = rot[:, 1:].reshape(-1, 3, 3)[:, :, 2]  # third column: the body's local z (axle), track axes
    psi = np.arctan2(-axle[:, 0], axle[:, 1])
    phi = np.arctan2(axle[:, 2], np.hypot(axle[:, 0], axle[:, 1]))
    Omega = model.Omega
    stats = {
        "solver": "Exudyn generalized-alpha (implicit, fixed step; spin held by a velocity-level constraint)",
        "spectral_radius": float(spectral_radius),
        "user_functions": model.user_functions,
        "contact": "tabulated" if model.table is not None else "cone/knife-edge",
        "step": float(step),
        "steps": int(it.currentStepIndex),
        "newton_iterations": int(it.newtonStepsCount),
        "jacobian_updates": int(it.newtonJacobiCount),
        "newton_abs_tol": tol,
        "user_function_calls": model.params.calls - calls0,
        "cpu_time_s": cpu,
        "cpu_per_simulated_s": cpu / float(t_end),
        "spin_rate_error": float(np.max(np.abs(rates[:, 1 + _SPIN] - Omega))),
        "initial": {"x": eq.x, "y": float(y0), "z": z0, "phi": phi0, "penetration": eq.penetration},
    }
    return ExudynResponse(t=t, x=pos[:, 1], y=pos[:, 2], z=pos[:, 3], phi=phi, psi=psi, stats=stats)
