"""Kalker's creepage coefficients C11, C22, C23 (and C33 where available) of the linear theory
of rolling contact for elliptic contact areas.

WARNING: index clash.  This module uses **Kalker's** notation:
C11 longitudinal, C22 lateral, C23 lateral/spin, C33 spin.  The thesis (Garg & Dukkipati style)
writes f11 lateral, f12 lateral/spin, f22 spin, f33 longitudinal.  The mapping is done in
:mod:`railcore.creep.coefficients` only:

    f33 = G a b C11,  f11 = G a b C22,  f12 = G (ab)^1.5 C23,  f22 = G (ab)^2 C33.

``a`` is the semi-axis along the rolling direction and ``b`` the lateral one; Kalker's table has
separate rows for ``a <= b`` (``g = a/b``) and ``a > b`` (``g = b/a``).

Reproduction of CONTACT (E. Vollebregt, Apache-2.0; ``src/m_hertz.f90``, subroutine ``linrol``;
read, not copied)
--------------------------------------------------------------------------------------------
1. ``g = min(a/b, b/a)``; case 1 if ``a/b <= 1`` else case 2.
2. If ``g < 0.101``: Kalker's asymptotes for ``g -> 0`` (note: these, not the table, are used
   at ``g = 0.1`` itself, so the ``g = 0.1`` table row is only reached as the limit
   ``g -> 0.101+``; CONTACT's coefficients jump at ``g = 0.101``):

   * case 1 (a < b):  C11 = pi^2 / (4 (1-nu)),  C22 = pi^2 / 4,
     C23 = pi sqrt(g) / (3 (1-nu)) (1 + nu (ln(16/g) - 5))
   * case 2 (a > b):  with ``L = ln(16/g^2)``:
     C11 = 2 pi / ((L - 2 nu) g) (1 + (3 - ln 4) / (L - 2 nu)),
     C22 = 2 pi / g (1 + (1-nu)(3 - ln 4) / ((1-nu) L + 2 nu)) / ((1-nu) L + 2 nu),
     C23 = 2 pi / (3 g^1.5 ((1-nu) L - 2 + 4 nu))

3. Otherwise ``irow = int(10 g - 0.005)`` (Fortran truncation), ``fac = 10 g - irow``, and
   for each tabulated ``nu_k in (0, 0.25, 0.5)`` the coefficient is interpolated *linearly in
   C* between the rows ``g = irow/10`` and ``(irow+1)/10``.
4. Then ``1/C`` is interpolated *quadratically in nu* through ``nu = 0, 0.25, 0.5`` (Lagrange):

       1/C(nu) = 8 (nu-0.25)(nu-0.5)/C(0) - 16 nu (nu-0.5)/C(0.25) + 8 nu (nu-0.25)/C(0.5)

Difference from CONTACT: its DATA statement writes the table with default-REAL (single
precision) literals, so CONTACT's tabulated values carry a relative rounding of up to ~6e-8;
here the decimal values of ``railcore/data/kalker_C11_C22_C23.csv`` are used as written.
(The stand-alone ``src/usetab_table.f90`` of the same repository has a typo, C23 = 1.15 instead
of 1.25 at g = 0.8, a <= b, nu = 0.25; ``m_hertz.f90`` and our CSV have 1.25.)

C33 (spin)
----------
CONTACT's ``linrol`` has no C33.  Kalker's Table E.3 values for nu = 0 and 0.5 were not found in
a citable public source, so C33 is supported **only at nu = 0.25**, from the values recorded in
``docs/references.md``, Kalker (taken there from the MIT-licensed ``SimRail`` code):
a/b = 0.1 ... 1.0: 8.28 4.27 2.96 2.32 1.93 1.68 1.50 1.37 1.27 1.19;
b/a = 0.9 ... 0.1: 1.11 1.04 0.97 0.89 0.82 0.75 0.67 0.60 0.53.
It is interpolated linearly in g between the rows (same row/weight rule as above) for
``0.1 <= g <= 1``; there is no asymptote for ``g < 0.1``.  :func:`kalker_C33` raises
``ValueError`` outside that range; :func:`kalker_coefficients` then sets ``C33 = None``.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

__all__ = [
    "KalkerCoefficients",
    "kalker_coefficients",
    "kalker_C33",
    "kalker_table",
    "NU_TABLE",
    "C33_NU",
]

NU_TABLE = (0.0, 0.25, 0.5)
C33_NU = 0.25
G_SWITCH = 0.101  # CONTACT: asymptotes for g < 0.101

# C33 at nu = 0.25 (docs/references.md, Kalker; from MIT SimRail): index 0..9 <-> a/b = 0.1..1.0 (case 1),
# then b/a = 0.9..0.1 (case 2).
_C33_NU025_CASE1 = (8.28, 4.27, 2.96, 2.32, 1.93, 1.68, 1.50, 1.37, 1.27, 1.19)  # g = 0.1..1.0
_C33_NU025_CASE2 = (0.53, 0.60, 0.67, 0.75, 0.82, 0.89, 0.97, 1.04, 1.11, 1.19)  # g = 0.1..1.0


@dataclass(frozen=True)
class KalkerCoefficients:
    """Kalker's coefficients (Kalker's indices: C11 longitudinal, C22 lateral, C23 lateral/spin,
    C33 spin; ``C33`` is None where not available, see :func:`kalker_C33`)."""

    C11: float
    C22: float
    C23: float
    C33: float | None


@lru_cache(maxsize=1)
def kalker_table() -> dict[str, np.ndarray]:
    """The CSV table as arrays: ``{"g": (10,), "a_le_b": (10, 3, 3), "a_gt_b": (10, 3, 3)}``,
    indexed ``[row, coef (C11, C22, C23), nu (0, 0.25, 0.5)]``, rows in increasing g."""
    text = resources.files("railcore.data").joinpath("kalker_C11_C22_C23.csv").read_text()
    rows = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.DictReader(io.StringIO("\n".join(rows)))
    data: dict[str, list] = {"a_le_b": [], "a_gt_b": []}
    gs: dict[str, list] = {"a_le_b": [], "a_gt_b": []}
    for rec in reader:
        case = rec["case"].strip()
        gs[case].append(float(rec["g"]))
        data[case].append(
            [[float(rec[f"{c}_nu{nu}"]) for nu in ("0", "0.25", "0.5")] for c in ("C11", "C22", "C23")]
        )
    out: dict[str, np.ndarray] = {}
    for case in ("a_le_b", "a_gt_b"):
        g = np.array(gs[case])
        order = np.argsort(g)
        out[case] = np.array(data[case])[order]
        out["g"] = g[order]
    if not np.allclose(out["g"], np.arange(1, 11) / 10.0):
        raise RuntimeError("kalker_C11_C22_C23.csv: expected rows g = 0.1, 0.2, ..., 1.0")
    return out


def _check_inputs(a_e: float, b_e: float, nu: float) -> tuple[float, float, float]:
    vals = []
    for name, v in (("a_e", a_e), ("b_e", b_e)):
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a real number > 0 [m], got {v!r}") from None
        if not (math.isfinite(x) and x > 0.0):
            raise ValueError(f"{name} must be finite and > 0 [m] (allowed range (0, inf)), got {x!r}")
        vals.append(x)
    try:
        n = float(nu)
    except (TypeError, ValueError):
        raise ValueError(f"nu must be a real number in [0, 0.5], got {nu!r}") from None
    if not (math.isfinite(n) and 0.0 <= n <= 0.5):
        raise ValueError(f"nu (combined Poisson ratio) must lie in the allowed range [0, 0.5], got {n!r}")
    return vals[0], vals[1], n


def _row_and_weight(g: float) -> tuple[int, float]:
    """CONTACT's ``irow = int(10 g - 0.005)`` (1-based row g = irow/10) and ``fac``."""
    irow = int(10.0 * g - 0.005)  # truncation toward zero, as Fortran's real -> integer
    fac = 10.0 * g - float(irow)
    return irow, fac


def _nu_interp_inverse(c0: float, c1: float, c2: float, nu: float) -> float:
    """CONTACT: quadratic Lagrange interpolation of 1/C through nu = 0, 0.25, 0.5."""
    inv = (
        (nu - 0.25) * (nu - 0.50) * 8.0 / c0
        - (nu - 0.50) * nu * 16.0 / c1
        + nu * (nu - 0.25) * 8.0 / c2
    )
    return 1.0 / inv


def kalker_coefficients(a_e: float, b_e: float, nu: float) -> KalkerCoefficients:
    """Kalker's C11, C22, C23 (and C33 at nu = 0.25) for semi-axes ``a_e`` (rolling direction)
    and ``b_e`` (lateral) and combined Poisson ratio ``nu`` in [0, 0.5].

    Reproduces CONTACT's ``linrol`` (see the module docstring).  Raises ``ValueError`` for
    non-positive, non-finite semi-axes or ``nu`` outside [0, 0.5].
    """
    a, b, nu = _check_inputs(a_e, b_e, nu)
    aob = a / b
    if aob <= 1.0:
        g, case1 = aob, True
    else:
        g, case1 = 1.0 / aob, False
    pi = math.pi
    if g < G_SWITCH:
        if case1:
            c11 = pi**2 / 4.0 / (1.0 - nu)
            c22 = pi**2 / 4.0
            c23 = pi * math.sqrt(g) / 3.0 / (1.0 - nu) * (1.0 + nu * (math.log(16.0 / g) - 5.0))
        else:
            al = math.log(16.0 / g**2)
            ln4 = math.log(4.0)
            c11 = 2.0 * pi / (al - 2.0 * nu) / g * (1.0 + (3.0 - ln4) / (al - 2.0 * nu))
            d = (1.0 - nu) * al + 2.0 * nu
            c22 = 2.0 * pi / g * (1.0 + (1.0 - nu) * (3.0 - ln4) / d) / d
            c23 = 2.0 * pi / 3.0 / g**1.5 / ((1.0 - nu) * al - 2.0 + 4.0 * nu)
    else:
        tab = kalker_table()["a_le_b" if case1 else "a_gt_b"]
        irow, fac = _row_and_weight(g)
        lo = tab[irow - 1]  # row g = irow/10 (0-based index irow-1)
        hi = tab[min(irow, 9)]  # row g = (irow+1)/10; irow = 9 only with fac ~ 1
        c = fac * hi + (1.0 - fac) * lo  # (coef, nu)
        c11, c22, c23 = (_nu_interp_inverse(c[k, 0], c[k, 1], c[k, 2], nu) for k in range(3))
    try:
        c33: float | None = kalker_C33(a, b, nu)
    except ValueError:
        c33 = None
    return KalkerCoefficients(C11=float(c11), C22=float(c22), C23=float(c23), C33=c33)


def kalker_C33(a_e: float, b_e: float, nu: float) -> float:
    """Kalker's spin coefficient C33, available only for ``nu == 0.25`` and
    ``0.1 <= min(a/b, b/a) <= 1`` (see the module docstring for the source).

    Raises ``ValueError`` naming the argument, its value and the supported range otherwise.
    """
    a, b, nu = _check_inputs(a_e, b_e, nu)
    if abs(nu - C33_NU) > 1e-12:
        raise ValueError(
            f"C33 (spin) is only available for nu = {C33_NU} (got the combined wheel-rail nu = {nu:.6g}): "
            "Kalker's Table E.3 "
            "values for nu = 0 and 0.5 are not in the cited sources (see railcore.creep.kalker)"
        )
    aob = a / b
    case1 = aob <= 1.0
    g = aob if case1 else 1.0 / aob
    if g < 0.1 - 1e-12:
        raise ValueError(
            f"C33 (spin) is tabulated only for min(a/b, b/a) in [0.1, 1]; got a_e/b_e={aob!r} "
            f"(g={g!r}); no asymptote is implemented"
        )
    g = max(g, 0.1)
    tab = _C33_NU025_CASE1 if case1 else _C33_NU025_CASE2
    irow, fac = _row_and_weight(g)
    if irow < 1:  # g in [0.1, 0.1005): first row
        irow, fac = 1, 10.0 * g - 1.0
    lo = tab[irow - 1]
    hi = tab[min(irow, 9)]
    return float(fac * hi + (1.0 - fac) * lo)
