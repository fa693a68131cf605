"""Equivalent conicity from a rolling-radius-difference (Delta r) table, EN 15302 style.

Method (EN 15302, "integration of the nonlinear differential equation")
-----------------------------------------------------------------------
A free wheelset rolling without slip at a distance ``x`` along the track obeys the nonlinear
kinematic equation (Klingel's equation with the measured Delta r function)

    y''(x) + Delta r(y) / (2 e r0) = 0,        Delta r = r_1 - r_2,

with ``y`` the lateral displacement of the wheelset, ``e`` *half* the lateral distance between
the contact points, ``r0`` the rolling radius of the centred wheelset and ``Delta r(y)`` the
rolling-radius difference, signed so that it has the sign of ``y`` away from the equilibrium
(the wheel towards which the wheelset moves rolls on the larger radius: restoring).

With ``S(y) = integral_{y_c}^{y} Delta r(eta) d eta`` (``y_c`` the equilibrium, Delta r = 0)
the first integral is

    psi(y)^2 = (y')^2 = (C - S(y)) / (e r0),

so the motion oscillates between turning points ``y_a < y_c < y_b`` with ``S(y_a) = S(y_b) = C``.
The amplitude is half the peak-to-peak motion, ``A = (y_b - y_a) / 2`` (the oscillation need not
be centred on ``y = 0`` when the Delta r function is asymmetric, e.g. unequal wheel diameters),
and the wavelength is

    lambda = 2 integral_{y_a}^{y_b} dy / psi(y) = 2 sqrt(e r0) integral_{y_a}^{y_b} dy / sqrt(C - S(y)).

The equivalent conicity is the cone angle whose Klingel wavelength
``lambda = 2 pi sqrt(e r0 / gamma_e)`` equals it:

    gamma_e = (2 pi / lambda)^2 e r0.

``gamma_e`` does not depend on ``e`` or ``r0`` (``lambda`` scales with ``sqrt(e r0)``); they only
set the wavelength.  For ``Delta r = 2 gamma y`` the method returns ``gamma_e = gamma`` exactly.

Numerics here (an independent implementation, not a transcription): the table is read as a
piecewise-linear Delta r, so ``S`` is piecewise quadratic and is integrated exactly; turning points
are solved in closed form on their segment (stable quadratic root); the amplitude is matched by
Brent's method on the left turning point; the wavelength integral is evaluated with the
substitution ``y = y_m - h cos(theta)`` (``y_m``, ``h`` the centre and half-width of
``[y_a, y_b]``), which removes the inverse-square-root singularities at the turning points, and
adaptive quadrature (``scipy.integrate.quad``) with the table nodes as break points.
EN 15302's informative Annex integrates with Riemann sums on a 0.1 mm grid instead (as the open
B_ECC code does); both converge to the same integral.

Tables and amplitudes
---------------------
* Nothing is extrapolated: an amplitude that needs a turning point outside the table is returned
  with ``status = "beyond_table"`` and NaN conicity/wavelength.
* A Delta r that is exactly zero over an interval (a flat "dead band" around the centre, as in
  EN 15302's case E4) admits no oscillation of amplitude smaller than half that interval: the
  limit ``gamma_e -> 0``, ``lambda -> inf`` is returned, with ``status = "ok"``.
* Delta r must change sign exactly once, from negative to positive (zeros allowed between); a
  table with several sign changes (several equilibria) or the opposite sign convention is rejected.

A cheaper cross-check, :func:`equivalent_conicity_harmonic`, uses harmonic linearisation
(describing function) of Delta r about the equilibrium.

Sources: EN 15302:2008+A1:2010, "Railway applications - Method for determining the equivalent
conicity" (method of Annex B; reference cases Annex E, tolerances Annex F) - the standard itself was
not available here; its procedure was read from the open code criogenox/B_ECC (MIT,
https://github.com/criogenox/B_ECC-Equivalent-Conicity-Calculation: README and
``src/main/java/eqcon/mvnver/{PreCalc,PreAcon,Calc}.java``).  Klingel's formula:
``docs/references.md``, Klingel.
"""

from __future__ import annotations

import csv
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import IntegrationWarning, quad
from scipy.optimize import brentq

__all__ = [
    "ConicityResult",
    "DeltaRTable",
    "equivalent_conicity",
    "equivalent_conicity_harmonic",
    "klingel_wavelength",
    "read_delta_r_csv",
]

STATUS_OK = "ok"
STATUS_BEYOND_TABLE = "beyond_table"


@dataclass(frozen=True)
class ConicityResult:
    """Equivalent conicity at one amplitude.

    ``amplitude`` [m] as requested (half the peak-to-peak lateral motion); ``conicity`` gamma_e [-];
    ``wavelength`` [m] of the kinematic oscillation; ``status`` ``"ok"`` or ``"beyond_table"``
    (then ``conicity``, ``wavelength``, ``y_left``, ``y_right`` are NaN); ``y_left``, ``y_right``
    [m] the turning points of the oscillation (for the harmonic method: centre -/+ amplitude).
    """

    amplitude: float
    conicity: float
    wavelength: float
    status: str
    y_left: float = math.nan
    y_right: float = math.nan


def klingel_wavelength(gamma: float, r0: float, e: float) -> float:
    """Klingel wavelength ``2 pi sqrt(r0 e / gamma)`` [m] (inf for gamma = 0)."""
    if gamma == 0.0:
        return math.inf
    return 2.0 * math.pi * math.sqrt(r0 * e / gamma)


def _positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number > 0 [m], got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be finite and > 0 [m], got {v!r}")
    return v


def _amplitudes(amplitudes) -> list[float]:
    arr = np.atleast_1d(np.asarray(amplitudes, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError("amplitudes must be a positive number or a non-empty 1-D sequence [m]")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ValueError(f"amplitudes must be finite and > 0 [m], got {arr.tolist()!r}")
    return [float(a) for a in arr]


class DeltaRTable:
    """A validated Delta r table read as a piecewise-linear function (metres).

    Raises ``ValueError`` for: not 1-D / different lengths / fewer than 3 points, NaN or inf,
    ``y`` not strictly increasing, ``y`` not spanning 0 (``y[0] < 0 < y[-1]``), Delta r without a
    single sign change from negative to positive.
    """

    def __init__(self, y, delta_r):
        y = np.asarray(y, dtype=float)
        d = np.asarray(delta_r, dtype=float)
        if y.ndim != 1 or d.ndim != 1:
            raise ValueError("y and delta_r must be 1-D arrays")
        if y.size != d.size:
            raise ValueError(f"y and delta_r must have the same length, got {y.size} and {d.size}")
        if y.size < 3:
            raise ValueError(f"the Delta r table needs at least 3 points, got {y.size}")
        bad = ~np.isfinite(y) | ~np.isfinite(d)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(f"the Delta r table has a NaN or infinite value at index {i} "
                             f"(y = {y[i]!r}, delta_r = {d[i]!r})")
        dy = np.diff(y)
        if np.any(dy <= 0.0):
            i = int(np.argmax(dy <= 0.0))
            raise ValueError(f"y must be strictly increasing; entry {i} (y = {y[i] * 1e3:g} mm) >= entry {i + 1} "
                             f"(y = {y[i + 1] * 1e3:g} mm)")
        if not (y[0] < 0.0 < y[-1]):
            raise ValueError(f"the table must span y = 0 (first y < 0 < last y), got {y[0] * 1e3:g} .. {y[-1] * 1e3:g} mm")
        s = np.sign(d)
        nz = np.flatnonzero(s)
        if nz.size == 0:
            raise ValueError("Delta r is zero everywhere: no restoring rolling-radius difference")
        changes = np.flatnonzero(np.diff(s[nz]) != 0)
        if changes.size == 0:
            raise ValueError("Delta r does not change sign within the table: the equilibrium "
                             "(Delta r = 0) is not in the table")
        if changes.size > 1:
            raise ValueError(f"Delta r changes sign {changes.size} times (several equilibria); "
                             "this method needs a single change from negative to positive")
        i_neg, i_pos = int(nz[changes[0]]), int(nz[changes[0] + 1])
        if s[i_neg] > 0:
            raise ValueError("Delta r decreases through zero (positive for y below the equilibrium): "
                             "use the sign convention in which Delta r has the sign of y "
                             "(restoring), e.g. pass -delta_r")
        self.y = y
        self.dr = d
        self.slope = np.diff(d) / dy
        if i_pos == i_neg + 1:
            yc = y[i_neg] - d[i_neg] / self.slope[i_neg]
            self.plateau = (float(yc), float(yc))
        else:
            self.plateau = (float(y[i_neg + 1]), float(y[i_pos - 1]))
        # S at the nodes, relative to the equilibrium (S = 0 on the plateau)
        seg = 0.5 * dy * (d[:-1] + d[1:])
        cum = np.concatenate(([0.0], np.cumsum(seg)))
        p1 = self.plateau[0]
        k = self._segment(p1)
        cum_p1 = cum[k] + self._trap(y[k], p1, k)
        self.S_nodes = cum - cum_p1
        # exact-sign node values: left side decreasing to 0, right side increasing from 0
        self.S_nodes[: i_neg + 1] = np.maximum(self.S_nodes[: i_neg + 1], 0.0)
        self.S_nodes[i_pos:] = np.maximum(self.S_nodes[i_pos:], 0.0)
        self.i_neg, self.i_pos = i_neg, i_pos

    # -- piecewise-linear Delta r and its exact integral -------------------------------------------
    def _segment(self, yy: float) -> int:
        k = int(np.searchsorted(self.y, yy, side="right")) - 1
        return min(max(k, 0), self.y.size - 2)

    def delta_r(self, yy: float) -> float:
        k = self._segment(yy)
        return float(self.dr[k] + self.slope[k] * (yy - self.y[k]))

    def _trap(self, y1: float, y2: float, k: int) -> float:
        """integral of Delta r over [y1, y2] inside segment k (exact for the linear piece)."""
        d1 = self.dr[k] + self.slope[k] * (y1 - self.y[k])
        d2 = self.dr[k] + self.slope[k] * (y2 - self.y[k])
        return float(0.5 * (y2 - y1) * (d1 + d2))

    def integral(self, y1: float, y2: float) -> float:
        """integral of Delta r from y1 to y2, summed piece by piece (no cancellation of
        cumulative sums when both limits lie on one side of the equilibrium)."""
        if y2 < y1:
            return -self.integral(y2, y1)
        k1, k2 = self._segment(y1), self._segment(y2)
        if k1 == k2:
            return self._trap(y1, y2, k1)
        total = self._trap(y1, self.y[k1 + 1], k1)
        dy = np.diff(self.y[k1 + 1: k2 + 1])
        total += float(np.sum(0.5 * dy * (self.dr[k1 + 1: k2] + self.dr[k1 + 2: k2 + 1])))
        total += self._trap(self.y[k2], y2, k2)
        return total

    def integral_from(self, a: float, delta: float) -> float:
        """integral of Delta r from a to a + delta; exact and cancellation-free when both ends lie
        in one segment (delta(Delta r(a) + slope delta / 2))."""
        b = a + delta
        k = self._segment(a)
        if self._segment(b) == k:
            return float(delta * (self.dr[k] + self.slope[k] * (a - self.y[k]) + 0.5 * self.slope[k] * delta))
        return self.integral(a, b)

    def S(self, yy: float) -> float:
        """S(y) = integral of Delta r from the equilibrium plateau to y (>= 0)."""
        p1, p2 = self.plateau
        if yy <= p1:
            return -self.integral(yy, p1) if yy < p1 else 0.0
        if yy >= p2:
            return self.integral(p2, yy)
        return 0.0

    @property
    def S_left_max(self) -> float:
        return float(self.S_nodes[0])

    @property
    def S_right_max(self) -> float:
        return float(self.S_nodes[-1])

    def turning_point(self, C: float, side: str) -> float:
        """The y on ``side`` ("left"/"right") of the equilibrium with S(y) = C (0 <= C <= S at the
        table end on that side), solved exactly on its segment."""
        y, S = self.y, self.S_nodes
        if C <= 0.0:
            return self.plateau[0] if side == "left" else self.plateau[1]
        if side == "right":
            lo = self.i_pos - 1  # segment that contains the plateau's right end or the crossing
            idx = np.searchsorted(S[self.i_pos:], C, side="left") + self.i_pos  # first node with S >= C
            k = max(int(idx) - 1, lo)
            k = min(k, y.size - 2)
            y0 = max(y[k], self.plateau[1])
            q = C - self.S(y0)
            d = self.delta_r(y0)
            m = self.slope[k]
            sq = math.sqrt(max(d * d + 2.0 * m * q, 0.0))
            t = 2.0 * q / (d + sq) if (d + sq) > 0.0 else 0.0
            return float(min(y0 + t, y[k + 1]))
        # left: S decreasing; segments 0 .. i_neg
        Sl = S[: self.i_neg + 1][::-1]  # increasing going leftwards
        idx = np.searchsorted(Sl, C, side="left")  # first (from the centre) node with S >= C
        node = self.i_neg - int(idx)  # node index with S(node) >= C
        k = max(min(node, self.i_neg), 0)
        y1 = min(y[k + 1], self.plateau[0])
        q = C - self.S(y1)  # >= 0: move left from y1 by t >= 0
        d = self.delta_r(y1)  # <= 0
        m = self.slope[k]
        # S(y1 - t) = S(y1) - d t + 0.5 m t^2 = C  ->  0.5 m t^2 - d t - q = 0
        sq = math.sqrt(max(d * d + 2.0 * m * q, 0.0))
        t = 2.0 * q / (sq - d) if (sq - d) > 0.0 else 0.0
        return float(max(y1 - t, y[k]))


def _half_wavelength_integral(tab: DeltaRTable, ya: float, yb: float) -> float:
    """integral_{ya}^{yb} dy / sqrt(C - S(y)) with C = S(ya) = S(yb), by y = ym - h cos(theta)."""
    ym, h = 0.5 * (ya + yb), 0.5 * (yb - ya)
    p1, p2 = tab.plateau
    C = tab.S(ya)

    def gap(theta: float) -> tuple[float, float]:
        # C - S(y) as the integral of Delta r from the nearer turning point, with the offset from
        # it computed without cancellation: y - ya = 2 h sin^2(theta/2), yb - y = 2 h cos^2(theta/2)
        if theta <= 0.5 * math.pi:
            dl = 2.0 * h * math.sin(0.5 * theta) ** 2
            return -tab.integral_from(ya, dl), ya
        dr_ = 2.0 * h * math.cos(0.5 * theta) ** 2
        return -tab.integral_from(yb, -dr_), yb

    def f(theta: float) -> float:
        g, side_y = gap(theta)
        if g < -1e-9 * C:
            raise RuntimeError(f"internal error: C - S(y) = {g!r} < 0 inside the oscillation")
        if g <= 0.0:
            # only at a turning point to rounding: the limit of the integrand there
            dr = abs(tab.delta_r(side_y))
            return math.sqrt(2.0 * h / dr) if dr > 0.0 else 0.0
        return h * math.sin(theta) / math.sqrt(g)

    inner = [yy for yy in list(tab.y) + [p1, p2] if ya < yy < yb]
    pts = sorted({float(math.acos(min(1.0, max(-1.0, (ym - yy) / h)))) for yy in inner})
    pts = [p for p in pts if 1e-6 < p < math.pi - 1e-6]  # a break point at an end only hurts
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IntegrationWarning)
        val, err = quad(f, 0.0, math.pi, points=pts or None, limit=max(200, 4 * len(pts) + 50),
                        epsabs=0.0, epsrel=1e-11)
    if not (math.isfinite(val) and val > 0.0 and err <= 1e-8 * val):
        raise RuntimeError(f"wavelength quadrature did not converge (value {val!r}, error estimate "
                           f"{err!r}) for turning points {ya!r}, {yb!r}")
    return val


def equivalent_conicity(y, delta_r, r0: float, e: float, amplitudes) -> tuple[ConicityResult, ...]:
    """Equivalent conicity gamma_e by integration of the nonlinear kinematic equation (EN 15302).

    Parameters
    ----------
    y, delta_r : array_like
        The Delta r table [m]: lateral displacement (strictly increasing, spanning 0) and rolling
        radius difference, signed so that Delta r has the sign of y (restoring).
    r0 : float
        Rolling radius of the centred wheelset [m] (> 0).
    e : float
        Half the lateral distance between the contact points [m] (> 0).
    amplitudes : float or sequence
        Amplitudes A = (y_right - y_left)/2 [m] (> 0).

    Returns
    -------
    tuple of :class:`ConicityResult`, one per amplitude, in the order given.
    """
    r0 = _positive("r0", r0)
    e = _positive("e", e)
    amps = _amplitudes(amplitudes)
    tab = DeltaRTable(y, delta_r)
    p1, p2 = tab.plateau
    a_min = 0.5 * (p2 - p1)
    C_max = min(tab.S_left_max, tab.S_right_max)
    ya_min = tab.turning_point(C_max, "left")   # left turning point at the largest level
    yb_max = tab.turning_point(C_max, "right")
    a_max = 0.5 * (yb_max - ya_min)
    scale = tab.y[-1] - tab.y[0]

    def amp_of(ya: float) -> tuple[float, float]:
        yb = tab.turning_point(tab.S(ya), "right")
        return 0.5 * (yb - ya), yb

    out = []
    for A in amps:
        if A > a_max * (1.0 + 1e-12):
            out.append(ConicityResult(A, math.nan, math.nan, STATUS_BEYOND_TABLE))
            continue
        if A <= a_min + 1e-12 * scale:
            out.append(ConicityResult(A, 0.0, math.inf, STATUS_OK, p1, p2))
            continue
        if A >= a_max:
            ya, yb = ya_min, yb_max
        else:
            ya = brentq(lambda t: amp_of(t)[0] - A, ya_min, p1, xtol=1e-15 * scale, rtol=1e-15,
                        maxiter=200)
            yb = amp_of(ya)[1]
        if not tab.S(ya) > 0.0:  # at the dead-band edge to rounding
            out.append(ConicityResult(A, 0.0, math.inf, STATUS_OK, p1, p2))
            continue
        half = math.sqrt(e * r0) * _half_wavelength_integral(tab, ya, yb)
        lam = 2.0 * half
        gamma = (2.0 * math.pi / lam) ** 2 * e * r0
        out.append(ConicityResult(A, gamma, lam, STATUS_OK, ya, yb))
    return tuple(out)


def equivalent_conicity_harmonic(y, delta_r, r0: float, e: float, amplitudes,
                                 centre: float | None = None) -> tuple[ConicityResult, ...]:
    """Cross-check by harmonic linearisation (describing function) of Delta r:

        gamma_hl(A) = 1/(2 pi A) integral_0^{2 pi} Delta r(y_c + A sin t) sin t dt,

    the first Fourier coefficient of Delta r along ``y = y_c + A sin t``, halved (Delta r ~ 2 gamma y).
    ``centre`` y_c defaults to the equilibrium (middle of the Delta r = 0 plateau).  The wavelength
    reported is Klingel's ``2 pi sqrt(r0 e / gamma_hl)``.  Exact (= gamma) for linear Delta r; for
    a nonlinear Delta r it differs from the EN 15302 integration (it imposes a sinusoidal motion
    centred at y_c).  Amplitudes with ``y_c +- A`` outside the table are ``"beyond_table"``.
    """
    r0 = _positive("r0", r0)
    e = _positive("e", e)
    amps = _amplitudes(amplitudes)
    tab = DeltaRTable(y, delta_r)
    yc = 0.5 * (tab.plateau[0] + tab.plateau[1]) if centre is None else float(centre)
    if not math.isfinite(yc):
        raise ValueError(f"centre must be finite, got {centre!r}")
    out = []
    for A in amps:
        lo, hi = yc - A, yc + A
        if lo < tab.y[0] * (1.0 + 1e-12) - 1e-15 or hi > tab.y[-1] * (1.0 + 1e-12) + 1e-15:
            out.append(ConicityResult(A, math.nan, math.nan, STATUS_BEYOND_TABLE))
            continue
        # t in [-pi/2, pi/2] covers y once; by the symmetry of sin the full period gives twice it.
        # Delta r is linear between nodes, so the integral is evaluated in closed form piece by piece:
        # integral (d_k + m_k (y_c - y_k) + m_k A sin t) sin t dt
        #   = -(d_k + m_k (y_c - y_k)) cos t + m_k A (t/2 - sin(2t)/4).
        ts = [-0.5 * math.pi] + [math.asin((yy - yc) / A) for yy in tab.y if lo < yy < hi] + [0.5 * math.pi]
        val = 0.0
        for t0, t1 in zip(ts[:-1], ts[1:]):
            k = tab._segment(yc + A * math.sin(0.5 * (t0 + t1)))
            c0 = tab.dr[k] + tab.slope[k] * (yc - tab.y[k])
            m = tab.slope[k]
            val += (-c0 * (math.cos(t1) - math.cos(t0))
                    + m * A * (0.5 * (t1 - t0) - 0.25 * (math.sin(2 * t1) - math.sin(2 * t0))))
        gamma = 2.0 * val / (2.0 * math.pi * A)
        lam = klingel_wavelength(gamma, r0, e) if gamma > 0.0 else math.inf
        out.append(ConicityResult(A, gamma, lam, STATUS_OK, lo, hi))
    return tuple(out)


def read_delta_r_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a Delta r table from a CSV file with the header ``y_mm,delta_r_mm``.

    Blank lines and lines starting with ``#`` are skipped; the first other line must be the
    header.  Returns ``(y, delta_r)`` in **metres**.  A bad line raises ``ValueError`` naming the
    file and the line number.  (The table itself is validated by :func:`equivalent_conicity`.)
    """
    p = Path(path)
    ys: list[float] = []
    ds: list[float] = []
    header_seen = False
    with p.open(newline="", encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, start=1):
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            fields = [f.strip() for f in next(csv.reader([text]))]
            if not header_seen:
                if [f.lower() for f in fields] != ["y_mm", "delta_r_mm"]:
                    raise ValueError(f"{p}: line {lineno}: expected the header 'y_mm,delta_r_mm', "
                                     f"got {text!r}")
                header_seen = True
                continue
            if len(fields) != 2:
                raise ValueError(f"{p}: line {lineno}: expected 2 comma-separated values "
                                 f"(y_mm, delta_r_mm), got {len(fields)}: {text!r}")
            try:
                yv, dv = float(fields[0]), float(fields[1])
            except ValueError:
                raise ValueError(f"{p}: line {lineno}: not a number: {text!r}") from None
            if not (math.isfinite(yv) and math.isfinite(dv)):
                raise ValueError(f"{p}: line {lineno}: NaN or infinite value: {text!r}")
            ys.append(yv * 1e-3)
            ds.append(dv * 1e-3)
    if not header_seen:
        raise ValueError(f"{p}: no header 'y_mm,delta_r_mm' found (empty file?)")
    if not ys:
        raise ValueError(f"{p}: header but no data lines")
    return np.array(ys), np.array(ds)
