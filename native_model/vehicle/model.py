"""The native DeNOC vehicle model: a forest of chains coupled by force elements
(``docs/vehicle_model.md``, "Native DeNOC model").

Build it once with :func:`vehicle_model`; the algorithms (:mod:`.equations_of_motion`,
:mod:`.linearization`) are plain functions of it. Every body of the assembly
(:func:`railcore.vehicle_assembly.assemble`) is one short chain from the moving vehicle frame:
a wheelset is its linkage (:mod:`.wheelset_linkage`), a frame or the carbody a floating chain
(:mod:`.floating_chain`). The suspensions are force elements between chains, not joints, so the
linkage of each wheelset stays as it is and the mass matrix is block diagonal, one block per body.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from native_model.vehicle.floating_chain import BODY_LINK, floating_chain, free_joints
from native_model.vehicle.wheelset_linkage import free_coordinates, side_creep, wheelset_submodel, wheelset_subcase
from native_model.wheelset.mechanism import FRAME_LINK, wheelset_chain
from railcore.contact_model import ContactForceModel
from railcore.errors import ModelError
from railcore.identity_cache import IdentityCache
from railcore.parameters import GRAVITY, SpeedRange, SuspendedWheelsetCase, WheelRailProfiles
from railcore.vehicle import SidedWheelProfiles, Vehicle, VehicleCase, vehicle_of_suspended_wheelset
from railcore.vehicle_assembly import WHEELSET, Body, MaxwellDamper, SpringDamper, VehicleAssembly, assemble


@dataclass(frozen=True, eq=False)
class BodyPart:
    """One body of the forest: its chain and where the force elements and gravity act on it.

    Attributes
    ----------
    body : railcore.vehicle_assembly.Body
    chain : native_model.denoc.Chain
        The wheelset's linkage chain or the body's floating chain.
    link : int
        The link (0-based) that carries the body's mass, gravity and the force elements: the
        wheelset's non-spinning frame (the axleboxes) or the floating chain's last link.
    free : tuple of int
        Columns kept of the chain's coupling: linkage coordinates (x, y, psi) or joints.
    c_ref : numpy.ndarray
        Reference position of the carrying link's CG in the chain's frame, m.
    wheelset : native_model.wheelset.equations_of_motion.WheelsetModel or None
        The linkage sub-assembly (wheelsets only).
    """

    body: Body
    chain: object
    link: int
    free: tuple[int, ...]
    c_ref: np.ndarray
    wheelset: object = None

    @property
    def is_wheelset(self) -> bool:
        return self.wheelset is not None


@dataclass(frozen=True, eq=False)
class VehicleModel:
    """Constant description of the native vehicle model.

    Attributes
    ----------
    name : str
    assembly : railcore.vehicle_assembly.VehicleAssembly
    parts : tuple of BodyPart
        In the assembly's body order.
    elements : tuple of railcore.vehicle_assembly.SpringDamper
        The force elements (the assembly's). The Maxwell yaw dampers, which carry an internal
        state each, are :attr:`dampers` (:mod:`.maxwell`).
    forces : railcore.contact_model.ContactForceModel
        The wheelsets' contact-force model (default: linear creep, no flange).
    speed : railcore.parameters.SpeedRange or None
        The case's speed range, m/s (None for a bare vehicle).
    g : float
        Gravity, m/s^2.
    """

    name: str
    assembly: VehicleAssembly
    parts: tuple[BodyPart, ...]
    elements: tuple[SpringDamper, ...]
    forces: ContactForceModel
    speed: SpeedRange | None = None
    g: float = GRAVITY

    @property
    def coordinates(self) -> tuple[str, ...]:
        """``"<body>.<coordinate>"``, body by body (the assembly's order)."""
        return self.assembly.coordinates

    @property
    def n_dof(self) -> int:
        return self.assembly.n_dof

    @property
    def dampers(self) -> tuple[MaxwellDamper, ...]:
        """The Maxwell elements (the assembly's), one internal state s each, in this order."""
        return self.assembly.dampers

    def slices(self) -> dict[str, slice]:
        """Each body's coordinates in the vehicle coordinate vector."""
        return self.assembly.slices()

    def part(self, name: str) -> BodyPart:
        """The part of body ``name``."""
        return self.parts[self.index(name)]

    def index(self, name: str) -> int:
        """Position of body ``name`` in :attr:`parts`."""
        for i, p in enumerate(self.parts):
            if p.body.name == name:
                return i
        raise KeyError(f"no body {name!r}; the bodies are {[p.body.name for p in self.parts]}")


def _same(a, b) -> bool:
    """a == b, False where the comparison has no single truth value (arrays inside)."""
    if a is b:
        return True
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


def _submodel_inputs(vehicle: Vehicle, j: int) -> tuple:
    """What :func:`~native_model.vehicle.wheelset_linkage.wheelset_submodel` reads of wheelset ``w<j>``
    besides its name: the wheelset, its creep coefficients and its left axlebox's primary suspension
    (stiffnesses, dampings and the lateral arm)."""
    p = vehicle.primary_of(j, "left")
    return (vehicle.wheelset(j), vehicle.creep[j - 1],
            (p.k_x_p, p.k_y_p, p.c_x_p, p.c_y_p, abs(p.y), p.k_z_p, p.c_z_p))


def _shared_submodel(vehicle: Vehicle, j: int, kinematics: str, forces, speed, name: str, built: list):
    """Wheelset ``w<j>``'s linkage sub-assembly; a wheelset with the same inputs as one built before
    (:func:`_submodel_inputs`: a car's four equal wheelsets) takes that one's build, renamed (the
    chain, kinematics and contact table are constant descriptions, so they are shared); one on the
    same tabulated profile pair as one built before in this process takes that one's contact
    kinematics (:func:`_on_known_pair`)."""
    inputs = _submodel_inputs(vehicle, j)
    for other, wm in built:
        if len(other) == len(inputs) and all(_same(a, b) for a, b in zip(other, inputs)):
            return replace(wm, case=replace(wm.case, name=f"{name}.w{j}"))
    wm = _on_known_pair(vehicle, j, kinematics, forces, speed, name)
    built.append((inputs, wm))
    return wm


#: Wheelset sub-assemblies built in this process, by their profile pair (by identity) and their
#: kinematics and contact-force model: the source of :func:`_on_known_pair`.
_PAIR_MODELS = IdentityCache(64, "native_model.vehicle.model wheelsets on known pairs")


def _on_known_pair(vehicle: Vehicle, j: int, kinematics: str, forces, speed, name: str):
    """:func:`~native_model.vehicle.wheelset_linkage.wheelset_submodel` of wheelset ``w<j>``, its
    contact part reused when a wheelset on the same profile-pair object was built before.

    Of a :class:`~native_model.wheelset.equations_of_motion.WheelsetModel` on a tabulated pair,
    the kinematics (the pair's contact table and its splines), the centred height z_ref and the
    rolling radius follow from the pair alone (``wheelset_model``); the chain (masses and
    inertias), the case (its wheelset, creep and primary suspension) and the two sides' creep
    coefficients are the wheelset's own, so they are built for it. A study's uneven samples
    change those on the same pair (``railcore.case_file`` builds a pair once per process), and
    would otherwise search, spline and solve the same table for z_ref and r_c again per wheelset.
    Hertz coefficients along the table (``forces.creep_coefficients == "hertz"``) follow the
    load too: that model is built whole.
    """
    w = vehicle.wheelset(j)
    if not isinstance(w.profile, (WheelRailProfiles, SidedWheelProfiles)) or forces.creep_coefficients == "hertz":
        return wheelset_submodel(vehicle, j, kinematics, forces, speed, name)
    fresh = []

    def build():
        fresh.append(wheelset_submodel(vehicle, j, kinematics, forces, speed, name))
        return fresh[0]

    known = _PAIR_MODELS.get((w.profile,), (kinematics, forces), build)
    if fresh:  # built now, whole (kept unless the force model cannot be hashed): the wheelset's own
        return fresh[0]
    return replace(known, case=wheelset_subcase(vehicle, j, kinematics, speed, name), chain=wheelset_chain(w),
                   side_creep=side_creep(vehicle, j))


def vehicle_model(case_or_vehicle: VehicleCase | SuspendedWheelsetCase | Vehicle, kinematics: str | None = None,
                  forces: ContactForceModel | None = None) -> VehicleModel:
    """The native model of a bogie or car case, of a suspended-wheelset case, or of a vehicle.

    Parameters
    ----------
    case_or_vehicle : VehicleCase, SuspendedWheelsetCase or Vehicle
        A suspended-wheelset case is the one-wheelset vehicle
        (:func:`railcore.vehicle.vehicle_of_suspended_wheelset`: gravity m_w g on the wheelset,
        (W - m_w g)/2 preload per axlebox).
    kinematics : {"exact", "textbook"}, optional
        Default: the case's (``"exact"`` for a bare vehicle). ``"textbook"`` needs conical
        treads and gives the textbook twin's coordinates
        (:data:`railcore.vehicle_assembly.TEXTBOOK_COORDINATES`).
    forces : ContactForceModel, optional
        The contact forces of every wheelset. Default: linear creep with the vehicle's
        coefficients and no flange, the model the linearization is about (the case's
        ``[contact_forces]`` saturation is for the time simulation, a later task).

    A wheelset with a different wheel profile per side (:class:`railcore.vehicle.SidedWheelProfiles`)
    gets the asymmetric pair's own contact table (:mod:`railcore.geometry.sided_contact`) and its
    two sides' creep coefficients; its steady state is not the centred pose
    (:mod:`.steady_state`).

    Raises
    ------
    railcore.errors.ModelError
        Textbook kinematics on real profiles; creep coefficients that follow the contact on a
        wheelset with different profiles per side.
    """
    if isinstance(case_or_vehicle, Vehicle):
        vehicle, name, speed, default_kin = case_or_vehicle, case_or_vehicle.model, None, "exact"
    elif isinstance(case_or_vehicle, VehicleCase):
        c = case_or_vehicle
        vehicle, name, speed, default_kin = c.vehicle, c.name, c.speed, c.kinematics
    elif isinstance(case_or_vehicle, SuspendedWheelsetCase):
        c = case_or_vehicle
        vehicle, name, speed, default_kin = vehicle_of_suspended_wheelset(c), c.name, c.speed, c.kinematics
    else:
        raise TypeError(f"expected a VehicleCase, SuspendedWheelsetCase or Vehicle, got {type(case_or_vehicle).__name__}")
    kinematics = kinematics or default_kin
    forces = forces or ContactForceModel()
    for j, w in enumerate(vehicle.wheelsets, start=1):
        if not (w.is_conical or isinstance(w.profile, (WheelRailProfiles, SidedWheelProfiles))):
            raise ModelError(f"{name}: wheelset w{j}: unknown wheel/rail profile {type(w.profile).__name__}")
    assembly = assemble(vehicle, kinematics)
    parts = []
    built: list = []  # (inputs, submodel) of the wheelsets built so far
    for b in assembly.bodies:
        if b.kind == WHEELSET:
            wm = _shared_submodel(vehicle, b.index, kinematics, forces, speed, name, built)
            parts.append(BodyPart(b, wm.chain, FRAME_LINK, free_coordinates(b.coordinates),
                                  np.array([0.0, 0.0, wm.z_ref]), wm))
        else:
            parts.append(BodyPart(b, floating_chain(b.name, b.mass, b.inertia, b.position), BODY_LINK,
                                  free_joints(b.coordinates), np.array(b.position, dtype=float)))
    return VehicleModel(name=name, assembly=assembly, parts=tuple(parts), elements=assembly.elements,
                        forces=forces, speed=speed)


__all__ = ["BodyPart", "VehicleModel", "vehicle_model"]
