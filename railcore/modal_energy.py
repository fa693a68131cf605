"""Modal kinetic-energy shares of a linear system, and a hunting-mode label from them.

For an eigenpair ``(lambda, v)`` of the state matrix of ``M q'' + C q' + K q = 0`` (state
``x = [q; q']``, so ``v = [u; lambda u]`` with the displacement part ``u``), the velocity amplitude
is ``lambda u`` and the modal kinetic energy is

    T = 1/2 |lambda|^2 u^H M u                                     (J per unit^2 of u)

The coordinates are grouped into bodies by their name: ``"<body>.<coord>"`` belongs to body
``<body>`` (vehicle coordinates ``"w1.y"``, ``"b2.psi"``, ``"c.phi"``), a plain name (``"y"``,
``"psi"``: a suspended wheelset) to one body called ``""``. With ``u_k`` the body's part of ``u``
and ``M_kk`` its diagonal block of ``M``, the kinetic energy of body ``k`` is

    T_k = 1/2 |lambda|^2 u_k^H M_kk u_k   (>= 0: M_kk is a principal block of a positive matrix)

and its share ``s_k = T_k / sum_l T_l``. The body shares sum to 1 exactly (to rounding) and do
not change when ``v`` is scaled by any complex number. When ``M`` couples two bodies (it does not
for the vehicle assembly's body-wise absolute coordinates, for which ``sum_k T_k = T``) the
coupling energy ``T - sum_k T_k`` is not assigned to either body; it is reported as
``coupling_share = (T - sum_k T_k) / sum_k T_k`` so that a reader sees when the partition is
not the whole energy.

Motions within a body: coordinate ``i`` of body ``k`` gets

    e_i = 1/2 |lambda|^2 Re( conj(u_i) (M_kk u_k)_i )

i.e. its diagonal term ``M_ii |u_i|^2`` plus half of every cross term ``2 Re(conj(u_i) M_ij u_j)``
with another coordinate ``j`` of the same body (the symmetric split: ``M_kk`` is symmetric, so
``sum_i e_i = T_k`` exactly). A motion share ``e_i / sum_l T_l`` can be slightly negative when a
strong off-diagonal mass term (a roll-lateral coupling of a body whose reference point is not its
centre of gravity) opposes a small diagonal term; for diagonal ``M_kk`` every share is ``>= 0``.
Coordinate names map to motions as ``y`` lateral, ``psi`` yaw, ``phi`` roll, ``x`` longitudinal,
``z`` vertical, ``chi`` pitch (:data:`MOTIONS`); any other name (a spin angle, say) is the
motion ``"other"``, so the motion shares of a body still sum to its share.

Groups and the label
--------------------
Bodies are grouped by name: ``"c"`` the carbody, ``"b<n>"`` bogie frames, ``"w<n>"`` and the
plain one-body ``""`` wheelsets, anything else ``"other"``. The label of a mode
(:func:`hunting_label`):

* ``"wheelset hunting"``: every body with energy is a wheelset and none is a frame or the carbody
  (a suspended wheelset, or wheelsets on their own);
* ``"carbody hunting"`` (primary hunting): the carbody carries more than half the kinetic energy,
  ``s_carbody > 1/2``;
* ``"bogie hunting"`` (secondary hunting): frames and wheelsets together carry more than half,
  ``s_frames + s_wheelsets > 1/2``;
* ``"unclassified"``: neither (bodies of unknown names carry at least half).

Cars of a trainset
------------------
A trainset's bodies are ``"c<i>.<body>"`` (``"c2.w1"``, ``"c2.c"``: car 2's wheelset and
carbody, :mod:`railcore.trainset`): the group is that of ``<body>``, and the car shares
``s_car = sum of its bodies' shares`` sum to 1. The mode is *localized* on its largest car when
that car carries more than :data:`LOCALIZED` (1/2) of the kinetic energy, else *spread* along the
train (:attr:`ModalEnergy.localized`): the same majority rule as the label, for the same reason
(one threshold without gap or overlap); a mode shared by N equal cars has about 1/N each.

Why 1/2: the distinction is "which part of the vehicle moves", and with two parts (carbody
against running gear) the majority of the kinetic energy is the one threshold that leaves
neither a gap nor an overlap and needs no tuning per vehicle. A frequency threshold is not used:
carbody hunting is typically the low-frequency mode (about 1-2 Hz, the carbody on its secondary
suspension) and bogie hunting the high-frequency one (5-10 Hz), but where the two frequencies
lie depends on the vehicle, while the energy split does not. ``dominance`` (the winning group's
share minus one half) says how clear the label is: a mode within a few per cent of 1/2 is a
coupled carbody-bogie mode whatever its label. See ``docs/mode_classification.md``.

Units: eigenvalues in 1/s, frequencies in Hz, energies in J per unit^2 of the eigenvector
(only the shares, which are dimensionless, are meaningful for an eigenvector of arbitrary scale).
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from railcore.linear_system import LinearSystem

__all__ = [
    "MOTIONS",
    "GROUPS",
    "LABELS",
    "BodyEnergy",
    "ModalEnergy",
    "split_coordinate",
    "car_of",
    "LOCALIZED",
    "body_group",
    "modal_energy",
    "hunting_label",
    "classify_modes",
    "classify_critical_modes",
]

#: The motion each coordinate name describes (track axes: x forward, y left, z up).
MOTIONS = {"y": "lateral", "psi": "yaw", "phi": "roll", "x": "longitudinal", "z": "vertical", "chi": "pitch"}
#: The order motions are listed in (the hunting motions first).
_MOTION_ORDER = ("lateral", "yaw", "roll", "longitudinal", "vertical", "pitch", "other")
#: Body groups, in report order.
GROUPS = ("carbody", "frames", "wheelsets", "other")
#: The labels :func:`hunting_label` gives.
LABELS = ("wheelset hunting", "carbody hunting", "bogie hunting", "unclassified")

#: A group with more than this share of the kinetic energy names the mode (see the module notes).
MAJORITY = 0.5
#: A trainset mode whose largest car has more than this share is localized on that car.
LOCALIZED = 0.5

_WHEELSET = re.compile(r"w\d*")
_FRAME = re.compile(r"b\d*")
_CAR = re.compile(r"(c\d+)\.(.+)")


def car_of(body: str) -> str:
    """The car of a trainset body name (``"c2.w1"`` -> ``"c2"``); ``""`` for a single vehicle's."""
    m = _CAR.fullmatch(body)
    return m.group(1) if m else ""


def split_coordinate(name: str) -> tuple[str, str]:
    """``"<body>.<coord>"`` -> ``(body, coord)``; a plain ``"<coord>"`` -> ``("", coord)``.

    The split is at the last dot, so a body name may itself contain dots.
    """
    body, dot, coord = name.rpartition(".")
    return (body, coord) if dot else ("", name)


def body_group(body: str) -> str:
    """The group of a body name: ``"carbody"`` (``c``), ``"frames"`` (``b1``, ``b2``, ...),
    ``"wheelsets"`` (``w1``, ..., and ``""``, the one body of plain coordinate names), else
    ``"other"``."""
    m = _CAR.fullmatch(body)
    if m:  # a trainset's car i: the group of its own body
        body = m.group(2)
    if body == "c":
        return "carbody"
    if _FRAME.fullmatch(body):
        return "frames"
    if body == "" or _WHEELSET.fullmatch(body):
        return "wheelsets"
    return "other"


@dataclass(frozen=True)
class BodyEnergy:
    """One body's share of a mode's kinetic energy.

    Attributes
    ----------
    body : str
        Body name (``""`` for plain coordinate names).
    group : str
        One of :data:`GROUPS`.
    share : float
        ``T_k / sum_l T_l`` (-), in [0, 1].
    motions : tuple of (str, float)
        ``(motion, share)`` of the body's coordinates (symmetric split of the body's mass
        coupling, shares of the whole mode's energy), in the order of :data:`MOTIONS`, motions the
        body does not have left out; they sum to ``share``.
    """

    body: str
    group: str
    share: float
    motions: tuple[tuple[str, float], ...]

    def motion_share(self, motion: str) -> float:
        """The share of ``motion`` (``"lateral"``, ``"yaw"``, ...) in this body (0 if absent)."""
        return dict(self.motions).get(motion, 0.0)

    def to_dict(self) -> dict[str, Any]:
        return {"body": self.body, "group": self.group, "share": self.share, "motions": dict(self.motions)}


@dataclass(frozen=True)
class ModalEnergy:
    """Kinetic-energy distribution of one mode, and its label.

    Attributes
    ----------
    eigenvalue : complex
        ``lambda`` (1/s).
    frequency_hz : float
        ``|Im lambda| / (2 pi)`` (Hz).
    damping_ratio : float
        ``-Re lambda / |lambda|`` (-).
    speed : float
        Speed of the linear system (m/s).
    kinetic_energy : float
        ``sum_k T_k`` for the eigenvector as given (J per unit^2 of the eigenvector; scale-dependent).
    bodies : tuple of BodyEnergy
        In the order the bodies first appear in the coordinates.
    groups : tuple of (str, float)
        ``(group, share)`` for every group of :data:`GROUPS` (0 where the system has none).
    motions : tuple of (str, float)
        ``(motion, share)`` summed over the bodies (e.g. all lateral motion), for the motions
        the system has, in the order of :data:`MOTIONS`.
    coupling_share : float
        ``(T - sum_k T_k) / sum_k T_k`` (-): mass coupling between bodies, 0 for a block-diagonal M.
    label : str
        One of :data:`LABELS` (:func:`hunting_label`).
    dominance : float
        Share of the group that decided the label minus 1/2 (-); 1/2 for a one-group system.
    cars : tuple of (str, float)
        ``(car, share)`` per car of a trainset (``"c1"``, ...), in train order; empty for a
        single vehicle.
    """

    eigenvalue: complex
    frequency_hz: float
    damping_ratio: float
    speed: float
    kinetic_energy: float
    bodies: tuple[BodyEnergy, ...]
    groups: tuple[tuple[str, float], ...]
    motions: tuple[tuple[str, float], ...]
    coupling_share: float
    label: str
    dominance: float
    cars: tuple[tuple[str, float], ...] = ()

    @property
    def largest_car(self) -> tuple[str, float] | None:
        """The car with the largest share and that share (None for a single vehicle)."""
        return max(self.cars, key=lambda c: c[1]) if self.cars else None

    @property
    def localized(self) -> bool | None:
        """A trainset mode with more than :data:`LOCALIZED` of its energy on one car (None for a
        single vehicle)."""
        return None if not self.cars else self.largest_car[1] > LOCALIZED

    def group_share(self, group: str) -> float:
        """Share of ``group`` (one of :data:`GROUPS`)."""
        return dict(self.groups)[group]

    def body(self, name: str) -> BodyEnergy:
        """The :class:`BodyEnergy` of body ``name``."""
        for b in self.bodies:
            if b.body == name:
                return b
        raise KeyError(f"no body {name!r}; the bodies are {[b.body for b in self.bodies]}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready plain types (complex as ``[re, im]``)."""
        return {
            "eigenvalue": [float(self.eigenvalue.real), float(self.eigenvalue.imag)],
            "frequency_hz": self.frequency_hz,
            "damping_ratio": self.damping_ratio,
            "speed": self.speed,
            "kinetic_energy": self.kinetic_energy,
            "label": self.label,
            "dominance": self.dominance,
            "groups": dict(self.groups),
            "motions": dict(self.motions),
            "coupling_share": self.coupling_share,
            "bodies": [b.to_dict() for b in self.bodies],
            **({"cars": dict(self.cars), "localized": self.localized,
                "largest_car": self.largest_car[0]} if self.cars else {}),
        }


def hunting_label(group_shares: dict[str, float]) -> tuple[str, float]:
    """The label of a mode from its group shares, and its dominance.

    Parameters
    ----------
    group_shares : dict of str to float
        Share (-) of each group of :data:`GROUPS` present; absent groups count as 0. A group
        present with share 0 still counts as present (a frame that does not move in this mode
        makes the system a bogie, not a lone wheelset).

    Returns
    -------
    label : str
        See the module notes: ``"wheelset hunting"`` if wheelsets are the only group present,
        ``"carbody hunting"`` if the carbody has more than :data:`MAJORITY`, ``"bogie hunting"``
        if frames and wheelsets together have more, else ``"unclassified"``.
    dominance : float
        The deciding share minus 1/2 (-).
    """
    carbody = group_shares.get("carbody", 0.0)
    running_gear = group_shares.get("frames", 0.0) + group_shares.get("wheelsets", 0.0)
    present = set(group_shares)
    if present == {"wheelsets"}:
        return "wheelset hunting", group_shares["wheelsets"] - MAJORITY
    if carbody > MAJORITY:
        return "carbody hunting", carbody - MAJORITY
    if running_gear > MAJORITY:
        return "bogie hunting", running_gear - MAJORITY
    return "unclassified", max(carbody, running_gear) - MAJORITY


def _bodies(coordinates: Sequence[str]) -> dict[str, list[int]]:
    """Body name -> indices of its coordinates, bodies in order of first appearance."""
    out: dict[str, list[int]] = {}
    for i, name in enumerate(coordinates):
        out.setdefault(split_coordinate(name)[0], []).append(i)
    return out


class _Layout:
    """What a mode's classification reads off the coordinate names alone (:func:`_layout`): the
    bodies in order of first appearance, each one's coordinate indices (list and ``np.ix_`` grid of
    its mass block), the motion of each of its coordinates, its group and car; the mask of the
    bodies' own mass blocks; the motions present."""

    __slots__ = ("bodies", "indices", "grids", "motions", "groups", "cars", "own_block", "present")


@functools.lru_cache(maxsize=64)
def _layout(coordinates: tuple) -> _Layout:
    """The :class:`_Layout` of ``coordinates``, kept per coordinate tuple (a study's samples and
    crossings share one)."""
    n = len(coordinates)
    out = _Layout()
    bodies = _bodies(coordinates)
    out.bodies = tuple(bodies)
    out.indices = tuple(bodies.values())
    out.grids = tuple(np.ix_(idx, idx) for idx in out.indices)
    out.motions = tuple(tuple(MOTIONS.get(split_coordinate(coordinates[i])[1], "other") for i in idx)
                        for idx in out.indices)
    out.groups = tuple(body_group(b) for b in out.bodies)
    out.cars = tuple(car_of(b) for b in out.bodies)
    own = np.zeros((n, n), dtype=bool)
    for grid in out.grids:
        own[grid] = True
    own.setflags(write=False)
    out.own_block = own
    out.present = frozenset(MOTIONS.get(split_coordinate(c)[1], "other") for c in coordinates)
    return out


def _displacement(system: LinearSystem, eigenvalue: complex, eigenvector) -> np.ndarray:
    n = system.n_dof
    if eigenvector is None:
        lam, vectors = system.eigen()
        k = int(np.argmin(np.abs(lam - eigenvalue)))
        # The nearest eigenvalue must be this one and not a neighbour: a relative gap of 1e-6 is
        # far above LAPACK's eigenvalue error (eps times |A|) and far below any physical splitting.
        if abs(lam[k] - eigenvalue) > 1e-6 * max(abs(eigenvalue), float(np.max(np.abs(lam)))):
            raise ValueError(f"{eigenvalue!r} is not an eigenvalue of the system (nearest {lam[k]!r})")
        return vectors[:n, k]
    v = np.asarray(eigenvector, dtype=complex).ravel()
    if v.size == 2 * n:
        return v[:n]
    if v.size == n:
        return v
    raise ValueError(f"eigenvector has {v.size} entries, expected n = {n} (displacements) or 2n = {2 * n} (state)")


def modal_energy(system: LinearSystem, eigenvalue: complex, eigenvector=None) -> ModalEnergy:
    """Kinetic-energy shares per body, motion and group of one mode of ``system``.

    Parameters
    ----------
    system : LinearSystem
        The system (``M`` in kg, kg m^2; coordinates named ``"<body>.<coord>"`` or plain).
    eigenvalue : complex
        The mode's eigenvalue (1/s). A complex pair gives the same shares for either member.
    eigenvector : array_like, optional
        Its right eigenvector, the state ``[u; lambda u]`` (2n) or the displacements ``u`` (n), any
        complex scaling. Default: the eigenvector of the eigenvalue of ``system`` nearest
        ``eigenvalue`` (which must then agree to 1e-6 relative).

    Returns
    -------
    ModalEnergy

    Raises
    ------
    ValueError
        For a mode without kinetic energy (``lambda = 0`` or ``u = 0``: a rigid-body or static
        mode has no shares), or an eigenvector of the wrong size.
    """
    eigenvalue = complex(eigenvalue)
    u = _displacement(system, eigenvalue, eigenvector)
    M = system.M
    layout = _layout(tuple(system.coordinates))
    scale = 0.5 * abs(eigenvalue) ** 2
    energies: dict[str, np.ndarray] = {}
    for body, idx, grid in zip(layout.bodies, layout.indices, layout.grids):
        uk = u[idx]
        # symmetric split: Re(conj(u_i) (M_kk u_k)_i) sums over i to u_k^H M_kk u_k exactly
        energies[body] = scale * np.real(np.conj(uk) * (M[grid] @ uk))
    partitioned = float(sum(e.sum() for e in energies.values()))
    # The coupling from the inter-body blocks themselves, not as T - sum T_k: exactly 0 for a
    # block-diagonal M instead of a rounding residue.
    off = np.where(layout.own_block, 0.0, M)
    coupling = scale * float(np.real(np.conj(u) @ off @ u))
    if not (partitioned > 0.0 and math.isfinite(partitioned)):
        raise ValueError(f"the mode lambda = {eigenvalue!r} has no kinetic energy (rigid-body or static mode)")

    body_rows = []
    group_sums = {}
    motion_sums = dict.fromkeys(_MOTION_ORDER, 0.0)
    for body, motions_of, group in zip(layout.bodies, layout.motions, layout.groups):
        per_motion: dict[str, float] = {}
        for motion, e in zip(motions_of, energies[body].tolist()):
            per_motion[motion] = per_motion.get(motion, 0.0) + e / partitioned
        motions = tuple((m, per_motion[m]) for m in _MOTION_ORDER if m in per_motion)
        share = float(energies[body].sum()) / partitioned
        body_rows.append(BodyEnergy(body=body, group=group, share=share, motions=motions))
        group_sums[group] = group_sums.get(group, 0.0) + share
        for m, s in motions:
            motion_sums[m] += s

    label, dominance = hunting_label(group_sums)
    car_sums: dict[str, float] = {}
    for b, car in zip(body_rows, layout.cars):
        if car:
            car_sums[car] = car_sums.get(car, 0.0) + b.share
    present = layout.present
    return ModalEnergy(
        eigenvalue=eigenvalue,
        frequency_hz=abs(eigenvalue.imag) / (2.0 * math.pi),
        damping_ratio=-eigenvalue.real / abs(eigenvalue),
        speed=system.speed,
        kinetic_energy=partitioned,
        bodies=tuple(body_rows),
        groups=tuple((g, group_sums.get(g, 0.0)) for g in GROUPS),
        motions=tuple((m, motion_sums[m]) for m in _MOTION_ORDER if m in present),
        coupling_share=coupling / partitioned,
        label=label,
        dominance=dominance,
        cars=tuple(car_sums.items()),
    )


def classify_modes(pairs: Iterable[tuple[LinearSystem, complex]]) -> tuple[ModalEnergy, ...]:
    """:func:`modal_energy` of each ``(system, eigenvalue)`` pair (eigenvectors recomputed).

    Parameters
    ----------
    pairs : iterable of (LinearSystem, complex)
        A system and one of its eigenvalues (1/s), e.g. the crossing eigenvalue at ``V_cr``.

    Returns
    -------
    tuple of ModalEnergy
    """
    return tuple(modal_energy(system, eigenvalue) for system, eigenvalue in pairs)


def classify_critical_modes(result, family, *, all_crossings: bool = False) -> tuple[ModalEnergy, ...]:
    """Classify the crossing mode(s) of a critical-speed search.

    Parameters
    ----------
    result : railcore.critical_speed.CriticalSpeedResult
        The search; its crossings carry the eigenvalue and the displacement mode shape.
    family : SpeedFamily
        The family searched (for the mass matrix at each crossing speed, ``family.at(V).M``);
        its coordinates must be ``result.coordinates``.
    all_crossings : bool
        False (default): only the first destabilising crossing (``result.critical_speed``), an
        empty tuple if there is none; True: every crossing, in speed order.

    Returns
    -------
    tuple of ModalEnergy
        One per classified crossing.
    """
    if result.coordinates and tuple(result.coordinates) != tuple(family.coordinates):
        raise ValueError(f"result coordinates {result.coordinates} differ from the family's {family.coordinates}")
    if all_crossings:
        crossings = result.crossings
    else:
        crossings = () if result.critical_speed is None else (result.critical_speed,)
    return tuple(modal_energy(family.at(c.speed), c.eigenvalue, np.array(c.mode)) for c in crossings)
