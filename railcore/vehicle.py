"""The component-based description of a rail vehicle: wheelsets, bogie frames, a carbody and
the suspensions between them, resolved from a case file.

Plain frozen dataclasses in SI units and thesis notation (``docs/notation.md``), built by
:mod:`railcore.case_file` from the component tables of a case file (``docs/case_files.md``,
"Vehicles: the component schema") and meant for the bogie and car models; the suspended
wheelset is the one-wheelset vehicle (:func:`vehicle_of_suspended_wheelset`).

Axes: the vehicle frame moving with the vehicle at speed V, x forward, y to the left, z up,
origin on the track centreline at top-of-rail level, at mid-length of the vehicle (the midpoint
between the bogie centres for a car, the bogie centre for a bogie). Components are numbered from
the front: wheelsets ``w1`` .. ``wN`` (``w1`` leading), bogies ``b1`` (front) and ``b2``; a left
component is at +y.

Static axle loads: :func:`static_axle_loads` solves the vertical force and pitch-moment
equilibrium of the bodies (statically determinate: each body rests on two supports along x).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Sequence

import numpy as np

from railcore.parameters import GRAVITY, Creep, SuspendedWheelsetCase, WheelRailProfiles, Wheelset

if TYPE_CHECKING:  # pragma: no cover - for annotations only
    from railcore.case_document import CaseDocument
    from railcore.contact_model import ContactForceModel
    from railcore.parameters import SpeedRange

#: The sides of a wheelset or bogie, left (+y) first.
SIDES = ("left", "right")

#: Vehicle topologies: wheelsets per vehicle and bogies per vehicle.
TOPOLOGIES = {"suspended_wheelset": (1, 0), "bogie": (2, 1), "car": (4, 2)}


def _sign(side: str) -> float:
    return 1.0 if side == "left" else -1.0


@dataclass(frozen=True)
class SidedWheelProfiles:
    """Different wheel profiles on the two wheels of one wheelset (``[wheelset.wJ.left] wheel``).

    Each side is a :class:`railcore.parameters.WheelRailProfiles`: that side's wheel profile as a
    symmetric pair on the track's rails, with its own contact table. A model of the asymmetric
    wheelset takes the left contact from ``left`` and the right contact from ``right``; the rigid
    coupling of the two sides through the wheelset's roll and height is the model's work.

    Attributes
    ----------
    left, right : WheelRailProfiles
        The pair of the left (+y) and the right wheel's profile.
    """

    left: WheelRailProfiles
    right: WheelRailProfiles

    @property
    def a(self) -> float:
        """Mean of the two sides' half contact-point distances at y = 0, m."""
        return 0.5 * (self.left.a + self.right.a)

    @property
    def gamma(self) -> float:
        """Not defined: raises :class:`railcore.errors.ModelError`."""
        return self.left.gamma

    @property
    def y_values(self) -> np.ndarray:
        """The table's lateral displacements (both sides' pairs share them: one [profiles] table), m."""
        return self.left.y_values

    def table(self):
        """The refined contact table of the asymmetric wheelset: the left wheel on the left rail and
        the right wheel on the right rail, coupled through the axle's roll and height
        (:func:`railcore.geometry.sided_contact.sided_contact_table`, cached; ``docs/profile_contact.md``,
        "Different profiles per side")."""
        from railcore.geometry.sided_contact import sided_contact_table

        L, R = self.left, self.right
        if L.layout != R.layout or L.n_table != R.n_table or L.y_max != R.y_max:
            from railcore.errors import ModelError

            raise ModelError(f"wheel profiles {L.wheel_name!r} (left) and {R.wheel_name!r} (right): the two sides "
                             "need one track layout and one table grid ([profiles] gauge, ..., y_max, n_table)")
        return sided_contact_table(L.wheel, L.rail, R.wheel, R.rail, L.layout, L.y_values)


@dataclass(frozen=True)
class BogieFrame:
    """One bogie frame.

    Attributes
    ----------
    index : int
        1 for the front bogie, 2 for the rear one (component name ``b1``, ``b2``).
    m_b : float
        Mass m^bk, kg.
    I_x_b, I_y_b, I_z_b : float
        Roll, pitch and yaw moments of inertia about the frame's CG, kg m^2.
    l_x_b : float
        Half the wheelbase: the longitudinal distance from the bogie centre to each of its two
        axles, m.
    l_y_b : float
        Lateral semi-spacing of the primary suspension: the distance from the track centreline
        (the bogie's x-z plane of symmetry) to the primary spring of each axlebox, m.
    h_b : float
        Height of the frame's CG above the top of rail, m.
    dx_b : float
        Longitudinal offset of the CG ahead of the bogie centre, m (0: midway between the axles).
    x : float
        Position of the bogie centre along x in the vehicle frame, m (+l_x_c for ``b1``).
    wheelsets : tuple of int
        Indices of its wheelsets, front first (``(1, 2)`` for ``b1``).
    """

    index: int
    m_b: float
    I_x_b: float
    I_y_b: float
    I_z_b: float
    l_x_b: float
    l_y_b: float
    h_b: float
    dx_b: float
    x: float
    wheelsets: tuple[int, ...]

    @property
    def name(self) -> str:
        """Component name, ``"b1"`` or ``"b2"``."""
        return f"b{self.index}"


@dataclass(frozen=True)
class Carbody:
    """The carbody of a car (model ``"car"``).

    Attributes
    ----------
    m_c : float
        Mass m^c, kg.
    I_x_c, I_y_c, I_z_c : float
        Roll, pitch and yaw moments of inertia about its CG, kg m^2.
    l_x_c : float
        Half the bogie-centre distance: the longitudinal distance from the vehicle origin
        (midpoint between the bogie centres) to each bogie centre, m.
    l_y_c : float
        Lateral semi-spacing of the secondary suspension: the distance from the track
        centreline to the secondary spring of each bogie side, m.
    h_c : float
        Height of the CG above the top of rail, m.
    dx_c : float
        Longitudinal offset of the CG ahead of the vehicle origin, m.
    """

    m_c: float
    I_x_c: float
    I_y_c: float
    I_z_c: float
    l_x_c: float
    l_y_c: float
    h_c: float
    dx_c: float = 0.0


@dataclass(frozen=True)
class FixedBody:
    """The body above a bogie that does not move (model ``"bogie"``): it holds the secondary
    suspension and the yaw dampers and loads the bogie.

    Attributes
    ----------
    l_y_c : float
        Lateral semi-spacing of the secondary suspension, m.
    W_c : float
        Vertical load of the body on the bogie, both secondary sides together, acting at the
        bogie centre, N.
    """

    l_y_c: float
    W_c: float


@dataclass(frozen=True)
class PrimarySuspension:
    """The primary suspension of one axlebox: wheelset to bogie frame (or to the fixed frame for
    the suspended wheelset).

    Attributes
    ----------
    wheelset : int
        Index of the wheelset (1 = front).
    side : {"left", "right"}
        Axlebox side (left at +y).
    k_x_p, k_y_p, k_z_p : float
        Longitudinal, lateral and vertical stiffness, N/m.
    c_x_p, c_y_p, c_z_p : float
        Longitudinal, lateral and vertical damping, N s/m.
    y : float
        Lateral position of the spring, m (+l_y_b left, -l_y_b right; +-d_p for the suspended
        wheelset).
    h_p : float
        Height of the spring's attachment above the top of rail, m.
    bogie : int or None
        Index of the bogie frame it connects to; None: the fixed frame.
    """

    wheelset: int
    side: str
    k_x_p: float
    k_y_p: float
    k_z_p: float
    c_x_p: float
    c_y_p: float
    c_z_p: float
    y: float
    h_p: float
    bogie: int | None

    @property
    def path(self) -> str:
        """Its case-file table, e.g. ``"primary.w2.left"``."""
        return f"primary.w{self.wheelset}.{self.side}"


@dataclass(frozen=True)
class SecondarySuspension:
    """The secondary suspension of one bogie side: bogie frame to carbody (or the fixed body).

    Attributes
    ----------
    bogie : int
        Index of the bogie (1 = front).
    side : {"left", "right"}
    k_x_s, k_y_s, k_z_s : float
        Longitudinal, lateral and vertical stiffness, N/m.
    c_x_s, c_y_s, c_z_s : float
        Longitudinal, lateral and vertical damping, N s/m.
    y : float
        Lateral position of the spring, +-l_y_c, m.
    h_s : float
        Height of the secondary suspension above the top of rail, m.
    """

    bogie: int
    side: str
    k_x_s: float
    k_y_s: float
    k_z_s: float
    c_x_s: float
    c_y_s: float
    c_z_s: float
    y: float
    h_s: float

    @property
    def path(self) -> str:
        """Its case-file table, e.g. ``"secondary.b1.left"``."""
        return f"secondary.b{self.bogie}.{self.side}"


@dataclass(frozen=True)
class YawDamper:
    """A longitudinal (yaw) damper between a bogie frame side and the body, a dashpot in series
    with a spring (Maxwell element).

    Attributes
    ----------
    bogie : int
    side : {"left", "right"}
    c_yd : float
        Damping coefficient along x, N s/m.
    k_yd : float
        Series stiffness (the damper's mounting and oil stiffness), N/m.
    y : float
        Lateral position, +-l_y_yd, m.
    h_yd : float
        Height above the top of rail, m.
    """

    bogie: int
    side: str
    c_yd: float
    k_yd: float
    y: float
    h_yd: float

    @property
    def path(self) -> str:
        """Its case-file table, e.g. ``"yaw_damper.b2.right"``."""
        return f"yaw_damper.b{self.bogie}.{self.side}"


@dataclass(frozen=True)
class SideCreep:
    """Linear creep coefficients of the two contacts of one wheelset (equal unless the wheels
    differ or the load is uneven)."""

    left: Creep
    right: Creep


@dataclass(frozen=True)
class Vehicle:
    """A vehicle: its components in order and their topology.

    Attributes
    ----------
    model : {"suspended_wheelset", "bogie", "car"}
        The topology.
    wheelsets : tuple of railcore.parameters.Wheelset
        ``w1`` .. ``wN``, front first. ``Wheelset.W`` is the static axle load (N) from
        :func:`static_axle_loads`, the wheelset's own weight included.
    wheelset_x : tuple of float
        Position of each wheelset's axle along x, m.
    wheelset_bogie : tuple of int or None
        The bogie each wheelset belongs to (None: the suspended wheelset's fixed frame).
    creep : tuple of SideCreep
        Creep coefficients per wheelset and contact.
    bogies : tuple of BogieFrame
        ``b1`` (front), ``b2``; empty for the suspended wheelset.
    carbody : Carbody or None
        Model ``"car"`` only.
    fixed_body : FixedBody or None
        Model ``"bogie"`` only.
    primary : tuple of PrimarySuspension
        Per axlebox: w1 left, w1 right, w2 left, ...
    secondary : tuple of SecondarySuspension
        Per bogie side: b1 left, b1 right, b2 left, ...
    yaw_dampers : tuple of YawDamper
        Per bogie side, same order; empty when the case has none.
    """

    model: str
    wheelsets: tuple[Wheelset, ...]
    wheelset_x: tuple[float, ...]
    wheelset_bogie: tuple[int | None, ...]
    creep: tuple[SideCreep, ...]
    bogies: tuple[BogieFrame, ...] = ()
    carbody: Carbody | None = None
    fixed_body: FixedBody | None = None
    primary: tuple[PrimarySuspension, ...] = ()
    secondary: tuple[SecondarySuspension, ...] = ()
    yaw_dampers: tuple[YawDamper, ...] = ()

    @property
    def axle_loads(self) -> np.ndarray:
        """Static axle loads W_j, N (one per wheelset, front first)."""
        return np.array([w.W for w in self.wheelsets])

    def wheelset(self, index: int) -> Wheelset:
        """Wheelset ``w<index>`` (1 = front)."""
        return self.wheelsets[index - 1]

    def bogie(self, index: int) -> BogieFrame:
        """Bogie ``b<index>`` (1 = front)."""
        return self.bogies[index - 1]

    def primary_of(self, wheelset: int, side: str) -> PrimarySuspension:
        """The axlebox suspension of wheelset ``wheelset`` on ``side``."""
        return next(p for p in self.primary if p.wheelset == wheelset and p.side == side)

    def secondary_of(self, bogie: int, side: str) -> SecondarySuspension:
        """The secondary suspension of bogie ``bogie`` on ``side``."""
        return next(s for s in self.secondary if s.bogie == bogie and s.side == side)

    @property
    def total_mass(self) -> float:
        """Mass of the moving bodies, kg (a fixed body's load is not a mass)."""
        m = sum(w.m_w for w in self.wheelsets) + sum(b.m_b for b in self.bogies)
        return m + (self.carbody.m_c if self.carbody is not None else 0.0)


@dataclass(frozen=True)
class VehicleCase:
    """A bogie or car case, read from a case file by :mod:`railcore.case_file`.

    Attributes
    ----------
    name, model, kinematics, description, source, origin
        As in :class:`railcore.parameters.SuspendedWheelsetCase` (model ``"bogie"`` or ``"car"``).
    vehicle : Vehicle
        The resolved components.
    contact_forces : railcore.contact_model.ContactForceModel
        The nonlinear contact-force model of ``[contact_forces]`` (its defaults when the table is
        left out): the same physics from every command.
    speed : railcore.parameters.SpeedRange
    document : railcore.case_document.CaseDocument
        The case-file tables as written (for :func:`railcore.case_file.with_parameters`).
    """

    name: str
    model: str
    vehicle: Vehicle
    contact_forces: "ContactForceModel"
    speed: "SpeedRange"
    kinematics: str = "exact"
    description: str = ""
    source: str = ""
    origin: str = "<mapping>"
    document: "CaseDocument | None" = field(default=None, repr=False, compare=False)


@dataclass(frozen=True)
class SuspendedWheelsetCaseWithForces(SuspendedWheelsetCase):
    """A suspended-wheelset case whose file has a ``[contact_forces]`` table.

    The same as :class:`railcore.parameters.SuspendedWheelsetCase` plus ``contact_forces``, which
    both models and every command read (``getattr(case, "contact_forces", None)``). A file without
    the table gives a plain ``SuspendedWheelsetCase`` (no ``contact_forces``): the library then
    runs linear creep and the nonlinear commands their own default (Shen-Hedrick-Elkins, mu 0.3,
    a flange spring on cones), as before the table existed.

    Attributes
    ----------
    contact_forces : railcore.contact_model.ContactForceModel
    """

    contact_forces: "ContactForceModel | None" = None


# --------------------------------------------------------------------------------------------------
# Geometry and static loads
# --------------------------------------------------------------------------------------------------

def wheelset_positions(l_x_b: Sequence[float], l_x_c: float = 0.0) -> np.ndarray:
    """Axle positions along x, front first, m.

    One bogie (``len(l_x_b) == 1``): +l_x_b, -l_x_b about the bogie centre. Two bogies: bogie
    centres at +l_x_c and -l_x_c, axles at +-l_x_bk about each. No bogie: one wheelset at 0.
    """
    if len(l_x_b) == 0:
        return np.zeros(1)
    centres = [0.0] if len(l_x_b) == 1 else [l_x_c, -l_x_c]
    return np.array([c + s * l for c, l in zip(centres, l_x_b) for s in (1.0, -1.0)])


def static_axle_loads(m_w: Sequence[float], m_b: Sequence[float] = (), l_x_b: Sequence[float] = (),
                      dx_b: Sequence[float] | None = None, m_c: float | None = None, l_x_c: float = 0.0,
                      dx_c: float = 0.0, W_c: float = 0.0, g: float = GRAVITY) -> np.ndarray:
    """Static axle loads of a vehicle from its masses and geometry, N.

    Each body rests on two supports along x, so the vertical forces follow from the force and
    pitch-moment balance of each body alone, top down: the carbody on the two bogie centres
    (through the secondary suspension), each bogie frame on its two axles (through the primary
    suspension), each wheelset on the rails. Laterally symmetric: each wheel carries W_j / 2.

        carbody:  R_k = m_c g (l_x_c +- dx_c) / (2 l_x_c)            (+ for b1, - for b2)
        bogie k:  P_kj = (R_k + m_bk g) / 2 +- m_bk g dx_bk / (2 l_x_bk)   (+ front axle)
        wheelset: W_j = P_kj + m_wj g

    For a symmetric car (dx = 0, equal masses) W_j = g (m_w + m_b / 2 + m_c / 4).

    Parameters
    ----------
    m_w : sequence of float
        Wheelset masses, kg, front first (1, 2 or 4 of them).
    m_b, l_x_b : sequences of float
        Bogie frame masses (kg) and half wheelbases (m), front first (0, 1 or 2 bogies;
        2 wheelsets per bogie).
    dx_b : sequence of float, optional
        CG offsets of the frames ahead of the bogie centres, m (default 0).
    m_c : float, optional
        Carbody mass, kg (two bogies only).
    l_x_c, dx_c : float
        Half the bogie-centre distance and the carbody CG offset ahead of the midpoint, m.
    W_c : float
        Vertical load of a fixed body on the single bogie (model "bogie") or on the suspended
        wheelset, N, at the bogie centre (or the wheelset).
    g : float
        Gravity, m/s^2.

    Returns
    -------
    numpy.ndarray
        W_j, N, front first: the vertical load each wheelset puts on the rails.

    Raises
    ------
    ValueError
        For an inconsistent topology or a CG outside its supports (a negative axle load).
    """
    m_w = np.asarray(m_w, dtype=float)
    n_b = len(m_b)
    if len(l_x_b) != n_b or m_w.size != max(1, 2 * n_b):
        raise ValueError(f"{m_w.size} wheelsets and {n_b} bogies (with {len(l_x_b)} wheelbases): expected 1 "
                         "wheelset and no bogie, 2 and 1, or 4 and 2")
    dx_b = np.zeros(n_b) if dx_b is None else np.asarray(dx_b, dtype=float)
    if n_b == 0:
        loads = m_w * g + W_c
    else:
        if n_b == 2:
            if m_c is None or not l_x_c > 0.0:
                raise ValueError("two bogies need a carbody mass m_c and l_x_c > 0")
            R = [m_c * g * (l_x_c + dx_c) / (2.0 * l_x_c), m_c * g * (l_x_c - dx_c) / (2.0 * l_x_c)]
            if min(R) <= 0.0:
                raise ValueError(f"the carbody's loads on the bogie centres {R} N are not both positive: its centre "
                                 f"of gravity (dx_c = {dx_c:g} m) lies beyond its supports (+-{l_x_c:g} m)")
        else:
            R = [W_c]
        loads = []
        for k in range(n_b):
            mb_g = m_b[k] * g
            common = 0.5 * (R[k] + mb_g)
            tilt = mb_g * dx_b[k] / (2.0 * l_x_b[k])
            if common - abs(tilt) <= 0.0:
                raise ValueError(f"bogie b{k + 1}'s loads on its axles are not both positive: its centre of gravity "
                                 f"(dx_b = {dx_b[k]:g} m) lies beyond its supports (+-{l_x_b[k]:g} m)")
            loads += [common + tilt, common - tilt]
        loads = np.array(loads) + m_w * g
    if np.any(loads <= 0.0):
        raise ValueError(f"static axle loads {loads.tolist()} N: a centre of gravity lies beyond its supports")
    return np.asarray(loads, dtype=float)


def vehicle_of_suspended_wheelset(case: "SuspendedWheelsetCase") -> Vehicle:
    """The suspended wheelset as the one-wheelset vehicle: its wheelset (``W`` as given), two
    axleboxes at y = +-d_p tied to the fixed frame at the axle height r_0, no bogie, no body."""
    p = case.primary
    w = case.wheelset
    primary = tuple(PrimarySuspension(1, s, p.k_x_p, p.k_y_p, p.k_z_p, p.c_x_p, p.c_y_p, p.c_z_p,
                                      _sign(s) * p.d_p, w.r_0, None) for s in SIDES)
    return Vehicle(model="suspended_wheelset", wheelsets=(w,), wheelset_x=(0.0,), wheelset_bogie=(None,),
                   creep=(SideCreep(case.creep, case.creep),), primary=primary)


__all__ = ["SIDES", "TOPOLOGIES", "BogieFrame", "Carbody", "FixedBody", "PrimarySuspension",
           "SecondarySuspension", "SideCreep", "SuspendedWheelsetCaseWithForces", "SidedWheelProfiles", "Vehicle", "VehicleCase", "YawDamper",
           "static_axle_loads", "vehicle_of_suspended_wheelset", "wheelset_positions"]
