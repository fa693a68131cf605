"""Hertz theory of elliptic point contact, for wheel/rail contact.

Conventions (see ``docs/references.md``, Hertz)
-----------------------------------------------
* ``x`` is the rolling direction, ``y`` the lateral direction in the contact plane.
* The undeformed gap is ``h(x, y) = A x^2 + B y^2``; ``A`` and ``B`` are *half* the sums of the
  principal curvatures of wheel and rail in ``x`` and ``y`` (a concave radius counts negative):
  ``A = 1/2 (1/R_wx + 1/R_rx)``, ``B = 1/2 (1/R_wy + 1/R_ry)``.  Hertz theory needs ``A, B > 0``.
* ``cos(theta) = |B - A| / (A + B)``, ``0 < theta <= pi/2``.
* ``c = (3 N / (4 E* (A + B)))^(1/3)`` and, with ``m_e >= 1 >= n_e``, the semi-axes are
  ``m_e c`` (along the direction of the *smaller* curvature) and ``n_e c``.  For equal materials
  ``E* = E / (2 (1 - nu^2))`` and ``c = (3 N (1 - nu^2) / (2 E (A + B)))^(1/3)``.
  When ``A < B`` the long axis lies along the rolling direction: ``a_e = m_e c``, ``b_e = n_e c``;
  when ``A > B`` they are swapped (``a_e = n_e c``, ``b_e = m_e c``, ``swapped = True``), and the
  a > b rows of Kalker's table apply.

Hertz coefficients m_e, n_e (exact, no table)
---------------------------------------------
With ``g = b/a = n_e/m_e <= 1`` the axis ratio, eccentricity ``e = sqrt(1 - g^2)`` and the
complete elliptic integrals ``K = K(m), E = E(m)`` of *parameter* ``m = e^2`` (scipy's
convention: ``scipy.special.ellipk(m)``, ``ellipe(m)``), Hertz's solution gives
(Johnson, *Contact Mechanics*, 1985, sec. 3.4, eqs. 3.71-3.72 in that notation; Kalker 1990,
App. E; CONTACT ``src/m_hertz.f90``, routines ``hzcalc3d`` and ``eli``):

    A/B (smaller over larger curvature) = (K - E) / (E / g^2 - K)
    m_e = (2 E / (pi g^2))^(1/3),   n_e = g m_e
    approach  delta = (A + B) (n_e c)^2 K / E      (rigid approach of distant points)
    max pressure p0 = 3 N / (2 pi a_e b_e)

``A/B`` is a 0/0 expression as ``g -> 1``; it is evaluated through the identities
``K - E = (m/3) R_D(0, 1-m, 1)`` and ``E - (1-m) K = (m (1-m)/3) R_D(0, 1, 1-m)``
(DLMF 19.25.1), i.e. ``A/B = R_D(0, g^2, 1) / R_D(0, 1, g^2)`` with Carlson's ``R_D``
(``scipy.special.elliprd``): the same complete elliptic integrals, without the cancellation
(checked against the ``ellipk``/``ellipe`` form in ``tests/test_hertz.py``).  ``R_D`` is used
for the ratio throughout; ``m_e`` and ``delta`` use ``ellipe``/``ellipk`` directly
(``ellipkm1`` for ``g^2 < 0.5``, where ``1 - m`` would lose digits).
The equation for ``g`` is solved by Brent's method to machine precision (CONTACT uses a
bisection to 1e-9, ``bisec``).

Combined materials
------------------
``ElasticMaterials(E_w, nu_w, E_r, nu_r)`` (wheel w, rail r), with ``G_i = E_i / (2 (1 + nu_i))``:

* ``E_star = ((1 - nu_w^2)/E_w + (1 - nu_r^2)/E_r)^-1``   (Johnson 1985, eq. 4.22 / 3.xx)
* ``G``: ``2/G = 1/G_w + 1/G_r``                           (Kalker 1990; CONTACT
  ``src/m_hierarch_data.f90``, ``combin_mater``: ``ga = 2/(1/gg1 + 1/gg2)``)
* ``nu = G/2 (nu_w/G_w + nu_r/G_r)``                      (same routine:
  ``nu = ga (poiss1/gg1 + poiss2/gg2)/2``)

With these definitions ``E_star == G / (1 - nu)`` holds exactly (CONTACT's ``e_star``), also
for dissimilar materials.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railcore.identity_cache import IdentityCache

# scipy.optimize and scipy.special are imported where they are used: this module is imported by
# every case load (railcore.parameters), also by `railhunt cases` and `--help`, which never
# compute a contact ellipse, and the two cost about 1 s of start-up

__all__ = [
    "ElasticMaterials",
    "HertzContact",
    "hertz_coefficients",
    "hertz_contact",
    "hertz_axis_ratio",
    "principal_curvature_sums",
]


def _check_finite(name: str, value: float, *, positive: bool = False, nonneg: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    if positive and not v > 0.0:
        raise ValueError(f"{name} must be > 0, got {v!r}")
    if nonneg and not v >= 0.0:
        raise ValueError(f"{name} must be >= 0, got {v!r}")
    return v


# ---------------------------------------------------------------------------------------------
# Materials
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ElasticMaterials:
    """Elastic constants of wheel (``_w``) and rail (``_r``); moduli in Pa.

    Derived quantities (formulas and sources in the module docstring):
    ``E_star`` (plane-strain combined modulus used by Hertz), ``G`` (combined shear modulus,
    ``2/G = 1/G_w + 1/G_r``) and ``nu`` (combined Poisson ratio of Kalker/CONTACT,
    ``nu = G/2 (nu_w/G_w + nu_r/G_r)``); ``G`` and ``nu`` are the inputs of Kalker's
    coefficients.
    """

    E_w: float
    nu_w: float
    E_r: float
    nu_r: float

    def __post_init__(self) -> None:
        for name in ("E_w", "E_r"):
            _check_finite(name, getattr(self, name), positive=True)
        for name in ("nu_w", "nu_r"):
            v = _check_finite(name, getattr(self, name))
            if not 0.0 <= v <= 0.5:
                raise ValueError(f"{name} must lie in [0, 0.5], got {v!r}")

    @classmethod
    def equal(cls, E: float, nu: float) -> "ElasticMaterials":
        """Wheel and rail of the same material."""
        return cls(E, nu, E, nu)

    @property
    def G_w(self) -> float:
        return self.E_w / (2.0 * (1.0 + self.nu_w))

    @property
    def G_r(self) -> float:
        return self.E_r / (2.0 * (1.0 + self.nu_r))

    @property
    def E_star(self) -> float:
        """``((1 - nu_w^2)/E_w + (1 - nu_r^2)/E_r)^-1`` [Pa]."""
        return 1.0 / ((1.0 - self.nu_w**2) / self.E_w + (1.0 - self.nu_r**2) / self.E_r)

    @property
    def G(self) -> float:
        """Combined shear modulus, ``2/G = 1/G_w + 1/G_r`` [Pa]."""
        return 2.0 / (1.0 / self.G_w + 1.0 / self.G_r)

    @property
    def nu(self) -> float:
        """Combined Poisson ratio, ``nu = G/2 (nu_w/G_w + nu_r/G_r)`` [-]."""
        return 0.5 * self.G * (self.nu_w / self.G_w + self.nu_r / self.G_r)


# ---------------------------------------------------------------------------------------------
# Curvatures
# ---------------------------------------------------------------------------------------------


def principal_curvature_sums(
    r: float,
    delta: float,
    R_wy: float,
    R_ry: float,
    R_rx: float = math.inf,
) -> tuple[float, float]:
    """Half sums of principal curvatures ``(A, B)`` at a railway wheel/rail contact [1/m].

    ``r``     rolling radius of the wheel at the contact point (> 0) [m]
    ``delta`` contact angle [rad]; the wheel's curvature in the rolling direction, seen in the
              contact plane, is ``cos(delta)/r`` (docs/references.md, Hertz; it matters at the flange)
    ``R_wy``  transverse radius of the wheel profile [m]: ``inf`` for a cone, negative for a
              concave (hollow) profile
    ``R_ry``  rail crown radius [m] (e.g. 0.3 for the UIC60 crown); ``inf`` for a flat rail
    ``R_rx``  longitudinal radius of the rail, ``inf`` (straight track) by default

    Returns ``A = 1/2 (cos(delta)/r + 1/R_rx)``, ``B = 1/2 (1/R_wy + 1/R_ry)``.  No sign check is
    made here; :func:`hertz_contact` rejects non-positive ``A`` or ``B``.
    """
    r = _check_finite("r", r, positive=True)
    delta = _check_finite("delta", delta)
    if not -math.pi / 2 < delta < math.pi / 2:
        raise ValueError(f"delta must lie in (-pi/2, pi/2) rad, got {delta!r}")
    for name, R in (("R_wy", R_wy), ("R_ry", R_ry), ("R_rx", R_rx)):
        if math.isnan(float(R)) or float(R) == 0.0:
            raise ValueError(f"{name} must be a non-zero radius or +-inf, got {R!r}")
    A = 0.5 * (math.cos(delta) / r + 1.0 / float(R_rx))
    B = 0.5 * (1.0 / float(R_wy) + 1.0 / float(R_ry))
    return A, B


# ---------------------------------------------------------------------------------------------
# Hertz coefficients
# ---------------------------------------------------------------------------------------------


def _curvature_ratio(g: float) -> float:
    """Smaller over larger relative curvature for axis ratio ``g = b/a`` in (0, 1]."""
    from scipy.special import elliprd

    p = g * g  # complementary parameter 1 - m
    return float(elliprd(0.0, p, 1.0) / elliprd(0.0, 1.0, p))


def hertz_axis_ratio(curvature_ratio: float) -> float:
    """Axis ratio ``g = minor/major`` of the contact ellipse for a curvature ratio
    ``min(A,B)/max(A,B)`` in (0, 1]."""
    y = _check_finite("curvature_ratio", curvature_ratio, positive=True)
    if y > 1.0:
        raise ValueError(f"curvature_ratio must lie in (0, 1], got {y!r}")
    if y == 1.0:
        return 1.0
    # the root depends on y alone (not on the load): a study's samples meet the same few contacts
    return _AXIS_RATIOS.get((), y, lambda: _axis_ratio_root(y))


#: :func:`_axis_ratio_root` by the curvature ratio (a bounded LRU, :class:`railcore.identity_cache.IdentityCache`)
_AXIS_RATIOS = IdentityCache(256, "railcore.contact.hertz axis ratios")


def _axis_ratio_root(y: float) -> float:
    """The root g of _curvature_ratio(g) = y for a curvature ratio y in (0, 1), solved afresh."""
    f = lambda g: _curvature_ratio(g) - y  # noqa: E731
    lo = 1e-3
    while f(lo) > 0.0:  # ratio ~ g^2 ln(4/g): shrink until bracketed
        lo *= 1e-3
        if lo < 1e-150:
            raise ValueError(f"curvature_ratio {y!r} is too small for a Hertz solution")
    from scipy.optimize import brentq

    return brentq(f, lo, 1.0, xtol=1e-300, rtol=4.0 * np.finfo(float).eps, maxiter=500)


def _m_n_from_g(g: float) -> tuple[float, float, float, float]:
    """(m_e, n_e, K, E) for axis ratio g."""
    from scipy.special import ellipe, ellipk, ellipkm1

    p = g * g
    m = 1.0 - p
    E = float(ellipe(m))
    K = float(ellipkm1(p)) if p < 0.5 else float(ellipk(m))
    m_e = (2.0 * E / (math.pi * p)) ** (1.0 / 3.0)
    return m_e, g * m_e, K, E


def hertz_coefficients(theta: float) -> tuple[float, float]:
    """Hertz's ``(m_e, n_e)`` for ``theta`` in radians, ``0 < theta <= pi/2``,
    ``cos(theta) = |B - A| / (A + B)``.

    Exact (complete elliptic integrals, no table): ``m_e >= 1 >= n_e``; ``theta = pi/2``
    (``A = B``) gives ``(1, 1)``.  See the module docstring for the formulas.
    """
    theta = _check_finite("theta", theta)
    if not 0.0 < theta <= math.pi / 2:
        raise ValueError(f"theta must lie in (0, pi/2] rad, got {theta!r}")
    c = math.cos(theta)
    y = (1.0 - c) / (1.0 + c)  # min(A,B)/max(A,B)
    g = hertz_axis_ratio(min(1.0, y))
    m_e, n_e, _, _ = _m_n_from_g(g)
    return m_e, n_e


# ---------------------------------------------------------------------------------------------
# Contact
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HertzContact:
    """Hertz solution for one contact.

    ``a_e`` semi-axis along the rolling direction, ``b_e`` lateral semi-axis [m];
    ``A``, ``B`` half curvature sums along / across rolling [1/m]; ``theta`` [rad];
    ``m_e >= 1 >= n_e`` Hertz coefficients; ``normal_load`` [N]; ``approach`` rigid approach
    (penetration) of the two bodies [m]; ``p0`` maximum pressure [Pa]; ``E_star`` [Pa];
    ``swapped`` is True when ``A > B`` so that ``a_e = n_e c`` (short axis along rolling) and
    ``b_e = m_e c`` instead of the default ``a_e = m_e c``, ``b_e = n_e c``.
    """

    a_e: float
    b_e: float
    A: float
    B: float
    theta: float
    m_e: float
    n_e: float
    normal_load: float
    approach: float
    p0: float
    E_star: float
    swapped: bool

    @property
    def c(self) -> float:
        """``(3 N / (4 E* (A + B)))^(1/3)`` [m]."""
        return (3.0 * self.normal_load / (4.0 * self.E_star * (self.A + self.B))) ** (1.0 / 3.0)

    @property
    def a_over_b(self) -> float:
        return self.a_e / self.b_e

    @property
    def area(self) -> float:
        return math.pi * self.a_e * self.b_e


def hertz_contact(normal_load: float, A: float, B: float, materials: ElasticMaterials) -> HertzContact:
    """Hertz contact ellipse for normal load ``N`` [N] > 0 and half curvature sums ``A``
    (rolling direction) and ``B`` (lateral), both > 0 [1/m]."""
    N = _check_finite("normal_load", normal_load, positive=True)
    A = _check_finite("A", A)
    B = _check_finite("B", B)
    if not (A > 0.0 and B > 0.0):
        raise ValueError(
            f"Hertz theory needs positive curvature sums A and B (A={A!r}, B={B!r} 1/m); "
            "a conformal or concave contact is outside its range"
        )
    if not isinstance(materials, ElasticMaterials):
        raise ValueError(f"materials must be an ElasticMaterials, got {type(materials).__name__}")
    E_star = materials.E_star
    apb = A + B
    cos_theta = abs(B - A) / apb
    theta = math.acos(min(1.0, cos_theta))
    y = min(A, B) / max(A, B)
    g = hertz_axis_ratio(y)
    m_e, n_e, K, E = _m_n_from_g(g)
    c = (3.0 * N / (4.0 * E_star * apb)) ** (1.0 / 3.0)
    swapped = A > B
    if swapped:
        a_e, b_e = n_e * c, m_e * c
    else:
        a_e, b_e = m_e * c, n_e * c
    approach = apb * (n_e * c) ** 2 * K / E
    p0 = 3.0 * N / (2.0 * math.pi * a_e * b_e)
    return HertzContact(
        a_e=a_e,
        b_e=b_e,
        A=A,
        B=B,
        theta=theta,
        m_e=m_e,
        n_e=n_e,
        normal_load=N,
        approach=approach,
        p0=p0,
        E_star=E_star,
        swapped=swapped,
    )
