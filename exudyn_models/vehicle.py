"""Exudyn model of a vehicle (suspended wheelset, bogie, car) built component by component.

The topology -- which bodies move, their reference pose, every spring-damper with its arms,
stiffness, damping and static preload -- is read from :func:`railcore.vehicle_assembly.assemble`
and nothing else, so that this model and the native DeNOC one cannot disagree on it. The rest is
Exudyn's: rigid bodies, ``CartesianSpringDamper`` connectors, gravity loads, and per wheelset the
contact of :mod:`exudyn_models.wheelset` (the same builders: body with the axle on the node's
local z, ``ObjectGenericODE2`` contact user function, velocity-level spin constraint).
Derivation and conventions: ``docs/vehicle_model.md``, "Exudyn model".

Bodies (track = vehicle frame, moving at V; x forward, y left, z up)
----------------------------------------------------------------------
* Wheelset j: ``NodeRigidBodyRxyz`` with the axle on its local z (see
  :mod:`exudyn_models.wheelset`), reference centre (x_j, 0, z_ref), z_ref = r_0 (cones) or the
  contact table's centred height; node coordinates (x, y, z, theta1, theta2, theta3) =
  (x, y, z, phi, -psi, spin) to first order.
* Frames and carbody: ``NodeRigidBodyRxyz`` without reference rotation at their nominal CG;
  coordinates (x, y, z, phi, chi, psi) (Tait-Bryan x-y-z, equal to the small rotations at the
  reference). The carbody's x is held at 0 by a ``CoordinateConstraint`` to ground (the constant
  speed; the assembly gives it no x coordinate).

Force elements
--------------
Each :class:`railcore.vehicle_assembly.SpringDamper` is one ``CartesianSpringDamper`` from a
marker on its upper body (marker 0; ground for ``upper`` None) to a marker on its lower body
(marker 1) at the assembly's arms. Exudyn's force on marker 1 is
-k (p_1 - p_0 - offset) - d (v_1 - v_0) (per global axis; marker 0 gets minus it), so with
u = p - p_ref law (A1) holds for

    offset = (p_1,ref - p_0,ref) + f_0 / k          (per axis; f_0 != 0 needs k != 0),

which also absorbs the wheelset's reference height z_ref != r_0 (the assembly writes its
elements in displacements from each model's own reference). A wheelset's arms must lie on the
axle (on the spin axis: a point off it would turn with the spin).
Gravity: a ``LoadForceVector`` -m g e_z at each body's CG (no user function, so Exudyn's
Jacobians include it -- it is constant anyway). Each wheelset's rails carry W_j: its weight plus
the preloads of its primary elements.

Yaw dampers (Maxwell elements, law A2)
--------------------------------------
Each :class:`railcore.vehicle_assembly.MaxwellDamper` is two of Exudyn's own connectors in series
through a *junction*, a ``NodePoint`` with no mass at the damper's reference point: a
``CartesianSpringDamper`` spring (stiffness k along the damper's axis e only) from the junction
(marker 0) to the lower body's point (marker 1), and a ``CartesianSpringDamper`` dashpot (damping
c along e only) from the upper body's point (or ground) to the junction. With x_j the junction's
displacement along e, the dashpot's elongation is s = x_j - e . u_u, the spring's x_l - x_j =
d - s, the force on the lower body -k (d - s) e, and the junction's equation (no mass)
0 = k (d - s) - c s_dot: law (A2) exactly, no small parameter and no user function. The junction's
coordinates across e carry nothing (both connectors act along e only) and are left out. Its
coordinate along e is an ODE2 coordinate with a zero row of M: :func:`condense_massless` turns it
into the first-order state s of :class:`railcore.linear_system.FirstOrderStates` (Exudyn's
``ComputeLinearizedSystem`` would invert M; this model takes M, K, C from the solver's Jacobians
and condenses them itself). In a time run (:func:`simulate`) the same junction is integrated as
it is: generalized-alpha's Newton matrix M/(beta h^2) + C gamma/(beta h) + K is regular on its
row (c gamma/(beta h) + k), with its two coordinates across e held by ``CoordinateConstraint``s
(they carry nothing), and the start's accelerations, which Exudyn cannot solve from the singular
M, are solved on the other coordinates (:func:`consistent_accelerations`; equal to Exudyn's own
to 2e-12 NRMS without dampers, ``tests/test_yaw_damper_simulation.py``).

Coordinates of the linear systems
---------------------------------
The assembly's coordinates in its order (``"w1.x", "w1.y", "w1.psi", ..., "b1.x", ...``), then
per wheelset the two the elastic contact keeps, ``"wJ.z"`` and ``"wJ.phi"``. Wheelset yaw is
-theta2 (sign -1, the wheelset's ``_SIGNS``); every other named coordinate is its node
coordinate. The spin coordinates (held rate; the equations do not depend on the angle) and the
carbody's x (held) are dropped: their rows are constraint equations, their columns multiply
zero perturbations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

import exudyn as exu
import exudyn.itemInterface as eii

from railcore.contact_model import ContactForceModel
from railcore.errors import ModelError
from railcore.floor_points import floor_points
from railcore.linear_system import FirstOrderStates, LinearSystem
from railcore.parameters import GRAVITY, Creep, SuspendedWheelsetCase, Wheelset, WheelRailProfiles
from railcore.vehicle import SidedWheelProfiles, VehicleCase, vehicle_of_suspended_wheelset
from railcore.vehicle_assembly import CARBODY, FRAME, WHEELSET, SpringDamper, VehicleAssembly, assemble

from exudyn_models.wheelset import (
    _SPIN,
    NEWTON_LOAD_FRACTION,  # noqa: F401 (the vehicle's constant too, re-exported)
    CachedSpeedFamily,
    ContactSettings,
    WheelsetContactSetup,
    _Params,
    _nominal_penetration,
    add_contact_object,
    add_spin_constraint,
    add_wheelset_body,
    contact_sides,
    linearization_forces,
    manifold_pose,
    newton_tolerance,
    run_dynamic,
    solver_matrices,
    wheelset_contact_setup,
)

__all__ = [
    "ExudynVehicleSpeedFamily",
    "condense_massless",
    "VehicleModel",
    "VehicleResponse",
    "VehicleSteadyState",
    "as_vehicle_case",
    "build_vehicle",
    "cartesian_offset",
    "consistent_accelerations",
    "linearize",
    "newton_tolerance",
    "simulate",
    "steady_state",
]

#: Named coordinate -> (node coordinate, sign) per body kind.
_NODE_COORDINATE = {
    WHEELSET: {"x": (0, 1.0), "y": (1, 1.0), "z": (2, 1.0), "phi": (3, 1.0), "psi": (4, -1.0)},
    FRAME: {"x": (0, 1.0), "y": (1, 1.0), "z": (2, 1.0), "phi": (3, 1.0), "chi": (4, 1.0), "psi": (5, 1.0)},
}
_NODE_COORDINATE[CARBODY] = _NODE_COORDINATE[FRAME]
#: The wheelset coordinates the elastic contact adds to the assembly's.
_CONTACT_COORDINATES = ("z", "phi")


@dataclass(frozen=True)
class _WheelsetCase:
    """One wheelset of a vehicle as the per-wheelset case the contact functions read."""

    name: str
    origin: str
    wheelset: Wheelset
    creep: Creep
    contact_forces: ContactForceModel


def as_vehicle_case(case) -> VehicleCase:
    """``case`` as a :class:`railcore.vehicle.VehicleCase`: a suspended-wheelset case becomes the
    one-wheelset vehicle (:func:`railcore.vehicle.vehicle_of_suspended_wheelset`; its
    ``contact_forces`` or linear creep); a vehicle case is returned as is."""
    if isinstance(case, VehicleCase):
        return case
    if isinstance(case, SuspendedWheelsetCase):
        return VehicleCase(name=case.name, model="suspended_wheelset", vehicle=vehicle_of_suspended_wheelset(case),
                           contact_forces=getattr(case, "contact_forces", None) or ContactForceModel(),
                           speed=case.speed, kinematics=case.kinematics, origin=case.origin)
    raise ModelError(f"expected a vehicle or suspended-wheelset case, got {type(case).__name__}")


def cartesian_offset(element: SpringDamper, p_lower_ref, p_upper_ref) -> tuple[np.ndarray, np.ndarray]:
    """``CartesianSpringDamper.offset`` (m) that makes the connector follow law (A1) of ``element``.

    Parameters
    ----------
    element : railcore.vehicle_assembly.SpringDamper
    p_lower_ref, p_upper_ref : array_like (3,)
        Reference positions of the connector's markers 1 (lower body) and 0 (upper body), m.

    Returns
    -------
    offset : numpy.ndarray (3,)
        m.
    rest : numpy.ndarray (3,)
        The part of the preload no offset can carry (axes with k = 0, e.g. the suspended
        wheelset's vertical primary), N: to be applied as a constant force at the points.
    """
    k = np.asarray(element.k, dtype=float)
    f0 = np.asarray(element.preload, dtype=float)
    stiff = k != 0.0
    ratio = np.divide(f0, k, out=np.zeros(3), where=stiff)
    offset = np.asarray(p_lower_ref, dtype=float) - np.asarray(p_upper_ref, dtype=float) + ratio
    return offset, np.where(stiff, 0.0, f0)


@dataclass
class VehicleWheelset:
    """One wheelset of a built vehicle: its items and its contact (the attribute names of
    :class:`exudyn_models.wheelset.WheelsetModel` that :func:`manifold_pose` reads)."""

    name: str
    case: _WheelsetCase
    contact: ContactSettings
    setup: WheelsetContactSetup
    params: _Params
    node: int
    body: int
    contact_object: int
    spin_constraint: int
    user_function: object = field(repr=False)
    #: the recorded SymbolicContact (symbolic user functions; keep alive with the model) or None
    symbolic: object = field(default=None, repr=False)
    #: its displaced rails (:class:`exudyn_models.track_contact.TrackRails`) or None (perfect track)
    rails: object = field(default=None, repr=False)
    #: which velocities its creepages are taken from (:data:`exudyn_models.track_contact.CREEP_VELOCITIES`)
    creep_velocity: str = "material"

    @property
    def z_ref(self) -> float:
        return self.setup.z_ref

    @property
    def table(self):
        return self.setup.table

    @property
    def Omega(self) -> float:
        return self.params.V / self.setup.rolling_radius

    def sides(self, q, q_t):
        """Both wheels' contact states (left, right) at node state (q, q_t) (6 each, no reference)."""
        return self._sides_of(q, q_t)[0]

    def _sides_of(self, q, q_t, creep_state=None):
        s = self.setup
        return contact_sides(self.case, self.contact, self.params.V, q, q_t, s.k_h, s.forces, s.table, s.z_ref,
                             creep_state)

    def track_forces(self, t: float, q, q_t):
        """(Q, (Y_left, Y_right), (left, right), y_rel) of the contact user function at time ``t``
        (s) and node state (q, q_t): :func:`exudyn_models.track_contact.track_generalized_forces`
        against the wheelset's rails (perfect track without them)."""
        from exudyn_models.track_contact import track_generalized_forces

        rails = None if self.rails is None else self.rails(t)
        return track_generalized_forces(self._sides_of, q, q_t, self.setup.z_ref, rails, self.setup.forces.flange,
                                        self.creep_velocity)


@dataclass
class VehicleModel:
    """A built Exudyn vehicle.

    Attributes
    ----------
    case : VehicleCase
    assembly : VehicleAssembly
        Its exact-kinematics assembly.
    contact : ContactSettings
    SC, mbs : the Exudyn system container and system.
    params : the speed read by every contact user function (and their call count).
    wheelsets : list of VehicleWheelset
    nodes : dict
        Body name -> node number.
    connectors : dict
        Element name -> ``CartesianSpringDamper`` object number.
    coordinates : tuple of str
        Named coordinates of the linear systems (see the module docstring).
    index : numpy.ndarray of int
        Global ODE2 index of each named coordinate.
    signs : numpy.ndarray
        Sign of each named coordinate relative to its ODE2 coordinate.
    dampers : dict
        Yaw damper name -> (junction node, spring connector, dashpot connector), in the
        assembly's order.
    junction_index : numpy.ndarray of int
        Global ODE2 index of each damper junction's coordinate along the damper's axis.
    """

    case: VehicleCase
    assembly: VehicleAssembly
    contact: ContactSettings
    SC: object
    mbs: object
    params: _Params
    wheelsets: list
    nodes: dict
    connectors: dict
    coordinates: tuple
    index: np.ndarray
    signs: np.ndarray
    dampers: dict = field(default_factory=dict)
    junction_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def V(self) -> float:
        return self.params.V

    @property
    def n_ode2(self) -> int:
        return self.mbs.systemData.ODE2Size()

    def set_speed(self, V: float) -> None:
        """Change the forward speed read by the contact laws and every prescribed spin rate."""
        V = float(V)
        if not (math.isfinite(V) and V > 0):
            raise ValueError(f"speed must be finite and positive (m/s), got {V!r}")
        self.params.V = V
        for w in self.wheelsets:
            if w.symbolic is not None:
                w.symbolic.set_speed(V)
            self.mbs.SetObjectParameter(w.spin_constraint, "offset", w.Omega)

    def set_track_active(self, active: bool) -> None:
        """Switch every wheelset's displaced rails on (the run) or off (perfect track: the steady
        state); no effect without a track."""
        for w in self.wheelsets:
            if w.rails is not None:
                w.rails.active = bool(active)

    def spin_rates(self) -> np.ndarray:
        """ODE2 rates of the centred run: every spin at V / r_c, everything else at rest."""
        qt = np.zeros(self.n_ode2)
        for w in self.wheelsets:
            qt[self.mbs.GetNodeODE2Index(w.node) + _SPIN] = w.Omega
        return qt

    def set_state(self, q, q_t) -> None:
        """Write ODE2 coordinates and rates (no reference values) to the initial and current states."""
        sd = self.mbs.systemData
        for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            sd.SetODE2Coordinates(np.asarray(q, dtype=float), cfg)
            sd.SetODE2Coordinates_t(np.asarray(q_t, dtype=float), cfg)

    def jacobians(self, q, q_t):
        """M, K, C and the ODE2 RHS (full ODE2 size) at the state (q, q_t)."""
        self.set_state(q, q_t)
        return solver_matrices(self.mbs, loads_jacobian=2)

    def named(self, q) -> dict:
        """Named coordinates of an ODE2 vector (m, rad), e.g. ``{"w1.y": ..., "b1.psi": ...}``."""
        q = np.asarray(q, dtype=float)
        return dict(zip(self.coordinates, (self.signs * q[self.index]).tolist()))

    @property
    def solved(self) -> np.ndarray:
        """Global ODE2 indices of the steady-state equations: the named coordinates, then the
        damper junctions'."""
        return np.concatenate([self.index, self.junction_index])

    def reduce(self, M, C, K) -> LinearSystem:
        """The linear system in the named coordinates from full ODE2 matrices, the yaw dampers'
        junctions condensed into first-order states (:func:`condense_massless`)."""
        T = np.diag(self.signs)
        if not self.dampers:
            idx = np.ix_(self.index, self.index)
            return LinearSystem(T @ M[idx] @ T, T @ C[idx] @ T, T @ K[idx] @ T, self.coordinates, self.V)
        n = self.index.size
        keep = self.solved
        idx = np.ix_(keep, keep)
        # named coordinates with their signs; the junction coordinates as they are (+ along e)
        P = np.diag(np.concatenate([self.signs, np.ones(self.junction_index.size)]))
        return condense_massless(P @ M[idx] @ P, P @ C[idx] @ P, P @ K[idx] @ P, n, self.coordinates,
                                 tuple(self.dampers), self.V)


class _SideCoefficients:
    """Frozen linear creep coefficients per contact (left, right) in the interface of the contact
    table's ``creep`` (:class:`exudyn_models.profile_contact.TableContact`: ``at(y, s, N)``), so
    that each wheel reads its own (``Vehicle.creep[j]``: different profiles, different Hertz
    contacts) and nothing else changes in the tabulated contact law."""

    def __init__(self, left, right):
        self._sides = {1: left.coefficients, -1: right.coefficients}

    def at(self, y, s, N):
        return self._sides[s]


def _wheelset_cases(case: VehicleCase) -> list[tuple[_WheelsetCase, object]]:
    """Per wheelset: its case for the contact functions and its contact table (None: the case's own
    table or the cone model).

    A wheelset with a different profile per side (:class:`railcore.vehicle.SidedWheelProfiles`)
    gets the asymmetric pair's table (:mod:`railcore.geometry.sided_contact`, the native model's
    too); one whose two contacts have different creep coefficients gets them per contact
    (:class:`_SideCoefficients`). Its case carries the left pair as its profile: the contact
    functions read the geometry from the table only (and the profile's kind for the checks).
    """
    from exudyn_models.profile_contact import TableContact, table_for_case

    v = case.vehicle
    out = []
    for j, (w, creep) in enumerate(zip(v.wheelsets, v.creep), start=1):
        sided = isinstance(w.profile, SidedWheelProfiles)
        if not (sided or isinstance(w.profile, WheelRailProfiles) or w.is_conical):
            raise ModelError(f"case {case.name!r}: wheelset w{j}: unknown wheel/rail profile {type(w.profile).__name__}")
        uneven_creep = creep.left != creep.right
        hertz = case.contact_forces is not None and case.contact_forces.creep_coefficients == "hertz"
        if (sided or uneven_creep) and hertz:
            raise ModelError(f"case {case.name!r}: wheelset w{j}: creep coefficients that follow the contact "
                             "(creep_coefficients = 'hertz') are not built for a wheelset whose two wheels differ; "
                             "use each side's frozen coefficients (creep_coefficients = 'frozen')")
        if uneven_creep and w.is_conical:
            raise ModelError(f"case {case.name!r}: wheelset w{j} has cones and different creep coefficients on its "
                             "two contacts; the Exudyn cone contact takes one set (give the cones as a tabulated "
                             "profile pair)")
        wheelset = replace(w, profile=w.profile.left) if sided else w
        wc = _WheelsetCase(f"{case.name}.w{j}", case.origin, wheelset, creep.left, case.contact_forces)
        table = None
        if sided or uneven_creep:
            geometry = w.profile.table() if sided else table_for_case(wc)
            table = TableContact(geometry, _SideCoefficients(creep.left, creep.right) if uneven_creep else None)
        out.append((wc, table))
    return out


def _local_arm(kind: str, arm, name: str) -> list[float]:
    """A body-fixed arm (vehicle axes at the reference) in the node's local axes."""
    arm = np.asarray(arm, dtype=float)
    if kind != WHEELSET:
        return arm.tolist()
    if abs(arm[0]) > 1e-12 or abs(arm[2]) > 1e-12:
        raise ModelError(f"{name}: the attachment point {arm.tolist()} m on the wheelset is off the axle; a point "
                         "off the spin axis turns with the spin (put h_p at the axle height r_0)")
    # node local axes: x -> track x, y -> track -z, z (axle) -> track y
    return [arm[0], -arm[2], arm[1]]


def build_vehicle(case, V: float, contact: ContactSettings | None = None, *,
                  forces: ContactForceModel | None = None, user_functions: str = "python",
                  track=None, creep_velocity: str = "material") -> VehicleModel:
    """Build the Exudyn model of a vehicle case at forward speed ``V`` (m/s), in its reference pose.

    Parameters
    ----------
    case : VehicleCase or SuspendedWheelsetCase
        A bogie or car case, or a suspended wheelset (built as the one-wheelset vehicle).
    V : float
        Forward speed, m/s.
    contact : ContactSettings or None
        Elastic normal contact of every wheel (default ``ContactSettings()``).
    forces : ContactForceModel or None
        Saturation and flange of every wheelset; None: the case's ``contact_forces``.
    user_functions : {"python", "symbolic"}
        The contact user function of each wheelset (symbolic: cones only), as in
        :func:`exudyn_models.wheelset.build_wheelset`.
    track : railcore.track_input.TrackInput or None
        Track irregularities: each wheelset's contact against its rails displaced at
        s_j = s0 + V t + (a_j - a_lead) (:mod:`exudyn_models.track_contact`; Python user functions).
        The rails start inactive (perfect track) until ``set_track_active(True)``.
    creep_velocity : {"material", "rail_geometry"}
        Which velocities the creepages are taken from on the displaced rails, eq. (X2) of
        :mod:`exudyn_models.track_contact` ("material": the native model's).

    Returns
    -------
    VehicleModel
        State: the reference pose (every node coordinate 0), spins at V / r_c.
    """
    case = as_vehicle_case(case)
    contact = ContactSettings() if contact is None else contact
    assembly = assemble(case.vehicle, "exact")
    wcases = _wheelset_cases(case)
    V = float(V)
    if not (math.isfinite(V) and V > 0):
        raise ValueError(f"speed must be finite and positive (m/s), got {V!r}")

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(eii.ObjectGround())
    params = _Params(V=V)
    if track is not None:
        from exudyn_models.track_contact import CREEP_VELOCITIES, TrackRails
        from railcore.track_input import wheelset_arms

        if creep_velocity not in CREEP_VELOCITIES:
            raise ModelError(f"creep_velocity must be one of {CREEP_VELOCITIES}, got {creep_velocity!r}")
        arms = wheelset_arms(assembly)
    tables: dict = {}  # one contact table per distinct profile pair (equal wheelsets share it)
    nodes, bodies, reference, wheelsets = {}, {}, {}, []
    for b in assembly.bodies:
        if b.kind == WHEELSET:
            wc, own = wcases[b.index - 1]
            key = wc.wheelset.profile if own is None and isinstance(wc.wheelset.profile, WheelRailProfiles) else None
            table = own if own is not None else (tables.get(key) if key is not None else None)
            setup = wheelset_contact_setup(wc, contact, user_functions, forces, table)
            if key is not None:
                tables[key] = setup.table
            position = np.array([b.position[0], b.position[1], setup.z_ref])
            Omega = V / setup.rolling_radius
            node, body = add_wheelset_body(mbs, wc.wheelset, position, Omega)
            rails = None if track is None else TrackRails(track, arms[len(wheelsets)], params)
            obj, uf, symbolic = add_contact_object(mbs, node, wc, contact, setup, params, user_functions, rails,
                                                   creep_velocity)
            spin = add_spin_constraint(mbs, node, Omega)
            vw = VehicleWheelset(b.name, wc, contact, setup, params, node, body, obj, spin, uf, symbolic, rails,
                                 creep_velocity)
            wheelsets.append(vw)
        else:
            position = np.asarray(b.position, dtype=float)
            rb = mbs.CreateRigidBody(inertia=_inertia(b), referencePosition=position.tolist(),
                                     nodeType=exu.NodeType.RotationRxyz, gravity=[0.0, 0.0, 0.0], returnDict=True)
            node, body = rb["nodeNumber"], rb["bodyNumber"]
        nodes[b.name], bodies[b.name], reference[b.name] = node, body, position
        marker = mbs.AddMarker(eii.MarkerNodePosition(nodeNumber=node))
        mbs.AddLoad(eii.LoadForceVector(markerNumber=marker, loadVector=[0.0, 0.0, -b.mass * GRAVITY]))
        if b.kind == CARBODY:
            gnode = mbs.AddNode(eii.NodePointGround())
            mbs.AddObject(eii.CoordinateConstraint(markerNumbers=[
                mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=gnode, coordinate=0)),
                mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=node, coordinate=0))]))

    kinds = {b.name: b.kind for b in assembly.bodies}
    connectors = {}

    def markers(e):
        """Markers 0 (upper body or ground) and 1 (lower body) at the element's points, and their
        reference positions (m)."""
        if e.upper is None:
            p0 = np.asarray(e.arm_upper, dtype=float)
            m0 = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground, localPosition=p0.tolist()))
        else:
            m0 = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=bodies[e.upper],
                                                      localPosition=_local_arm(kinds[e.upper], e.arm_upper, e.name)))
            p0 = reference[e.upper] + e.arm_upper
        m1 = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=bodies[e.lower],
                                                  localPosition=_local_arm(kinds[e.lower], e.arm_lower, e.name)))
        return m0, p0, m1, reference[e.lower] + e.arm_lower

    for e in assembly.elements:
        m0, p0, m1, p1 = markers(e)
        offset, rest = cartesian_offset(e, p1, p0)
        connectors[e.name] = mbs.AddObject(eii.CartesianSpringDamper(
            markerNumbers=[m0, m1], stiffness=np.asarray(e.k, dtype=float).tolist(),
            damping=np.asarray(e.c, dtype=float).tolist(), offset=offset.tolist()))
        if np.any(rest != 0.0):
            # a body-point load turns with the body: linearized with the loads Jacobian (jacobians())
            mbs.AddLoad(eii.LoadForceVector(markerNumber=m1, loadVector=rest.tolist()))
            if e.upper is not None:
                mbs.AddLoad(eii.LoadForceVector(markerNumber=m0, loadVector=(-rest).tolist()))
    dampers, junction_index = {}, []
    for d in assembly.dampers:
        axis = _damper_axis(d)
        m0, p0, m1, p1 = markers(d)
        # the junction between spring and dashpot: a point with no mass and no object of its own
        # (its equation is the two connectors' force balance, first order in its displacement)
        junction = mbs.AddNode(eii.NodePoint(referenceCoordinates=p1.tolist()))
        mj = mbs.AddMarker(eii.MarkerNodePosition(nodeNumber=junction))
        e = np.abs(axis)
        spring = mbs.AddObject(eii.CartesianSpringDamper(
            markerNumbers=[mj, m1], stiffness=(d.k * e).tolist(), damping=[0.0, 0.0, 0.0], offset=[0.0, 0.0, 0.0]))
        # offset p_j,ref - p_0,ref: the dashpot has no stiffness, so it only documents the geometry
        dashpot = mbs.AddObject(eii.CartesianSpringDamper(
            markerNumbers=[m0, mj], stiffness=[0.0, 0.0, 0.0], damping=(d.c * e).tolist(),
            offset=(p1 - p0).tolist()))
        dampers[d.name] = (junction, spring, dashpot)
        junction_index.append((junction, int(np.argmax(e))))
    mbs.Assemble()

    names, index, signs = [], [], []
    extra = [f"{w.name}.{c}" for w in wheelsets for c in _CONTACT_COORDINATES]
    for name in assembly.coordinates + tuple(extra):
        body_name, coordinate = name.rsplit(".", 1)  # a trainset's bodies are c<i>.w1, ...
        local, sign = _NODE_COORDINATE[kinds[body_name]][coordinate]
        names.append(name)
        index.append(mbs.GetNodeODE2Index(nodes[body_name]) + local)
        signs.append(sign)
    junction_index = np.array([mbs.GetNodeODE2Index(j) + a for j, a in junction_index], dtype=int)
    model = VehicleModel(case=case, assembly=assembly, contact=contact, SC=SC, mbs=mbs, params=params,
                         wheelsets=wheelsets, nodes=nodes, connectors=connectors, coordinates=tuple(names),
                         index=np.array(index, dtype=int), signs=np.array(signs), dampers=dampers,
                         junction_index=junction_index)
    model.set_state(np.zeros(model.n_ode2), model.spin_rates())
    return model


def _damper_axis(damper) -> np.ndarray:
    """The damper's axis e, which must be a vehicle axis (``CartesianSpringDamper`` acts per
    global axis: along a coordinate axis it is law A2 exactly)."""
    axis = np.asarray(damper.axis, dtype=float)
    if np.count_nonzero(axis) != 1 or np.max(np.abs(axis)) != 1.0:
        raise ModelError(f"{damper.name}: the Exudyn vehicle builds Maxwell elements along a vehicle axis, got "
                         f"the axis {axis.tolist()}")
    return axis


def condense_massless(M, C, K, n: int, coordinates, names, V: float) -> LinearSystem:
    """The linear system of n coordinates q and m massless junction coordinates z, exactly.

    The junction rows have no mass (M[n:, :] = M[:, n:] = 0), so they are first order:

        C_zz z' + C_zq q' + K_zq q + K_zz z = 0.

    With T = -C_zz^-1 C_zq (the dashpots' upper-point displacements along e, since C_zq = -c
    d(e . u_u)/dq) the state s = z - T q is each dashpot's elongation, and

        s' = G q + E s,        G = -C_zz^-1 (K_zq + K_zz T),   E = -C_zz^-1 K_zz,   H = 0,
        M q'' + (C_qq + C_qz T) q' + (K_qq + K_qz T + C_qz G) q + (K_qz + C_qz E) s = 0,

    the (q, q', s) form of :class:`railcore.linear_system.FirstOrderStates` (substitute z = s +
    T q, z' = s' + T q' in the q rows and s' from the z rows). No approximation: the junction's
    equation is exactly first order.

    Parameters
    ----------
    M, C, K : (n + m, n + m) array_like
        kg, N s/m, N/m (and rotational), the named coordinates first.
    n : int
    coordinates : tuple of str
        The n names.
    names : tuple of str
        The m states' names (the dampers').
    V : float
        Speed of the linearization, m/s.

    Raises
    ------
    ModelError
        If a junction row or column has mass (more than 1e-12 of the largest entry of M).
    """
    M, C, K = (np.asarray(X, dtype=float) for X in (M, C, K))
    if np.max(np.abs(M[n:, :]), initial=0.0) > 1e-12 * np.max(np.abs(M)) or \
            np.max(np.abs(M[:, n:]), initial=0.0) > 1e-12 * np.max(np.abs(M)):
        raise ModelError("condense_massless: the junction coordinates have mass")
    q, z = slice(0, n), slice(n, None)
    T = -np.linalg.solve(C[z, z], C[z, q])
    G = -np.linalg.solve(C[z, z], K[z, q] + K[z, z] @ T)
    E = -np.linalg.solve(C[z, z], K[z, z])
    C_q = C[q, q] + C[q, z] @ T
    K_q = K[q, q] + K[q, z] @ T + C[q, z] @ G
    F = K[q, z] + C[q, z] @ E
    states = FirstOrderStates(tuple(names), F, G, np.zeros_like(G), E)
    return LinearSystem(M[q, q], C_q, K_q, coordinates, V, states)


def _inertia(body):
    from exudyn.utilities import RigidBodyInertia

    return RigidBodyInertia(mass=body.mass, inertiaTensor=np.diag(body.inertia))


# --------------------------------------------------------------------------------------------------
# Steady state and linearization
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class VehicleSteadyState:
    """The centred steady run of a vehicle.

    Attributes
    ----------
    q : numpy.ndarray
        ODE2 coordinates (no reference values; spin angles 0).
    displacement : dict
        Named coordinates at the solution (m, rad), from each body's reference pose.
    residual : float
        max |RHS| over the solved equations, N or N m.
    iterations : int
        Newton iterations.
    """

    q: np.ndarray
    displacement: dict
    residual: float
    iterations: int

    def wheelset_offsets(self) -> dict[str, dict[str, float]]:
        """Per wheelset (``"w1"`` ..): lateral offset ``"y"`` (m), yaw ``"psi"`` and roll ``"phi"``
        (rad), as the native :meth:`native_model.vehicle.steady_state.SteadyState.wheelset_offsets`."""
        # by the body's own name after any car prefix ("c2.w1" of a trainset), in model order
        names = list(dict.fromkeys(c.rpartition(".")[0] for c in self.displacement
                                   if c.rpartition(".")[0].rpartition(".")[2].startswith("w")))
        return {w: {k: float(self.displacement[f"{w}.{k}"]) for k in ("y", "psi", "phi")} for w in names}

    @property
    def centred(self) -> bool:
        """Every body's lateral coordinates (y, roll phi, yaw psi) within ``CENTRED_TOL`` (1e-9 m or
        rad) of the reference: a laterally centred run. (The elastic contact always moves x and z: the
        wheels sink by the penetration and their longitudinal creep pulls the vehicle back.)"""
        return all(abs(v) <= CENTRED_TOL for c, v in self.displacement.items() if c.rpartition(".")[2] in ("y", "phi", "psi"))


#: A run counts as laterally centred when every y, phi, psi is below this (m, rad).
CENTRED_TOL = 1e-9


def _initial_guess(model: VehicleModel) -> np.ndarray:
    # Every wheelset lowered by its nominal penetration (as the wheelset's own Newton starts);
    # the bodies above at the reference: the springs are linear, Newton takes them in one step.
    # A wheelset whose two wheels differ rests rolled at y = 0 (the table's rigid roll phi_t(0),
    # zero for a symmetric pair): start there, or the larger wheel starts a fraction of a mm deep
    # in its rail.
    q = np.zeros(model.n_ode2)
    for w in model.wheelsets:
        angle = w.table.contact_angle if w.table is not None else w.case.wheelset.profile.contact_angle
        i = model.mbs.GetNodeODE2Index(w.node)
        q[i + 2] = -_nominal_penetration(w.case, model.contact, w.setup.k_h, angle) / math.cos(angle)
        if w.table is not None:
            q[i + 3] = w.table.rigid_pose(0.0)[1]
    return q


def _solve_equilibrium(model: VehicleModel, rtol: float = 1e-9, max_iter: int = 30):
    """Newton on the ODE2 equations of the named coordinates with Exudyn's RHS and Jacobian.

    Returns (q, M, K, C, residual, iterations), the Jacobians AT the solution. Tolerance: rtol
    times the total load on the rails (N).
    """
    q = _initial_guess(model)
    qt = model.spin_rates()
    keep = model.solved  # the damper junctions find their place too (no force at rest)
    scale = float(sum(w.W for w in model.case.vehicle.wheelsets))
    for it in range(max_iter + 1):
        M, K, C, rhs = model.jacobians(q, qt)
        err = float(np.max(np.abs(rhs[keep])))
        if err <= rtol * scale:
            return q, M, K, C, err, it
        if it == max_iter:
            break
        q[keep] += np.linalg.solve(K[np.ix_(keep, keep)], rhs[keep])  # RHS(q + dq) ~ RHS - K dq = 0
    raise ModelError(f"case {model.case.name!r}: steady-state Newton did not converge at V = {model.V:g} m/s "
                     f"(max residual {err:.3e})")


def steady_state(case, V: float, contact: ContactSettings | None = None, **options) -> VehicleSteadyState:
    """Static equilibrium of the centred run at ``V`` (m/s); ``options``: see :func:`build_vehicle`."""
    model = build_vehicle(case, V, contact, **options)
    q, M, K, C, err, it = _solve_equilibrium(model)
    return VehicleSteadyState(q=q, displacement=model.named(q), residual=err, iterations=it)


def _linear_creep(options: dict) -> dict:
    """``options`` with ``forces`` defaulting to linear creep without flange (``ContactForceModel()``).

    The linearization is about the centred run with Kalker's linear law and the case's creep
    coefficients, as the native model's (:func:`native_model.vehicle.model.vehicle_model`) and
    the wheelsets' (:func:`native_model.wheelset.linearization.linearize`); the case's
    ``[contact_forces]`` (saturation, flange) are for the time simulation. They are not a
    harmless extra: at the centred run every contact of a coned or profiled wheel carries the
    spin creep force F_y = -f12 phi_sp (an opposite pair, e.g. +-4.8 kN on the cone bogie),
    where the saturated law's tangent is eps(u) < 1 (longitudinal) and (1 - u/3)^2 (lateral),
    u = |F| / (mu N): 0.905 and 0.81 there, 8 % off the critical speed (docs/vehicle_model.md).
    """
    options = dict(options)
    options["forces"] = linearization_forces(options.get("forces"))
    return options


def linearize(case, V: float, contact: ContactSettings | None = None, **options) -> LinearSystem:
    """Linear system about the centred steady run at ``V`` (m/s), in the named coordinates.

    ``options``: see :func:`build_vehicle`, except that ``forces`` defaults to linear creep
    without flange (``ContactForceModel()``, the linear critical speed's law, as the native
    model's; pass ``forces=case.contact_forces`` for the tangent of the saturated law).
    Coordinates: the assembly's, then ``"wJ.z"``, ``"wJ.phi"`` per wheelset (module docstring).
    """
    model = build_vehicle(case, V, contact, **_linear_creep(options))
    q, M, K, C, err, it = _solve_equilibrium(model)
    return model.reduce(M, C, K)


class ExudynVehicleSpeedFamily(CachedSpeedFamily):
    """:class:`railcore.linear_system.SpeedFamily` of the Exudyn vehicle.

    ``options``: see :func:`build_vehicle`; ``forces`` defaults to linear creep without flange,
    as in :func:`linearize`. Built once; each speed changes the V read by the contact user
    functions and the spin rates,
    solves the equilibrium from the same nominal guess (so that the result does not depend on
    the order of the speeds, as :class:`exudyn_models.wheelset.ExudynSpeedFamily`) and
    re-linearizes. Cached per speed. ``linearization_time`` (s) and ``n_linearizations`` count
    the work.
    """

    def __init__(self, case, contact: ContactSettings | None = None, **options):
        case = as_vehicle_case(case)
        self.case = case
        self.contact = ContactSettings() if contact is None else contact
        self._model = build_vehicle(case, 0.5 * (case.speed.V_min + case.speed.V_max), self.contact,
                                    **_linear_creep(options))
        self.coordinates = self._model.coordinates
        self._cache: dict[float, LinearSystem] = {}
        self.n_linearizations = 0
        self.linearization_time = 0.0

    @property
    def model(self) -> VehicleModel:
        return self._model

    @property
    def n_states(self) -> int:
        """Size of the state [q; q'; s]: 2n plus one first-order state per yaw damper."""
        return 2 * len(self.coordinates) + len(self._model.dampers)

    def _linearize(self, V: float) -> LinearSystem:
        self._model.set_speed(V)
        q, M, K, C, err, it = _solve_equilibrium(self._model)
        return self._model.reduce(M, C, K)

    def steady_state(self, V: float) -> VehicleSteadyState:
        """The Newton steady state the family linearizes about at ``V`` (m/s), with its contact law
        (linear creep by default): centred for a symmetric vehicle (laterally; the elastic contact
        moves x and z), off centre for an uneven one."""
        self._model.set_speed(V)
        q, M, K, C, err, it = _solve_equilibrium(self._model)
        return VehicleSteadyState(q=q, displacement=self._model.named(q), residual=err, iterations=it)


# --------------------------------------------------------------------------------------------------
# Time simulation
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class VehicleResponse:
    """Time history of a vehicle run (vehicle axes, SI).

    Attributes
    ----------
    t : numpy.ndarray
        s.
    y, psi : dict of str to numpy.ndarray
        Per wheelset (``"w1"`` ..): lateral displacement of the centre (m) and yaw (rad), vehicle
        axes; on irregular track y is relative to the wheelset's rails (in the rail frame of eq.
        T8, as the native model's coordinate, T9), psi stays the yaw in vehicle axes.
    stats : dict
        Steps, Newton iterations, user-function calls, CPU time, the initial pose of w1.
    damper_force : dict of str to numpy.ndarray
        Per yaw damper (``"yaw_damper.b1.left"``): its axial force on the frame, N (the series
        spring's, -k (d - s); the native ``VehicleResponse.series`` name and sign).
    floor : tuple of railcore.floor_points.FloorPoint
        The carbody floor points (the native model's, one definition; empty without a carbody).
    floor_acceleration : numpy.ndarray (n, n_points, 3) or None
        Their accelerations (x, y, z; vehicle axes, no gravity), m/s^2: Exudyn's body-point
        acceleration sensors on the carbody.
    guiding : dict of str to numpy.ndarray (n, 2)
        Per wheelset: (Y_left, Y_right), the lateral forces of the rails on its wheels in the track
        plane (+y left, flange included), N: the contact user function's
        (:func:`exudyn_models.track_contact.track_generalized_forces`) at the stored states.
    frame_points : tuple of railcore.floor_points.FramePoint
        The bogie-frame points above the wheelsets (the native model's, one definition).
    frame_acceleration : numpy.ndarray (n, n_points, 3) or None
        Their accelerations (vehicle axes, no gravity), m/s^2: body-point acceleration sensors.
    """

    t: np.ndarray
    y: dict
    psi: dict
    stats: dict
    damper_force: dict = field(default_factory=dict)
    floor: tuple = ()
    floor_acceleration: np.ndarray | None = None
    guiding: dict = field(default_factory=dict)
    frame_points: tuple = ()
    frame_acceleration: np.ndarray | None = None

    def series(self, name: str) -> np.ndarray:
        """An output by the native :meth:`native_model.vehicle.response.VehicleResponse.series`
        name (:meth:`names`): ``"w1.y"``, ``"w1.psi"`` (m, rad), ``"yaw_damper.b1.left"`` (N),
        ``"floor.mid.ay"``, ``"b1.w1.ay"`` (m/s^2), ``"w1.Y_left"``, ``"w1.Y_right"``,
        ``"w1.sum_Y"`` (N)."""
        parts = name.split(".")
        if len(parts) == 2 and parts[1] in ("y", "psi") and parts[0] in self.y:
            return (self.y if parts[1] == "y" else self.psi)[parts[0]]
        if len(parts) == 2 and parts[0] in self.guiding and parts[1] in _GUIDING:
            Y = self.guiding[parts[0]]
            return Y[:, 0] + Y[:, 1] if parts[1] == "sum_Y" else Y[:, _GUIDING.index(parts[1])]
        if name in self.damper_force:
            return self.damper_force[name]
        points = [p.name for p in self.floor]
        if (len(parts) == 3 and parts[0] == "floor" and parts[1] in points and parts[2] in ("ax", "ay", "az")
                and self.floor_acceleration is not None):
            return self.floor_acceleration[:, points.index(parts[1]), "xyz".index(parts[2][1])]
        frame = [p.name for p in self.frame_points]
        if (len(parts) == 3 and ".".join(parts[:2]) in frame and parts[2] in ("ax", "ay", "az")
                and self.frame_acceleration is not None):
            return self.frame_acceleration[:, frame.index(".".join(parts[:2])), "xyz".index(parts[2][1])]
        raise KeyError(f"no output {name!r}; the outputs are {self.names()}")

    def names(self) -> list[str]:
        """Every name :meth:`series` takes."""
        out = [f"{w}.{c}" for w in self.y for c in ("y", "psi")]
        out += [f"{w}.{c}" for w in self.guiding for c in _GUIDING]
        out += list(self.damper_force)
        if self.floor_acceleration is not None:
            out += [f"floor.{p.name}.a{a}" for p in self.floor for a in "xyz"]
        if self.frame_acceleration is not None:
            out += [f"{p.name}.a{a}" for p in self.frame_points for a in "xyz"]
        return out


#: The guiding-force outputs per wheelset (``"w1.Y_left"``, ...).
_GUIDING = ("Y_left", "Y_right", "sum_Y")


def _body_of(mbs, node: int) -> int:
    """The rigid body object on ``node``."""
    for i in range(mbs.systemData.NumberOfObjects()):
        o = mbs.GetObject(i)
        if o["objectType"] == "RigidBody" and int(o["nodeNumber"]) == int(node):
            return i
    raise ModelError(f"no rigid body on node {node}")


def _held_coordinates(mbs) -> np.ndarray:
    """Global ODE2 indices that a ``CoordinateConstraint`` to ground holds (at a constant value or
    rate: zero acceleration): the spins, the carbody's x, the damper junctions' cross coordinates.

    Raises
    ------
    ModelError
        For any other kind of constraint (its reactions would couple the accelerations).
    """
    held = []
    for i in range(mbs.systemData.NumberOfObjects()):
        o = mbs.GetObject(i)
        kind = o["objectType"]
        if kind == "ConnectorCoordinate":
            for k in o["markerNumbers"]:
                marker = mbs.GetMarker(k)
                node = marker["nodeNumber"]
                if mbs.GetNode(node)["nodeType"] != "PointGround":
                    held.append(mbs.GetNodeODE2Index(node) + marker["coordinate"])
        elif "Joint" in kind or ("Constraint" in kind and kind != "ConnectorCoordinate"):
            raise ModelError(f"consistent_accelerations: constraint object {i} ({kind}) is not a coordinate held "
                             "against ground")
    return np.array(sorted(set(held)), dtype=int)


def consistent_accelerations(model: VehicleModel, q, q_t) -> np.ndarray:
    """ODE2 accelerations at (q, q_t) (no reference values) for the start of a time run.

    M a = RHS (Exudyn's own M and RHS, :func:`exudyn_models.wheelset.solver_matrices`) on every
    coordinate neither held (:func:`_held_coordinates`: zero acceleration) nor a yaw damper's
    junction; a junction has no mass, its equation is first order and fixes its rate, not an
    acceleration (0 here: started with its dashpot at rest and the bodies at rest, its rate's
    derivative k (x_l' - z') / c is 0). Without dampers this is what Exudyn's
    ``computeInitialAccelerations`` solves.
    """
    M, _, _, rhs = model.jacobians(q, q_t)
    skip = set(_held_coordinates(model.mbs).tolist())
    for junction, _, _ in model.dampers.values():
        i0 = model.mbs.GetNodeODE2Index(junction)
        skip.update(range(i0, i0 + 3))
    free = np.array([i for i in range(model.n_ode2) if i not in skip], dtype=int)
    a = np.zeros(model.n_ode2)
    a[free] = np.linalg.solve(M[np.ix_(free, free)], rhs[free])
    return a


def _hold_junctions(model: VehicleModel) -> None:
    """Hold each damper junction's two coordinates across its axis at their reference (both
    connectors act along the axis only: these rows are empty, and a time integrator's Newton
    matrix would be singular there)."""
    mbs = model.mbs
    ground = mbs.AddNode(eii.NodePointGround())
    g = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    for (junction, _, _), damper in zip(model.dampers.values(), model.assembly.dampers):  # the assembly's order
        along = int(np.argmax(np.abs(_damper_axis(damper))))
        for a in range(3):
            if a != along:
                mbs.AddObject(eii.CoordinateConstraint(markerNumbers=[
                    g, mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=junction, coordinate=a))]))


def simulate(case, V: float, y0: float, t_end: float, contact: ContactSettings | None = None,
             step: float = 1e-3, output_period: float = 1e-3, *, spectral_radius: float = 0.8,
             newton_abs_tol: float | None = None, modified_newton: bool = True, verbose: int = 0,
             forces: ContactForceModel | None = None, progress=None,
             floor_height: float | None = None, track=None, creep_velocity: str = "material") -> VehicleResponse:
    """Time response of the vehicle from a lateral offset ``y0`` (m) of the leading wheelset w1.

    Starts from the centred steady run at ``V`` (m/s) with w1 moved to y0 on its contact manifold
    (the height and roll at which both its gaps keep their static penetration, as
    :func:`exudyn_models.wheelset.simulate`); every other body at its steady pose, all rates
    zero except the spins, every yaw damper's dashpot at rest (the steady state's junction).
    Integration: :func:`exudyn_models.wheelset.run_dynamic` (generalized-alpha, fixed ``step`` s;
    the options are documented there and in :func:`exudyn_models.wheelset.simulate`; Newton's
    absolute tolerance ``newton_abs_tol`` in N, default :func:`newton_tolerance`); with yaw
    dampers the massless junctions are integrated as they are (module docstring) from
    :func:`consistent_accelerations`. A car also reports the carbody floor accelerations at
    :func:`railcore.floor_points.floor_points` (``floor_height`` m above the top of rail, default
    1.2 m), as the native model does, and every bogie frame's accelerations at the points above
    its wheelsets (:func:`railcore.floor_points.frame_points`).

    ``track`` (a :class:`railcore.track_input.TrackInput`): the run on irregular track, each
    wheelset's contact against its rails displaced at s_j = s0 + V t + (a_j - a_lead)
    (:mod:`exudyn_models.track_contact`, ``creep_velocity`` there), from the steady state on perfect
    track (the fade-in of the track input starts every wheelset on it). Every run reports the
    guiding forces ``"wJ.Y_left"``, ``"wJ.Y_right"``, ``"wJ.sum_Y"`` (N), the rails' lateral forces
    on the wheels in the track plane, from the contact user function at the stored states.

    Raises
    ------
    SimulationError
        If the solver fails.
    railcore.errors.CaseError
        A measured track that the run would leave (``TrackInput.check_covers``).
    """
    if not (t_end > 0 and step > 0 and output_period > 0):
        raise ValueError(f"t_end, step and output_period must be positive, got {t_end!r}, {step!r}, {output_period!r}")
    if track is not None:
        from railcore.track_input import TrackInput

        if not isinstance(track, TrackInput):
            raise ModelError(f"track must be a railcore.track_input.TrackInput (track_input(irregularity)), "
                             f"got {type(track).__name__}")
        track.check_covers(track.s0 + float(V) * float(t_end), f"a {t_end:g} s run at {V:g} m/s")
    model = build_vehicle(case, V, contact, forces=forces, track=track, creep_velocity=creep_velocity)
    q_eq, *_ = _solve_equilibrium(model)  # the junctions too, on perfect track: each dashpot at rest
    qt = model.spin_rates()
    mbs = model.mbs
    w1 = model.wheelsets[0]
    i1 = mbs.GetNodeODE2Index(w1.node)
    node_q, node_qt = q_eq[i1:i1 + 6], qt[i1:i1 + 6]
    penetration = tuple(-c.gap for c in w1.sides(node_q, node_qt))
    z0, phi0 = manifold_pose(w1.case, model.contact, y0, penetration, x0=float(node_q[0]),
                             z_guess=w1.z_ref + float(node_q[2]), model=w1)
    q0 = q_eq.copy()
    q0[i1 + 1], q0[i1 + 2], q0[i1 + 3] = y0, z0 - w1.z_ref, phi0

    sensors, states = {}, {}
    for w in model.wheelsets:
        sensors[w.name] = (
            mbs.AddSensor(eii.SensorNode(nodeNumber=w.node, storeInternal=True, writeToFile=False,
                                         outputVariableType=exu.OutputVariableType.Position)),
            mbs.AddSensor(eii.SensorNode(nodeNumber=w.node, storeInternal=True, writeToFile=False,
                                         outputVariableType=exu.OutputVariableType.RotationMatrix)))
        # the node state, for the guiding forces of its contact function at the stored times
        states[w.name] = tuple(mbs.AddSensor(eii.SensorNode(nodeNumber=w.node, storeInternal=True, writeToFile=False,
                                                            outputVariableType=kind))
                               for kind in (exu.OutputVariableType.Coordinates, exu.OutputVariableType.Coordinates_t))
    # the series spring's Force output, k (p_1 - p_0 - offset), acts on its marker 0 (the junction);
    # the frame's point (marker 1) gets minus it, whose e-component is the native damper force
    damper_sensors = {name: mbs.AddSensor(eii.SensorObject(objectNumber=spring, storeInternal=True, writeToFile=False,
                                                           outputVariableType=exu.OutputVariableType.Force))
                      for name, (_, spring, _) in model.dampers.items()}
    points = floor_points(model.assembly, floor_height)
    floor_sensors = []
    if points:
        carbody = _body_of(mbs, model.nodes["c"])  # no reference rotation: local axes = vehicle axes
        floor_sensors = [mbs.AddSensor(eii.SensorBody(bodyNumber=carbody, localPosition=p.arm.tolist(),
                                                      storeInternal=True, writeToFile=False,
                                                      outputVariableType=exu.OutputVariableType.Acceleration))
                         for p in points]
    from railcore.floor_points import frame_points

    frames = frame_points(model.assembly)
    frame_sensors = [mbs.AddSensor(eii.SensorBody(bodyNumber=_body_of(mbs, model.nodes[p.body]),
                                                  localPosition=p.arm.tolist(), storeInternal=True, writeToFile=False,
                                                  outputVariableType=exu.OutputVariableType.Acceleration))
                     for p in frames]  # frames have no reference rotation: local axes = vehicle axes
    if model.dampers:
        _hold_junctions(model)
    mbs.Assemble()
    model.set_state(q0, qt)
    model.set_track_active(True)
    if model.dampers:
        a0 = consistent_accelerations(model, q0, qt)
        for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            mbs.systemData.SetODE2Coordinates_tt(a0, cfg)
    calls0 = model.params.calls
    tol = newton_tolerance(model.case) if newton_abs_tol is None else float(newton_abs_tol)
    cpu = run_dynamic(mbs, model.case, V, t_end, step, output_period, spectral_radius=spectral_radius,
                      newton_abs_tol=tol, modified_newton=modified_newton, verbose=verbose,
                      progress=progress, initial_accelerations=not model.dampers)
    it = mbs.sys["dynamicSolver"].it
    y, psi, t = {}, {}, None
    for name, (s_pos, s_rot) in sensors.items():
        pos = np.asarray(mbs.GetSensorStoredData(s_pos))
        rot = np.asarray(mbs.GetSensorStoredData(s_rot))
        t = pos[:, 0]
        y[name] = pos[:, 2]
        axle = rot[:, 1:].reshape(-1, 3, 3)[:, :, 2]  # the body's local z (axle) in vehicle axes
        psi[name] = np.arctan2(-axle[:, 0], axle[:, 1])
    stats = {
        "solver": "Exudyn generalized-alpha (implicit, fixed step; spins held by velocity-level constraints)",
        "step": float(step),
        "steps": int(it.currentStepIndex),
        "newton_iterations": int(it.newtonStepsCount),
        "jacobian_updates": int(it.newtonJacobiCount),
        "newton_abs_tol": tol,
        "user_function_calls": model.params.calls - calls0,
        "cpu_time_s": cpu,
        "cpu_per_simulated_s": cpu / float(t_end),
        "initial": {"w1.y": float(y0), "w1.z": z0, "w1.phi": phi0, "penetration": penetration},
        "track": None if track is None else {"source": track.source, "s0": track.s0, "fade_in": track.fade_in,
                                             "creep_velocity": creep_velocity},
    }
    forces_out = {}
    for d, (name, sensor) in zip(model.assembly.dampers, damper_sensors.items()):
        data = np.asarray(mbs.GetSensorStoredData(sensor))
        forces_out[name] = -(data[:, 1:4] @ _damper_axis(d))
    acc = None
    if floor_sensors:
        acc = np.stack([np.asarray(mbs.GetSensorStoredData(s))[:, 1:4] for s in floor_sensors], axis=1)
    frame_acc = None
    if frame_sensors:
        frame_acc = np.stack([np.asarray(mbs.GetSensorStoredData(s))[:, 1:4] for s in frame_sensors], axis=1)
    guiding = {}
    for w in model.wheelsets:
        qs, qts = (np.asarray(mbs.GetSensorStoredData(k))[:, 1:] for k in states[w.name])
        out = [w.track_forces(tk, qk, qtk) for tk, qk, qtk in zip(t, qs, qts)]
        guiding[w.name] = np.array([o[1] for o in out])
        if track is not None:  # the native model's coordinate on irregular track (T9)
            y[w.name] = np.array([o[3] for o in out])
    return VehicleResponse(t=t, y=y, psi=psi, stats=stats, damper_force=forces_out, floor=points,
                           floor_acceleration=acc, guiding=guiding, frame_points=frames,
                           frame_acceleration=frame_acc)
