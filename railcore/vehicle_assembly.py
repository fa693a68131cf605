"""A vehicle as rigid bodies and the force elements between them: the assembly both models build.

:mod:`railcore.vehicle` says what the components are; this module says how they are put
together, in a form that does not depend on the formulation: which bodies move, where they sit
in the reference (centred, static) pose, which coordinates each body carries for a given
kinematics, and every suspension element as a pair of attachment points on two bodies with its
stiffness, damping and static preload. The native DeNOC model (:mod:`native_model.vehicle`) and
the Exudyn model (:mod:`exudyn_models.vehicle`) both read this and nothing else about the
topology, so that the two formulations cannot disagree on where a spring is attached or how much
load it carries. Derivation and conventions: ``docs/vehicle_model.md``.

Frames and the reference pose
-----------------------------
The vehicle frame moves with the vehicle at the speed V (straight, level track: an inertial
frame), x forward, y left, z up, origin on the centreline at top-of-rail level at mid-vehicle.
In the reference pose every body is centred, unrotated, at its nominal CG: wheelset j at
(x_j, 0, r_0^wj), bogie frame k at (x_k + dx_b, 0, h_b), the carbody at (dx_c, 0, h_c). Each model
places the bodies of its own reference pose (a native wheelset's centre sits at its contact
geometry's centred height, an Exudyn wheelset at its nominal penetration); the force elements
are written in displacements from the reference, so those sub-millimetre offsets do not change
them.

The force element law (one implementation, :func:`spring_damper_force`)
--------------------------------------------------------------------------
A :class:`SpringDamper` joins a point P_u of its upper body to a point P_l of its lower body
(body-fixed arms from each CG). With u = displacement of each point from its reference position
and u_dot its velocity, both in vehicle axes, the force on the lower body is

    f_l = f_0 - k o (u_l - u_u) - c o (u_dot_l - u_dot_u),     f_u = -f_l,          (A1)

(o: element-wise, per vehicle axis), applied at the points. f_0 is the static preload, the force
the element carries in the reference pose, so that the reference pose is the static equilibrium
with every body's weight (:func:`check_static_equilibrium` verifies it body by body).
An upper body of ``None`` is the moving frame itself (the suspended wheelset's frame, a bogie's
fixed body): its point does not move.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from railcore.parameters import GRAVITY
from railcore.trainset import Coupler, TrainsetVehicle, car_prefix
from railcore.vehicle import Vehicle

#: Body kinds.
WHEELSET, FRAME, CARBODY = "wheelset", "frame", "carbody"

#: Every coordinate a body kind can carry, in the order the models use.
#: Wheelsets: longitudinal, lateral, yaw (the contact removes z and roll; the spin is prescribed).
#: Frames and carbody: the six rigid-body coordinates, with chi the pitch angle.
BODY_COORDINATES = {
    WHEELSET: ("x", "y", "psi"),
    FRAME: ("x", "y", "z", "phi", "chi", "psi"),
    CARBODY: ("x", "y", "z", "phi", "chi", "psi"),
}

#: The coordinates of the textbook twin: lateral, roll and yaw of frames and carbody, lateral and
#: yaw of the wheelsets (the classical lateral model; the others are held at the reference).
TEXTBOOK_COORDINATES = {
    WHEELSET: ("y", "psi"),
    FRAME: ("y", "phi", "psi"),
    CARBODY: ("y", "phi", "psi"),
}


@dataclass(frozen=True)
class Body:
    """One moving rigid body of the vehicle.

    Attributes
    ----------
    name : str
        ``"w1"`` .. ``"w4"``, ``"b1"``, ``"b2"``, ``"c"``.
    kind : {"wheelset", "frame", "carbody"}
    mass : float
        kg.
    inertia : tuple of float
        (I_x, I_y, I_z) about the CG in body axes (parallel to the vehicle axes in the reference
        pose), kg m^2. A wheelset's I_y is its spin inertia.
    position : numpy.ndarray
        Nominal CG in the reference pose, vehicle frame, m.
    coordinates : tuple of str
        The body's coordinates (a subset of :data:`BODY_COORDINATES`), in that order.
    index : int
        Component index (wheelset j, bogie k; 0 for the carbody).
    """

    name: str
    kind: str
    mass: float
    inertia: tuple[float, float, float]
    position: np.ndarray
    coordinates: tuple[str, ...]
    index: int = 0


@dataclass(frozen=True)
class SpringDamper:
    """A linear spring-damper per vehicle axis between two body points, law (A1).

    Attributes
    ----------
    name : str
        The component's case-file path, e.g. ``"primary.w2.left"``, ``"secondary.b1.right"``.
    upper, lower : str or None
        Body names; ``upper`` None: the moving frame (a fixed point).
    arm_upper, arm_lower : numpy.ndarray
        The attachment point from each body's CG, body axes, m (for ``upper`` None: the point
        in the vehicle frame).
    k, c : numpy.ndarray
        Stiffness (N/m) and damping (N s/m) along the vehicle x, y, z axes.
    preload : numpy.ndarray
        f_0, the force on the lower body in the reference pose, N.
    """

    name: str
    upper: str | None
    lower: str
    arm_upper: np.ndarray
    arm_lower: np.ndarray
    k: np.ndarray
    c: np.ndarray
    preload: np.ndarray


@dataclass(frozen=True)
class MaxwellDamper:
    """A dashpot in series with a spring along one vehicle axis (a yaw damper), law (A2).

    The elongation of the element is d = e . (u_l - u_u) (the attachment points' displacements
    along the axis e); its internal state s is the dashpot's elongation, so the spring is
    stretched by d - s:

        f_l = -k (d - s) e,   f_u = -f_l,     c s_dot = k (d - s).                  (A2)

    Attributes
    ----------
    name : str
        ``"yaw_damper.b1.left"``.
    upper, lower, arm_upper, arm_lower
        As in :class:`SpringDamper`.
    axis : numpy.ndarray
        Unit vector e of the damper's line in vehicle axes (x for a yaw damper).
    c : float
        Dashpot coefficient, N s/m (> 0).
    k : float
        Series stiffness, N/m (> 0).
    """

    name: str
    upper: str | None
    lower: str
    arm_upper: np.ndarray
    arm_lower: np.ndarray
    axis: np.ndarray
    c: float
    k: float


@dataclass(frozen=True)
class VehicleAssembly:
    """Bodies and force elements of a vehicle, and the coordinates of one kinematics.

    Attributes
    ----------
    vehicle : railcore.vehicle.Vehicle
    kinematics : {"exact", "textbook"}
    bodies : tuple of Body
        Wheelsets front first, then the frames, then the carbody.
    elements : tuple of SpringDamper
        Primary (per axlebox), then secondary (per bogie side).
    fixed_load : float
        Vertical load of a fixed body on the secondary suspension (model ``"bogie"``), N; 0
        otherwise.
    dampers : tuple of MaxwellDamper
        Yaw dampers, per bogie side (each with one internal state); one with c_yd = 0 transmits
        no force and is left out.
    """

    vehicle: Vehicle
    kinematics: str
    bodies: tuple[Body, ...]
    elements: tuple[SpringDamper, ...]
    fixed_load: float = 0.0
    dampers: tuple[MaxwellDamper, ...] = ()

    @property
    def coordinates(self) -> tuple[str, ...]:
        """The vehicle's coordinate names, ``"<body>.<coordinate>"`` body by body."""
        return tuple(f"{b.name}.{c}" for b in self.bodies for c in b.coordinates)

    @property
    def n_dof(self) -> int:
        return sum(len(b.coordinates) for b in self.bodies)

    def body(self, name: str) -> Body:
        """The body called ``name``."""
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(f"no body {name!r}; the bodies are {[b.name for b in self.bodies]}")

    def slices(self) -> dict[str, slice]:
        """Where each body's coordinates sit in the vehicle's coordinate vector."""
        out, start = {}, 0
        for b in self.bodies:
            out[b.name] = slice(start, start + len(b.coordinates))
            start += len(b.coordinates)
        return out

    @property
    def wheelset_bodies(self) -> tuple[Body, ...]:
        return tuple(b for b in self.bodies if b.kind == WHEELSET)


def assemble(vehicle: Vehicle, kinematics: str = "exact") -> VehicleAssembly:
    """The bodies, force elements and coordinates of ``vehicle``.

    Parameters
    ----------
    vehicle : railcore.vehicle.Vehicle
    kinematics : {"exact", "textbook"}
        ``"exact"``: every rigid-body coordinate the contact leaves (wheelsets x, y, psi; frames
        all six; the carbody all but x, which the constant speed holds: see
        ``docs/vehicle_model.md``). ``"textbook"``: :data:`TEXTBOOK_COORDINATES`.

    Returns
    -------
    VehicleAssembly
    """
    if kinematics not in ("exact", "textbook"):
        raise ValueError(f"kinematics must be 'exact' or 'textbook', got {kinematics!r}")
    if vehicle.model == "trainset":  # the cars side by side and their couplers (railcore.trainset)
        return assemble_trainset(vehicle, kinematics)
    table = BODY_COORDINATES if kinematics == "exact" else TEXTBOOK_COORDINATES
    bodies: list[Body] = []
    for j, (w, x) in enumerate(zip(vehicle.wheelsets, vehicle.wheelset_x), start=1):
        bodies.append(Body(f"w{j}", WHEELSET, w.m_w, (w.I_x_w, w.I_y_w, w.I_z_w),
                           np.array([x, 0.0, w.r_0]), table[WHEELSET], j))
    for b in vehicle.bogies:
        bodies.append(Body(b.name, FRAME, b.m_b, (b.I_x_b, b.I_y_b, b.I_z_b),
                           np.array([b.x + b.dx_b, 0.0, b.h_b]), table[FRAME], b.index))
    if vehicle.carbody is not None:
        c = vehicle.carbody
        # The constant forward speed holds the carbody's longitudinal position (the train or the
        # traction pulls it at V): without it the whole vehicle would have a free longitudinal
        # rigid-body mode (the creep forces resist x-velocities only).
        coords = tuple(q for q in table[CARBODY] if q != "x")
        bodies.append(Body("c", CARBODY, c.m_c, (c.I_x_c, c.I_y_c, c.I_z_c),
                           np.array([c.dx_c, 0.0, c.h_c]), coords, 0))
    by_name = {b.name: b for b in bodies}

    g = GRAVITY
    elements: list[SpringDamper] = []
    for p in vehicle.primary:
        w = by_name[f"w{p.wheelset}"]
        point = np.array([w.position[0], p.y, p.h_p])
        # The load the axlebox carries: the axle load less the wheelset's own weight, half per side.
        P = 0.5 * (vehicle.wheelset(p.wheelset).W - w.mass * g)
        upper = None if p.bogie is None else f"b{p.bogie}"
        arm_u = point if upper is None else point - by_name[upper].position
        elements.append(SpringDamper(p.path, upper, w.name, arm_u, point - w.position,
                                     np.array([p.k_x_p, p.k_y_p, p.k_z_p]), np.array([p.c_x_p, p.c_y_p, p.c_z_p]),
                                     np.array([0.0, 0.0, -P])))
    fixed_load = 0.0
    for s in vehicle.secondary:
        frame = by_name[f"b{s.bogie}"]
        bogie = vehicle.bogie(s.bogie)
        point = np.array([bogie.x, s.y, s.h_s])
        # The load each side carries: half the frame's share of the load above it. The frame's
        # primary preloads then balance frame weight + this (static_axle_loads' balance).
        if vehicle.carbody is not None:
            c = vehicle.carbody
            R = c.m_c * g * (c.l_x_c + (1.0 if s.bogie == 1 else -1.0) * c.dx_c) / (2.0 * c.l_x_c)
            upper, arm_u = "c", point - by_name["c"].position
        else:
            R = vehicle.fixed_body.W_c
            fixed_load = R
            upper, arm_u = None, point
        elements.append(SpringDamper(s.path, upper, frame.name, arm_u, point - frame.position,
                                     np.array([s.k_x_s, s.k_y_s, s.k_z_s]), np.array([s.c_x_s, s.c_y_s, s.c_z_s]),
                                     np.array([0.0, 0.0, -0.5 * R])))
    dampers = []
    for d in vehicle.yaw_dampers:
        if d.c_yd == 0.0:
            # a dashpot without resistance transmits no force (c s_dot = k (d - s) = 0): the
            # element is absent, and (A2) would divide by c
            continue
        frame = by_name[f"b{d.bogie}"]
        point = np.array([vehicle.bogie(d.bogie).x, d.y, d.h_yd])
        upper = "c" if vehicle.carbody is not None else None
        arm_u = point if upper is None else point - by_name["c"].position
        dampers.append(MaxwellDamper(d.path, upper, frame.name, arm_u, point - frame.position,
                                     np.array([1.0, 0.0, 0.0]), d.c_yd, d.k_yd))
    return VehicleAssembly(vehicle, kinematics, tuple(bodies), tuple(elements), fixed_load, tuple(dampers))


# --------------------------------------------------------------------------------------------------
# The force element law
# --------------------------------------------------------------------------------------------------

def spring_damper_force(element: SpringDamper, u_lower, u_upper, v_lower, v_upper):
    """Force (A1) of ``element`` on its lower body, N (vehicle axes; the upper body gets minus it).

    Parameters
    ----------
    element : SpringDamper
    u_lower, u_upper : array_like (3,)
        Displacements of the two attachment points from their reference positions, m.
    v_lower, v_upper : array_like (3,)
        Their velocities, m/s.

    Works on complex arrays (complex-step derivatives) and in numba-free NumPy.
    """
    return element.preload - element.k * (np.asarray(u_lower) - u_upper) - element.c * (np.asarray(v_lower) - v_upper)


def maxwell_force(element: MaxwellDamper, d, s):
    """Force (A2) of a Maxwell element on its lower body, N (vehicle axes).

    Parameters
    ----------
    d : float
        Elongation of the element, e . (u_l - u_u), m.
    s : float
        Elongation of its dashpot (the internal state), m.
    """
    return -element.k * (d - s) * element.axis


def maxwell_rate(element: MaxwellDamper, d, s):
    """The dashpot's elongation rate s_dot of (A2), m/s."""
    return element.k * (d - s) / element.c


def check_static_equilibrium(assembly: VehicleAssembly, g: float = GRAVITY, rtol: float = 1e-12) -> None:
    """Verify that the preloads hold every body in the reference pose: force and moment balance.

    A wheelset is balanced by its rails, so its vertical balance is the axle load W_j (checked:
    weight + primary preloads = W_j); frames and carbody must balance exactly (forces and the
    moments about their CG of the preloads at their arms).

    Raises
    ------
    AssertionError
        Naming the body and the residual.
    """
    forces = {b.name: np.array([0.0, 0.0, -b.mass * g]) for b in assembly.bodies}
    moments = {b.name: np.zeros(3) for b in assembly.bodies}
    for e in assembly.elements:
        forces[e.lower] = forces[e.lower] + e.preload
        moments[e.lower] = moments[e.lower] + np.cross(e.arm_lower, e.preload)
        if e.upper is not None:
            forces[e.upper] = forces[e.upper] - e.preload
            moments[e.upper] = moments[e.upper] - np.cross(e.arm_upper, e.preload)
    for b in assembly.bodies:
        scale = b.mass * g
        f, m = forces[b.name].copy(), moments[b.name]
        if b.kind == WHEELSET:
            f[2] += assembly.vehicle.wheelset(b.index).W  # the rails' reaction
        if np.max(np.abs(f)) > rtol * 1e3 * scale or np.max(np.abs(m)) > rtol * 1e3 * scale * 10.0:
            raise AssertionError(f"body {b.name}: the preloads do not balance its weight in the reference pose "
                                 f"(force residual {f} N, moment residual {m} N m)")


# --------------------------------------------------------------------------------------------------
# Trainsets: the cars side by side and their couplers (docs/trainsets.md)
# --------------------------------------------------------------------------------------------------

def coupler_elements(coupler: Coupler, front, rear) -> list:
    """The spring-dampers (A1) of one coupler (eqs. T2, T3) between the carbody bodies ``front``
    (upper) and ``rear`` (lower) of the assembly (:class:`railcore.vehicle_assembly.Body`, train
    frame).

    Returns
    -------
    list of railcore.vehicle_assembly.SpringDamper
        ``lateral`` (if k_y or c_y) and the yaw pair ``yaw.left``, ``yaw.right`` (if k_psi or
        c_psi); no preload (the couplers carry nothing in the reference pose).
    """
    P = np.array([front.position[0] - coupler.l_r, 0.0, coupler.h])  # on the front car (T1)
    Q = np.array([rear.position[0] + coupler.l_f, 0.0, coupler.h])   # on the rear car
    zero = np.zeros(3)
    out = []
    if coupler.k_y or coupler.c_y:
        out.append(SpringDamper(f"{coupler.path}.lateral", front.name, rear.name, P - front.position,
                                Q - rear.position, np.array([0.0, coupler.k_y, 0.0]),
                                np.array([0.0, coupler.c_y, 0.0]), zero))
    if coupler.k_psi or coupler.c_psi:
        b = coupler.l_y_psi
        k, c = coupler.k_psi / (2.0 * b * b), coupler.c_psi / (2.0 * b * b)  # (T3)
        for side, s in (("left", 1.0), ("right", -1.0)):
            dy = np.array([0.0, s * b, 0.0])
            out.append(SpringDamper(f"{coupler.path}.yaw.{side}", front.name, rear.name, P + dy - front.position,
                                    Q + dy - rear.position, np.array([k, 0.0, 0.0]), np.array([c, 0.0, 0.0]), zero))
    return out


def coupler_dampers(coupler: Coupler, front, rear) -> list:
    """The inter-car yaw dampers of one coupler (T5): two Maxwell elements (A2) along x at
    y = +-l_y_yd in the pivots' cross-sections (at height h), from the front carbody (upper) to the
    rear one (lower); none when c_yd = 0 (a dashpot without resistance transmits nothing)."""
    if coupler.c_yd == 0.0:
        return []
    P = np.array([front.position[0] - coupler.l_r, 0.0, coupler.h])
    Q = np.array([rear.position[0] + coupler.l_f, 0.0, coupler.h])
    out = []
    for side, s in (("left", 1.0), ("right", -1.0)):
        dy = np.array([0.0, s * coupler.l_y_yd, 0.0])
        out.append(MaxwellDamper(f"{coupler.path}.yaw_damper.{side}", front.name, rear.name, P + dy - front.position,
                                 Q + dy - rear.position, np.array([1.0, 0.0, 0.0]), coupler.c_yd, coupler.k_yd))
    return out


def assemble_trainset(vehicle: TrainsetVehicle, kinematics: str = "exact"):
    """The :class:`railcore.vehicle_assembly.VehicleAssembly` of a trainset: every car's bodies and
    elements renamed (module docstring) and placed at the car's position, then the couplers.

    Parameters
    ----------
    vehicle : TrainsetVehicle
    kinematics : {"exact", "textbook"}
    """
    bodies, elements, dampers = [], [], []
    nw = nb = 0
    for i, (car, x0) in enumerate(zip(vehicle.cars, vehicle.car_x), start=1):
        a = assemble(car, kinematics)
        pre = car_prefix(i)
        shift = np.array([x0, 0.0, 0.0])
        for b in a.bodies:
            index = b.index + (nw if b.kind == WHEELSET else nb if b.kind == FRAME else 0)
            bodies.append(replace(b, name=pre + b.name, position=b.position + shift, index=index))

        def moved(e):
            upper = None if e.upper is None else pre + e.upper
            return replace(e, name=f"car.{pre}{e.name}", upper=upper, lower=pre + e.lower)

        elements += [moved(e) for e in a.elements]
        dampers += [moved(d) for d in a.dampers]
        nw, nb = nw + len(car.wheelsets), nb + len(car.bogies)
    by_name = {b.name: b for b in bodies}
    for c in vehicle.couplers:
        elements += coupler_elements(c, by_name[f"c{c.index}.c"], by_name[f"c{c.index + 1}.c"])
        dampers += coupler_dampers(c, by_name[f"c{c.index}.c"], by_name[f"c{c.index + 1}.c"])
    return VehicleAssembly(vehicle, kinematics, tuple(bodies), tuple(elements), 0.0, tuple(dampers))



__all__ = ["BODY_COORDINATES", "CARBODY", "FRAME", "TEXTBOOK_COORDINATES", "WHEELSET", "Body", "MaxwellDamper",
           "assemble_trainset", "coupler_dampers", "coupler_elements",
           "SpringDamper", "VehicleAssembly", "assemble", "check_static_equilibrium", "maxwell_force", "maxwell_rate",
           "spring_damper_force"]
