"""The formulation-neutral description of a suspended-wheelset problem.

Plain frozen dataclasses in SI units and thesis notation (see ``docs/notation.md``).
They are built from TOML case files by :mod:`railcore.case_file` and consumed by
both :mod:`native_model` and :mod:`exudyn_models`; neither model adds parameters
of its own to them.

Axes (track frame, moving with the vehicle at speed V): x forward, y to the left,
z up. The left wheel is at y = +a.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING, Literal

import math

import numpy as np

from railcore.creep.coefficients import CreepCoefficients
from railcore.errors import ModelError

if TYPE_CHECKING:  # pragma: no cover - for annotations only
    from railcore.case_document import CaseDocument
    from railcore.geometry.profile_contact import ContactTable, WheelsetContact
    from railcore.profiles import Profile, TrackLayout

#: Standard gravity used throughout railhunt, m/s^2.
GRAVITY = 9.81

#: Conversion factor m/s -> km/h (used in reports only).
KMH_PER_M_S = 3.6

Kinematics = Literal["exact", "textbook"]


@dataclass(frozen=True)
class ConicalProfile:
    """Conical wheel treads on knife-edge rails.

    Attributes
    ----------
    gamma : float
        Conicity, the slope dr/dy of the tread (-), so the rolling radii of a
        wheelset displaced by y are r0 +- gamma*y. The contact angle is
        ``delta0 = atan(gamma)``.
    """

    gamma: float

    @property
    def contact_angle(self) -> float:
        """Contact angle delta0 = atan(gamma), rad."""
        return math.atan(self.gamma)


@dataclass(frozen=True)
class WheelRailProfiles:
    """Real wheel and rail profiles in a track layout (``[wheelset] profile = "profiles"``).

    The contact geometry is the rigid 2-D contact of :mod:`railcore.geometry.profile_contact`
    (no yaw), tabulated over the lateral displacement y.

    Attributes
    ----------
    wheel, rail : railcore.profiles.Profile
        The profiles as read (the rail with the cant already in its data, see
        ``Profile.inclination``). Not compared: two objects are equal when their
        names, paths, layout and table settings are.
    wheel_name, rail_name : str
        As given in the case file (a built-in profile name or a path).
    wheel_path, rail_path : str
        The resolved file paths.
    layout : railcore.profiles.TrackLayout
        Gauge, gauge depth, rail inclination, flange-back distance and r0 (the
        nominal rolling radius ``wheelset.r_0``: the tape circle is at r0 from the axle).
    y_max : float
        Half-range of the contact table, m.
    n_table : int
        Number of table entries (odd, so y = 0 is one of them).
    """

    wheel_name: str
    rail_name: str
    wheel_path: str
    rail_path: str
    layout: "TrackLayout"
    y_max: float
    n_table: int
    wheel: "Profile" = field(compare=False, repr=False)
    rail: "Profile" = field(compare=False, repr=False)

    @property
    def y_values(self) -> np.ndarray:
        """The table's lateral displacements, linspace(-y_max, y_max, n_table) with the middle exactly 0, m."""
        y = np.linspace(-self.y_max, self.y_max, self.n_table)
        y[self.n_table // 2] = 0.0
        return y

    def table(self) -> "ContactTable":
        """The rigid contact table over :attr:`y_values` (cached by railcore.geometry.profile_contact).

        Raises ``ValueError``/``RuntimeError`` from the contact search if the
        wheel does not touch the rail somewhere in the table (the case reader
        turns that into a CaseError when the case is loaded).
        """
        from railcore.geometry.profile_contact import contact_table

        return contact_table(self.wheel, self.rail, self.layout, self.y_values)

    @cached_property
    def centred(self) -> "WheelsetContact":
        """The contact of the centred wheelset (the table entry at y = 0)."""
        return self.table().contacts[self.n_table // 2]

    @property
    def a(self) -> float:
        """Half the lateral distance between the two contact points at y = 0, m."""
        c = self.centred
        return 0.5 * float(c.left.wheel_point[0] - c.right.wheel_point[0])

    @property
    def contact_angle(self) -> float:
        """Contact angle delta0 of the centred wheelset (mean of both sides, equal by symmetry), rad."""
        c = self.centred
        return 0.5 * (c.left.delta + c.right.delta)

    @property
    def rolling_radius(self) -> float:
        """Rolling radius of the centred wheelset (mean of both sides), m."""
        c = self.centred
        return 0.5 * (c.left.r + c.right.r)

    @property
    def gamma(self) -> float:
        """Not defined: raises :class:`railcore.errors.ModelError`."""
        raise ModelError(NO_SINGLE_CONICITY)


#: Message of the ModelError raised by ``Wheelset.gamma`` for a profile case.
NO_SINGLE_CONICITY = ("the profile case has no single conicity; see railhunt contact for the equivalent "
                      "conicity")


@dataclass(frozen=True)
class Wheelset:
    """Inertia and geometry of one wheelset.

    Attributes
    ----------
    m_w : float
        Mass, kg.
    I_x_w, I_y_w, I_z_w : float
        Roll, spin (about the axle) and yaw moments of inertia, kg m^2.
        ``I_y_w = 0`` removes the gyroscopic coupling.
    r_0 : float
        Nominal rolling radius, m.
    a : float
        Half the lateral distance between the nominal contact points, m. For
        profile cases it is derived when the case is read, from the contact
        table at y = 0 (``WheelRailProfiles.a``).
    W : float
        Vertical axle load carried by the wheelset (dead load through the
        axleboxes, including the wheelset's own weight if it is meant to), N.
    profile : ConicalProfile or WheelRailProfiles
        Wheel/rail profile pair: cones on knife edges, or real profiles.
    """

    m_w: float
    I_x_w: float
    I_y_w: float
    I_z_w: float
    r_0: float
    a: float
    W: float
    profile: ConicalProfile | WheelRailProfiles

    @property
    def gamma(self) -> float:
        """Conicity of the profile pair, -.

        Raises
        ------
        railcore.errors.ModelError
            For real profiles (``WheelRailProfiles``): they have no single conicity.
        """
        if not isinstance(self.profile, ConicalProfile):
            raise ModelError(NO_SINGLE_CONICITY)
        return self.profile.gamma

    @property
    def is_conical(self) -> bool:
        """True for conical treads on knife-edge rails."""
        return isinstance(self.profile, ConicalProfile)


@dataclass(frozen=True)
class Material:
    """Elastic constants of wheel and rail, and the rail crown radius for Hertz.

    Attributes
    ----------
    E_w, nu_w, E_r, nu_r : float
        Young's moduli (Pa) and Poisson's ratios (-) of wheel and rail.
    R_r : float or None
        Rail crown (transverse) radius, m. A knife edge has none, so Hertz needs
        it for conical cases; None for profile cases (the rail curvature comes
        from the rail profile).
    """

    E_w: float
    nu_w: float
    E_r: float
    nu_r: float
    R_r: float | None


@dataclass(frozen=True)
class Creep:
    """Linear creep coefficients per contact and where they came from.

    Attributes
    ----------
    coefficients : CreepCoefficients
        f11 (lateral, N), f12 (lateral/spin, N m), f22 (spin, N m^2),
        f33 (longitudinal, N), with the reduction factor already applied.
    reduction : float
        Creep reduction factor applied to the Kalker values, 0 < reduction <= 1.
    source : str
        ``"given"`` or ``"hertz-kalker"``.
    material : Material or None
        The material data the coefficients were computed from, if any.
    """

    coefficients: CreepCoefficients
    reduction: float = 1.0
    source: str = "given"
    material: Material | None = None


@dataclass(frozen=True)
class PrimarySuspension:
    """Primary suspension, per axlebox (two axleboxes at y = +-d_p).

    Attributes
    ----------
    k_x_p, k_y_p, k_z_p : float
        Longitudinal, lateral and vertical stiffness per axlebox, N/m.
    c_x_p, c_y_p, c_z_p : float
        Longitudinal, lateral and vertical damping per axlebox, N s/m.
    d_p : float
        Lateral semi-distance between the axleboxes, m.
    """

    k_x_p: float
    k_y_p: float
    c_x_p: float
    c_y_p: float
    d_p: float
    k_z_p: float = 0.0
    c_z_p: float = 0.0


@dataclass(frozen=True)
class SpeedRange:
    """Forward speed range searched for bifurcations, m/s."""

    V_min: float
    V_max: float
    n_scan: int = 40


@dataclass(frozen=True)
class SuspendedWheelsetCase:
    """A suspended wheelset running on straight, perfect track.

    Attributes
    ----------
    name : str
        Case name.
    kinematics : {"exact", "textbook"}
        Contact kinematics of the native linkage model (see ``docs/linkage.md``).
    wheelset, creep, primary, speed
        The problem data.
    description, source : str
        Free text; ``source`` cites where the numbers come from.
    origin : str
        The file (or built-in name) the case was read from, for messages.
    document : railcore.case_document.CaseDocument or None
        The case-file tables as written, kept by the reader (None for a case built
        directly): read a parameter by its path with :func:`railcore.case_file.get_parameter`,
        change parameters with :func:`railcore.case_file.with_parameters`. Not compared and
        not in the repr.

    Notes
    -----
    Change parameters with :func:`railcore.case_file.with_parameters`, not with
    ``dataclasses.replace``: replace cannot set values that are derived from the case file
    (``Wheelset.gamma`` is the property ``profile.gamma``, not a field, and the creep
    coefficients of a [material] case follow from the wheelset's geometry and load), and it
    checks nothing.
    """

    name: str
    wheelset: Wheelset
    creep: Creep
    primary: PrimarySuspension
    speed: SpeedRange
    kinematics: Kinematics = "exact"
    description: str = ""
    source: str = ""
    origin: str = "<mapping>"
    model: str = field(default="suspended_wheelset")
    document: "CaseDocument | None" = field(default=None, repr=False, compare=False)

    def with_kinematics(self, kinematics: Kinematics) -> "SuspendedWheelsetCase":
        """The same case with other contact kinematics (its case-file tables follow)."""
        document = None if self.document is None else self.document.with_value(("case", "kinematics"), kinematics)
        return replace(self, kinematics=kinematics, document=document)
