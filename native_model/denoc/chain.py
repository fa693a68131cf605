"""Constant description of a serial chain (the *model*) and its workspace (*data*).

Follows the serial-chain bookkeeping of S. K. Saha's DeNOC formulation
(Saha, "Dynamics of serial multibody systems using the decoupled natural
orthogonal complement matrices", ASME J. Appl. Mech. 66, 1999; and
H. Chaudhary & S. K. Saha, "Dynamics and Balancing of Multibody Systems",
Springer 2009, ch. 2 "Dynamic modelling"): bodies ``1..n`` are joined by
one-degree-of-freedom revolute or prismatic joints, joint ``i`` connecting
body ``i-1`` (body 0 = fixed base = world frame) to body ``i``.

Geometry convention (fixed; other code depends on it)
-----------------------------------------------------
* ``axis`` of link ``i`` is a unit vector expressed in the frame of link
  ``i-1`` (world frame for link 1).
* ``origin`` is the position [m] of the frame origin ``O_i`` of link ``i`` in
  the frame of link ``i-1`` at zero joint value.
* Frame ``i`` = frame ``i-1`` translated by ``origin`` (plus
  ``theta_i * axis`` for a prismatic joint) and, for a revolute joint,
  rotated by ``Rot(axis, theta_i)`` about the axis through ``O_i``.
* ``com`` is the mass centre ``C_i`` [m] in frame ``i``; ``inertia`` the
  3x3 inertia tensor [kg m^2] about ``C_i`` in frame ``i``.

Massless, inertia-free "virtual links" are allowed: linkage mechanisms such
as the railway wheelset use them to realise multi-dof joints.  Only the
generalized inertia has to be nonsingular for forward dynamics.

The model is separate from the workspace (Pinocchio/RBDL style):
:class:`Chain` is immutable; :meth:`Chain.create_data` returns a
:class:`ChainData` that the algorithms fill.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

JOINT_TYPES = ("revolute", "prismatic")

# Validation tolerances: the inputs come from hand-written parameter files,
# so we accept rounding noise at the ~1e-9 level but nothing larger.
_AXIS_UNIT_TOL = 1e-9
_INERTIA_SYM_TOL = 1e-9
_INERTIA_PSD_TOL = 1e-9


#: links checked so far: (joint, mass, axis, origin, com, inertia bytes) -> (mass, read-only arrays)
_CHECKED: dict = {}
_CHECKED_MAX = 4096


_ARRAY_KEYS = ("axis", "origin", "com", "inertia")
_ARRAY_SHAPES = ((3,), (3,), (3,), (3, 3))
_FLOAT = np.dtype(float)


def _float_array(who: str, key: str, shape: tuple, value) -> np.ndarray:
    """``value`` as a fresh float array of ``shape``, or the one-line error naming the link and key."""
    try:
        out = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{who}: {key} must be a real array of shape {shape}") from exc
    if out.shape != shape:
        raise ValueError(f"{who}: {key} must have shape {shape}, got {out.shape}")
    return out


def _checked_values_general(who: str, mass, arrays: dict) -> tuple[float, dict]:
    """The checks of a link's mass and float arrays (axis, origin, com, inertia, of their shapes):
    ``(mass, arrays)`` as stored (the axis scaled to unit length, the inertia's symmetric part), or
    the one-line error. The general twin of :func:`_checked_values`, kept beside it and compared
    with it on good and bad links in the tests."""
    for key, value in arrays.items():
        if not np.isfinite(value).all():
            raise ValueError(f"{who}: {key} contains non-finite values")
    axis_norm = np.linalg.norm(arrays["axis"])
    if abs(axis_norm - 1.0) > _AXIS_UNIT_TOL:
        raise ValueError(f"{who}: axis must be a unit vector, |axis| = {axis_norm!r}")
    mass = _checked_mass(who, mass)
    J = arrays["inertia"]
    scale = max(1.0, float(np.abs(J).max()))
    if not (J == J.T).all():
        if np.max(np.abs(J - J.T)) > _INERTIA_SYM_TOL * scale:
            raise ValueError(f"{who}: inertia tensor is not symmetric")
        J = 0.5 * (J + J.T)  # (an exactly symmetric J is its own symmetric part, bit for bit)
    diagonal = np.diag(J)
    if np.count_nonzero(J) == np.count_nonzero(diagonal):
        min_eig = float(diagonal.min())  # a diagonal J's eigenvalues are its diagonal
    else:
        min_eig = float(np.min(np.linalg.eigvalsh(J)))
    _check_psd(who, min_eig, scale)
    return mass, _stored(arrays, axis_norm, J)


def _checked_values(who: str, mass, arrays: dict) -> tuple[float, dict]:
    """:func:`_checked_values_general`, the same verdicts, messages and stored values, read off the
    entries as Python floats where that is exact (a car builds some forty links per model, a
    dozen of them new per sample of a study): the finiteness of every entry; |axis| = 1 for an axis
    with two zero entries and one of +-1 (its norm is 1.0 exactly); for a diagonal inertia (then
    exactly symmetric, its eigenvalues its diagonal) its largest magnitude and smallest diagonal
    entry. Any other axis or inertia takes the general route for it."""
    values = {key: value.tolist() for key, value in arrays.items()}
    for key, value in values.items():
        flat = value if key != "inertia" else value[0] + value[1] + value[2]
        if not all(map(math.isfinite, flat)):
            raise ValueError(f"{who}: {key} contains non-finite values")
    axis = values["axis"]
    if axis.count(0.0) == 2 and (1.0 in axis or -1.0 in axis):
        axis_norm = 1.0
    else:
        axis_norm = np.linalg.norm(arrays["axis"])
        if abs(axis_norm - 1.0) > _AXIS_UNIT_TOL:
            raise ValueError(f"{who}: axis must be a unit vector, |axis| = {axis_norm!r}")
    mass = _checked_mass(who, mass)
    (a, b, c), (d, e, f), (g, h, i) = values["inertia"]
    if b != 0.0 or c != 0.0 or d != 0.0 or f != 0.0 or g != 0.0 or h != 0.0:
        return _checked_values_general(who, mass, arrays)
    scale = max(1.0, abs(a), abs(e), abs(i))
    _check_psd(who, min(a, e, i), scale)
    return mass, _stored(arrays, axis_norm, arrays["inertia"])


def _checked_mass(who: str, mass) -> float:
    try:
        mass = float(mass)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{who}: mass must be a real number") from exc
    if not math.isfinite(mass) or mass < 0.0:
        raise ValueError(f"{who}: mass must be finite and >= 0, got {mass!r}")
    return mass


def _check_psd(who: str, min_eig: float, scale: float) -> None:
    if min_eig < -_INERTIA_PSD_TOL * scale:
        raise ValueError(
            f"{who}: inertia tensor is not positive semi-definite "
            f"(smallest eigenvalue {min_eig!r})"
        )


def _stored(arrays: dict, axis_norm, J: np.ndarray) -> dict:
    """The arrays a checked link stores: the axis of exactly unit length (so Rodrigues stays
    orthogonal to round-off), the symmetric inertia ``J``."""
    if axis_norm != 1.0:
        arrays["axis"] = arrays["axis"] / axis_norm
    arrays["inertia"] = J
    return arrays


@dataclass(frozen=True, eq=False)
class Link:
    """One body of a serial chain and the joint that connects it to its parent.

    Parameters
    ----------
    name : str
        Label used in error messages and look-ups.
    joint : {"revolute", "prismatic"}
        Type of the one-dof joint between the parent and this link.
    axis : array_like, shape (3,)
        Unit joint axis in the parent frame [-].
    origin : array_like, shape (3,)
        Origin ``O_i`` of this link's frame in the parent frame at zero joint
        value [m].
    mass : float
        Mass [kg], ``>= 0``.
    com : array_like, shape (3,)
        Mass centre ``C_i`` in this link's frame [m].
    inertia : array_like, shape (3, 3)
        Symmetric positive semi-definite inertia tensor about ``C_i`` in this
        link's frame [kg m^2].

    Notes
    -----
    Arrays are stored as read-only float arrays.  Equality is identity
    (``eq=False``) because element-wise array comparison has no single truth
    value.
    """

    name: str
    joint: str
    axis: np.ndarray
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self):
        who = f"link {self.name!r}"
        if self.joint not in JOINT_TYPES:
            raise ValueError(
                f"{who}: unknown joint type {self.joint!r}; expected one of {JOINT_TYPES}"
            )
        # the look-up key from the given arrays' bytes where they are float arrays of the right
        # shape already (the bytes of the float copy the checks store are the same, in C order):
        # a link checked before costs no copies
        given = [getattr(self, key) for key in _ARRAY_KEYS]
        arrays = {}
        for key, shape, value in zip(_ARRAY_KEYS, _ARRAY_SHAPES, given):
            if not (type(value) is np.ndarray and value.dtype == _FLOAT and value.shape == shape):
                arrays[key] = _float_array(who, key, shape, value)
        try:
            known = (self.joint, float(self.mass),
                     *((arrays[k] if k in arrays else v).tobytes() for k, v in zip(_ARRAY_KEYS, given)))
        except (TypeError, ValueError):
            known = None
        if known in _CHECKED:
            mass, checked = _CHECKED[known]
            object.__setattr__(self, "mass", mass)
            for name, value in checked.items():
                object.__setattr__(self, name, value)
            return
        # fresh arrays of their own for the checks to store, in the keys' order
        arrays = {k: arrays[k] if k in arrays else np.array(v, dtype=float) for k, v in zip(_ARRAY_KEYS, given)}
        mass, arrays = _checked_values(who, self.mass, arrays)
        object.__setattr__(self, "mass", mass)
        for name, value in arrays.items():
            value.setflags(write=False)  # fresh arrays of their own: read-only, no second copy
            object.__setattr__(self, name, value)
        if known is not None:
            if len(_CHECKED) >= _CHECKED_MAX:
                _CHECKED.clear()
            _CHECKED[known] = (mass, arrays)

    @property
    def is_revolute(self) -> bool:
        return self.joint == "revolute"


@dataclass(frozen=True, eq=False)
class Chain:
    """A serial chain of :class:`Link` objects attached to the fixed world frame.

    Parameters
    ----------
    links : tuple of Link
        Links ``1..n`` from the base outwards.

    Attributes
    ----------
    n : int
        Number of degrees of freedom (= number of links).
    axes, origins, coms : ndarray, shape (n, 3)
        Stacked link parameters (parent-frame axes, origins, frame-i mass centres).
    masses : ndarray, shape (n,)
    inertias : ndarray, shape (n, 3, 3)
    revolute : ndarray of bool, shape (n,)
    """

    links: tuple

    def __post_init__(self):
        links = tuple(self.links)
        if len(links) == 0:
            raise ValueError("a chain needs at least one link")
        for k, link in enumerate(links):
            if not isinstance(link, Link):
                raise ValueError(f"links[{k}] is {type(link).__name__}, expected Link")
        names = [link.name for link in links]
        if len(set(names)) != len(names):
            raise ValueError(f"link names must be unique, got {names}")
        object.__setattr__(self, "links", links)
        stacked = {
            "axes": np.array([l.axis for l in links]),
            "origins": np.array([l.origin for l in links]),
            "coms": np.array([l.com for l in links]),
            "masses": np.array([l.mass for l in links]),
            "inertias": np.array([l.inertia for l in links]),
            "revolute": np.array([l.is_revolute for l in links], dtype=bool),
        }
        for key, value in stacked.items():
            value.setflags(write=False)
            object.__setattr__(self, key, value)

    @property
    def n(self) -> int:
        return len(self.links)

    def link_index(self, name: str) -> int:
        """0-based index of the link called ``name``."""
        for k, link in enumerate(self.links):
            if link.name == name:
                return k
        raise KeyError(name)

    def create_data(self) -> "ChainData":
        """Allocate a fresh workspace for this chain."""
        return ChainData(self.n)


class ChainData:
    """Workspace filled by :func:`forward_kinematics` and the dynamics routines.

    All quantities are in world components; link index ``k`` (0-based) is
    link ``i = k + 1`` of the book.  The dtype follows the last state passed
    to :func:`forward_kinematics` (complex for complex-step differentiation).

    Attributes
    ----------
    theta, theta_dot : ndarray (n,) or None
        State used for the last kinematics update (None = not computed).
    R : ndarray (n, 3, 3)
        Orientation of link frame ``i`` in the world [-].
    o : ndarray (n, 3)
        Link frame origins ``O_i`` [m].
    c : ndarray (n, 3)
        Mass centres ``C_i`` [m].
    e : ndarray (n, 3)
        Joint axes ``e_i`` in world components [-].
    inertia_world : ndarray (n, 3, 3)
        Inertia tensors about ``C_i`` in world components [kg m^2].
    t : ndarray (n, 6)
        Twists ``[omega_i; cdot_i]`` [rad/s, m/s] (valid if ``theta_dot`` is set).
    t_dot : ndarray (n, 6)
        Twist rates [rad/s^2, m/s^2], filled by the dynamics routines.
    """

    def __init__(self, n: int, dtype=float):
        self.n = int(n)
        self._allocate(np.dtype(dtype))

    def _allocate(self, dtype):
        n = self.n
        self.dtype = dtype
        self.theta = None
        self.theta_dot = None
        self.R = np.zeros((n, 3, 3), dtype=dtype)
        self.o = np.zeros((n, 3), dtype=dtype)
        self.c = np.zeros((n, 3), dtype=dtype)
        self.e = np.zeros((n, 3), dtype=dtype)
        self.inertia_world = np.zeros((n, 3, 3), dtype=dtype)
        self.t = np.zeros((n, 6), dtype=dtype)
        self.t_dot = np.zeros((n, 6), dtype=dtype)

    def ensure_dtype(self, dtype):
        """Reallocate the arrays if ``dtype`` differs (e.g. real -> complex)."""
        dtype = np.dtype(dtype)
        if dtype != self.dtype:
            self._allocate(dtype)

    @property
    def omega(self):
        """Angular velocities ``omega_i`` (view into ``t``) [rad/s]."""
        return self.t[:, :3]

    @property
    def c_dot(self):
        """Mass-centre velocities ``cdot_i`` (view into ``t``) [m/s]."""
        return self.t[:, 3:]

    def require_positions(self):
        if self.theta is None:
            raise ValueError("call forward_kinematics(chain, data, theta) first")

    def require_velocities(self):
        if self.theta is None or self.theta_dot is None:
            raise ValueError("call forward_kinematics(chain, data, theta, theta_dot) first")
