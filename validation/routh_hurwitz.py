r"""Closed-form critical speed of the textbook suspended wheelset (Routh-Hurwitz).

An independent reference for :func:`railcore.critical_speed.find_critical_speeds`: no
eigenvalues, no iteration. The model (see ``docs/references.md``, "The textbook suspended
wheelset") is

    m   y''   + (2 f11 / V) y'         + (k_y + W gamma / a) y - 2 f11 psi = 0
    I_z psi'' + (2 f33 a^2 / V) psi'   + k_psi psi + (2 f33 a gamma / r0) y = 0

with ``k_y = 2 k_y^p`` and ``k_psi = 2 k_x^p d^2`` (axleboxes at ``+-d``). It rests on the
thesis's first set of assumptions (constant roll centre, link lengths and contact parameters)
and uses the contact-angle part ``W gamma / a`` of the gravitational stiffness only; the exact
cone-on-knife-edge geometry differs at O(r0 gamma / a) (docs/references.md, "Cones on knife edges").

Derivation
----------
Abbreviations (all positive for the physical ranges):

    k11 = k_y + W gamma / a        lateral stiffness (N/m)
    alpha = 2 f11,  beta = 2 f33 a^2,  u = 1 / V
    A3 = m beta + I_z alpha        A1 = alpha k_psi + beta k11
    Delta = m k_psi - I_z k11      l^2 = a r0 / gamma   (Klingel: L = 2 pi l)

``det(M s^2 + C s + K) = (m s^2 + alpha u s + k11)(I_z s^2 + beta u s + k_psi)
+ 4 f11 f33 a gamma / r0`` gives the quartic ``a4 s^4 + a3 s^3 + a2 s^2 + a1 s + a0`` with

    a4 = m I_z
    a3 = A3 u
    a2 = m k_psi + I_z k11 + alpha beta u^2
    a1 = A1 u
    a0 = k11 k_psi + alpha beta / l^2          (alpha beta / l^2 = 4 f11 f33 a gamma / r0)

so ``a3`` and ``a1`` are linear and ``a2`` quadratic in ``1/V``. The sympy check (reproduced in
``tests/test_routh_hurwitz.py``)::

    import sympy as sp
    s, u, m, I, f11, f33, a, r0, g, W, ky, kp = sp.symbols(
        "s u m I_z f11 f33 a r0 gamma W k_y k_psi", positive=True)
    M = sp.diag(m, I); C = sp.diag(2*f11*u, 2*f33*a**2*u)
    K = sp.Matrix([[ky + W*g/a, -2*f11], [2*f33*a*g/r0, kp]])
    a4, a3, a2, a1, a0 = sp.Poly(sp.expand((M*s**2 + C*s + K).det()), s).all_coeffs()
    H3 = sp.expand(a3*a2*a1 - a1**2*a4 - a3**2*a0)
    # H3 - u^2 (alpha beta A1 A3 u^2 - alpha beta (A3^2/l^2 - Delta^2)) simplifies to 0

Routh-Hurwitz for a quartic with ``a4 > 0``: all roots in the open left half-plane iff all
``a_i > 0`` and ``H3 = a3 a2 a1 - a1^2 a4 - a3^2 a0 > 0`` (``H2 = a3 a2 - a4 a1 > 0`` then
follows, since ``H3 = a1 H2 - a3^2 a0``). Here the ``a_i`` are positive for every ``V > 0``
whenever ``A1 > 0``, and the identity above (the ``m^2``, ``I_z^2`` and cross terms collapse into
a perfect square) gives

    H3 = alpha beta u^2 [ A1 A3 u^2 - (A3^2 / l^2 - Delta^2) ].

Multiplied by ``V^4`` the boundary ``H3 = 0`` is linear in ``V^2``:
``A1 A3 - (A3^2 / l^2 - Delta^2) V^2 = 0``. Its roots are ``V = +-V_c`` and the double root
``u^2 = 0`` (``V -> infinity``, where ``a3 = a1 = 0`` and the test degenerates), with

    V_c^2 = A1 A3 / (A3^2 / l^2 - Delta^2).

The physical root is ``+V_c``: ``-V_c`` is the same wheelset running backwards, for which the
equations as written (damping ``prop. 1/V``) would have negative creep damping, and the root at
infinity is not a speed. ``H3 > 0`` for ``V < V_c`` (the ``u^4`` term dominates at low speed), so
``V_c`` is the critical speed and the only crossing. On the boundary the quartic has the roots
``+-i omega`` with ``a3 omega^2 = a1``, i.e.

    omega_c^2 = A1 / A3                 (independent of V)
    L_c = 2 pi V_c / omega_c = 2 pi l / sqrt(1 - (l Delta / A3)^2)   (>= Klingel's L)

Special cases, from the same formulae:

* ``|Delta| >= A3 / l``: ``H3 > 0`` for every ``V``, the wheelset is stable at all speeds
  (``regime = "always_stable"``, ``speed = inf``). This happens for a stiff yaw suspension on
  a heavy wheelset (large ``m k_psi``), inside the usual parameter ranges.
* Unsuspended, ``k_y = k_psi = 0``: ``A1 = beta W gamma / a`` and ``Delta = -I_z W gamma / a``.
  With gravitational stiffness (``W > 0``) there is a (low) critical speed
  ``V_c^2 = beta (W gamma / a) A3 / (A3^2 / l^2 - (I_z W gamma / a)^2)``, a few m/s for usual
  data: the unsuspended wheelset is stable only at walking pace. With ``W = 0`` as well,
  ``a1 = 0`` and ``H3 = -a3^2 a0 < 0``: the Routh column has two sign changes, so two roots lie
  in the right half-plane at EVERY speed ``V > 0`` (``regime = "always_unstable"``,
  ``speed = 0``). With ``s = V sigma`` and ``eps = V^2`` the quartic reads
  ``eps^2 m I_z sigma^4 + eps A3 sigma^3 + alpha beta sigma^2 + alpha beta / l^2 = 0``, so
  ``sigma = i / l + eps A3 / (2 alpha beta l^2) + O(eps^2)``: the roots are Klingel's kinematic
  oscillation ``+-i V / l`` growing at ``Re s = A3 V^3 / (2 alpha beta l^2)``, and the
  wavelength ``2 pi V / Im s`` tends to ``2 pi l`` with an O(V^4) error (the O(eps) term is
  real). With ``W > 0`` the limit is ``2 pi l / sqrt(1 - (l W gamma / (2 a alpha))^2)``,
  a relative change of order 1e-7 for usual data.

Units: SI throughout (kg, kg m^2, N, m, rad, N/m, N m/rad, m/s, Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railcore.linear_system import LaurentSpeedFamily

__all__ = [
    "RouthHurwitzResult",
    "textbook_critical_speed",
    "textbook_matrices",
    "textbook_quartic",
]


@dataclass(frozen=True)
class RouthHurwitzResult:
    """Closed-form stability boundary of the textbook wheelset.

    Attributes
    ----------
    speed : float
        Critical speed ``V_c`` (m/s); ``inf`` if stable at every speed, ``0`` if unstable at
        every speed.
    frequency_hz : float
        Hunting frequency at ``V_c``, ``sqrt(a1/a3) / (2 pi)`` (Hz); NaN unless
        ``regime == "critical"``.
    wavelength_m : float
        ``V_c / frequency_hz`` (m); NaN unless ``regime == "critical"``.
    regime : str
        ``"critical"``, ``"always_stable"`` or ``"always_unstable"``.
    """

    speed: float
    frequency_hz: float
    wavelength_m: float
    regime: str = "critical"


def _check(m, I_z, f11, f33, a, r0, gamma, W, k_y, k_psi):
    values = dict(m=m, I_z=I_z, f11=f11, f33=f33, a=a, r0=r0, gamma=gamma, W=W, k_y=k_y, k_psi=k_psi)
    out = {}
    for name, x in values.items():
        x = float(x)
        if not math.isfinite(x):
            raise ValueError(f"{name} must be finite, got {x!r}")
        if name in ("W", "k_y", "k_psi"):
            if x < 0:
                raise ValueError(f"{name} must be non-negative, got {x!r}")
        elif x <= 0:
            raise ValueError(f"{name} must be positive, got {x!r}")
        out[name] = x
    return out


def textbook_matrices(m, I_z, f11, f33, a, r0, gamma, W, k_y, k_psi) -> LaurentSpeedFamily:
    """The textbook wheelset as a :class:`LaurentSpeedFamily` with coordinates ``("y", "psi")``.

    Parameters
    ----------
    m : float
        Wheelset mass (kg).
    I_z : float
        Yaw moment of inertia (kg m^2).
    f11, f33 : float
        Lateral and longitudinal creep coefficients (N), thesis notation.
    a : float
        Half the distance between the contact points (m).
    r0 : float
        Nominal rolling radius (m).
    gamma : float
        Effective conicity (rad).
    W : float
        Axle load (N), for the gravitational stiffness ``W gamma / a``.
    k_y : float
        Total lateral suspension stiffness ``2 k_y^p`` (N/m).
    k_psi : float
        Total yaw suspension stiffness ``2 k_x^p d^2`` (N m/rad).

    Returns
    -------
    LaurentSpeedFamily
        ``M = diag(m, I_z)``, ``C = C_inv / V`` with ``C_inv = diag(2 f11, 2 f33 a^2)``,
        constant ``K = [[k_y + W gamma/a, -2 f11], [2 f33 a gamma / r0, k_psi]]``.
    """
    p = _check(m, I_z, f11, f33, a, r0, gamma, W, k_y, k_psi)
    zero = np.zeros((2, 2))
    K0 = np.array(
        [
            [p["k_y"] + p["W"] * p["gamma"] / p["a"], -2.0 * p["f11"]],
            [2.0 * p["f33"] * p["a"] * p["gamma"] / p["r0"], p["k_psi"]],
        ]
    )
    return LaurentSpeedFamily(
        M=np.diag([p["m"], p["I_z"]]),
        C0=zero,
        C_inv=np.diag([2.0 * p["f11"], 2.0 * p["f33"] * p["a"] ** 2]),
        C_lin=zero,
        K0=K0,
        K_inv=zero,
        K_lin=zero,
        coordinates=("y", "psi"),
    )


def textbook_quartic(V, m, I_z, f11, f33, a, r0, gamma, W, k_y, k_psi) -> tuple[float, ...]:
    """Coefficients ``(a4, a3, a2, a1, a0)`` of the characteristic quartic at speed ``V`` (m/s).

    ``det(M s^2 + C(V) s + K) = a4 s^4 + a3 s^3 + a2 s^2 + a1 s + a0`` (see the module
    docstring for the closed forms).
    """
    p = _check(m, I_z, f11, f33, a, r0, gamma, W, k_y, k_psi)
    V = float(V)
    if not (math.isfinite(V) and V > 0):
        raise ValueError(f"V must be positive and finite, got {V!r}")
    u = 1.0 / V
    k11 = p["k_y"] + p["W"] * p["gamma"] / p["a"]
    alpha, beta = 2.0 * p["f11"], 2.0 * p["f33"] * p["a"] ** 2
    a4 = p["m"] * p["I_z"]
    a3 = (p["m"] * beta + p["I_z"] * alpha) * u
    a2 = p["m"] * p["k_psi"] + p["I_z"] * k11 + alpha * beta * u * u
    a1 = (alpha * p["k_psi"] + beta * k11) * u
    a0 = k11 * p["k_psi"] + 4.0 * p["f11"] * p["f33"] * p["a"] * p["gamma"] / p["r0"]
    return a4, a3, a2, a1, a0


def textbook_critical_speed(m, I_z, f11, f33, a, r0, gamma, W, k_y, k_psi) -> RouthHurwitzResult:
    """Closed-form critical speed and hunting frequency of the textbook wheelset.

    Parameters are those of :func:`textbook_matrices` (SI units).

    Returns
    -------
    RouthHurwitzResult
        ``speed = V_c = sqrt(A1 A3 / (A3^2 / l^2 - Delta^2))`` (m/s),
        ``frequency_hz = sqrt(A1 / A3) / (2 pi)``, ``wavelength_m = V_c / frequency_hz``, with
        ``A1, A3, Delta, l`` as in the module docstring; ``regime`` says whether a finite
        critical speed exists.
    """
    p = _check(m, I_z, f11, f33, a, r0, gamma, W, k_y, k_psi)
    k11 = p["k_y"] + p["W"] * p["gamma"] / p["a"]
    alpha, beta = 2.0 * p["f11"], 2.0 * p["f33"] * p["a"] ** 2
    A3 = p["m"] * beta + p["I_z"] * alpha
    A1 = alpha * p["k_psi"] + beta * k11
    delta = p["m"] * p["k_psi"] - p["I_z"] * k11
    ell = math.sqrt(p["a"] * p["r0"] / p["gamma"])

    if A1 == 0.0:
        # No stiffness at all (k_y = k_psi = W = 0): a1 = 0, H3 = -a3^2 a0 < 0 at every speed.
        return RouthHurwitzResult(0.0, math.nan, math.nan, "always_unstable")
    # Factored difference of squares: A3^2/l^2 and Delta^2 can be close, the factors are not.
    denominator = (A3 / ell - abs(delta)) * (A3 / ell + abs(delta))
    if denominator <= 0.0:
        return RouthHurwitzResult(math.inf, math.nan, math.nan, "always_stable")
    speed = math.sqrt(A1 * A3 / denominator)
    omega = math.sqrt(A1 / A3)
    frequency = omega / (2.0 * math.pi)
    return RouthHurwitzResult(speed, frequency, speed / frequency, "critical")
