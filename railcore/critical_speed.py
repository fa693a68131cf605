"""Linear critical speeds: where an eigenvalue of a speed-dependent system crosses a damping limit.

The stability function of a :class:`~railcore.linear_system.SpeedFamily` is

    g(V) = max over physical eigenvalues lambda of A(V) of (Re lambda + zeta_min |lambda|),

negative exactly when every physical mode has a damping ratio ``-Re lambda / |lambda|`` above
``zeta_min``. With ``zeta_min = 0`` it is the largest real part, and its first sign change is the
"smallest bifurcation point" (SBP) of the linear hunting analysis. :func:`find_critical_speeds`
scans ``g`` on an even speed grid, brackets every sign change and refines each with Brent's
method, evaluating only eigenvalues in the loop and eigenvectors once per crossing.

Non-physical modes are left out of ``g`` and reported in the result:

* rigid-body / ignorable-coordinate modes, ``|lambda| < 1e-9 max|lambda|`` at every scanned speed;
* undamped modes, ``|Re lambda| < 1e-8`` 1/s at every scanned speed (a decoupled conservative
  oscillator, for instance), which would otherwise pin ``g`` at rounding level.

The adaptive scan (``scan="adaptive"``) evaluates far fewer speeds (``docs/vehicle_model.md``,
"Linearization"). At each of its speeds every eigenvalue comes with its speed derivative,

    d(lambda_k)/dV = (Y dA/dV X)_kk,   Y = X^-1                                         (S1)

(X the right eigenvectors; the rows of Y the left ones, normalised so that Y X = 1). On an
interval [V_a, V_b] of width h the modes of the two ends are paired by their first-order
predictions of each other, and each mode's g_k = Re lambda_k + zeta_min |lambda_k| is
interpolated by the cubic Hermite H_k through (g, dg/dV) at both ends, with the error bound

    e_k = (1 + zeta_min) |lambda_b - lambda_a - h (dlambda_a + dlambda_b) / 2|          (S2)

(the trapezoid defect: zero for an eigenvalue quadratic in V, of order h^3 d3lambda otherwise,
larger than the Hermite interpolant's own h^4 error). The interval is resolved when every
physical mode has

    max H_k + e_k < 0,  or  min H_k - e_k > 0,  or  a sign change of g_k at the ends with H_k
    monotone and min |dH_k| > 4 e_k,  or  damping above zeta_min + ADAPTIVE_DAMPED at both ends;  (S3)

otherwise it is bisected (at most ``ADAPTIVE_MAX_FACTOR n_scan`` speeds, none narrower than
``(V_max - V_min) / ADAPTIVE_MIN_DIVISIONS``; what is left unresolved is judged by the signs of g
at its ends, as the grid scan judges every interval, and named in a RuntimeWarning). Each sign
change of g is then refined from the root of the crossing mode's H_k by secant steps on g (one
``eigvals`` each), starting from the slope of H_k and kept inside the bracket (else bisection):

    V_{i+1} = V_i - g(V_i) (V_i - V_{i-1}) / (g(V_i) - g(V_{i-1})),  until |V_{i+1} - V_i| <= tol / 2.   (S4)

Unlike the grid it sees two crossings closer than its speeds are apart (the derivatives show the
mode turning back), down to the width floor; like the grid it does not see a tangential touch.

The adaptive scan solves each group of states that the family does not couple as its own
eigenproblem (``decouple=True``, :meth:`railcore.linear_system.LaurentSpeedFamily.decoupled_blocks`):
every entry between two groups is below ``DECOUPLING_RTOL`` of the state matrix's largest on the
speed range in both directions, so that an eigenvalue moves by at most the product of the two
directions' couplings over its distance to the other group's eigenvalues (second order),

    |delta lambda| <~ |E_12| |E_21| kappa^2 / gap                                          (S5)

(a laterally symmetric car: its lateral and its vertical-longitudinal motions, 34 and 24 of 58
states; ``docs/vehicle_model.md``, "Fast linearization and search"). ``decouple=False`` is the
exact twin: the whole state matrix at every speed.

Speeds are in m/s (km/h only in the ``speed_kmh`` convenience field), eigenvalues in 1/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

# scipy.optimize (about 1 s to import) is imported where a crossing is refined: the CLI imports
# this module at start-up, also for `railhunt cases` and `--help`

from railcore.linear_system import SpeedFamily
from railcore.mode_tracking import assignment, track_modes

__all__ = [
    "ExcludedMode",
    "CriticalSpeed",
    "CriticalSpeedResult",
    "find_critical_speeds",
    "RIGID_BODY_RTOL",
    "UNDAMPED_ATOL",
    "ADAPTIVE_DAMPED",
    "ADAPTIVE_INITIAL",
    "ADAPTIVE_MAX_FACTOR",
    "ADAPTIVE_MIN_DIVISIONS",
]

#: A mode with ``|lambda| < RIGID_BODY_RTOL * max|lambda|`` at every scanned speed is a rigid-body mode.
RIGID_BODY_RTOL = 1e-9
#: A mode with ``|Re lambda| < UNDAMPED_ATOL`` (1/s) at every scanned speed is an undamped mode.
UNDAMPED_ATOL = 1e-8
_MS_TO_KMH = 3.6
# brentq refuses rtol below 4 eps; the absolute xtol (m/s) is what the caller controls.
_BRENTQ_RTOL = 4.0 * np.finfo(float).eps

_REASON_RIGID = f"rigid-body: |lambda| < {RIGID_BODY_RTOL:g} max|lambda| at every scanned speed"
_REASON_UNDAMPED = f"undamped: |Re lambda| < {UNDAMPED_ATOL:g} 1/s at every scanned speed"


@dataclass(frozen=True)
class ExcludedMode:
    """A mode left out of the stability function.

    Attributes
    ----------
    eigenvalue : complex
        Its eigenvalue at ``V_min`` (1/s); for a complex pair, the member with ``Im >= 0``.
    reason : str
        Why it is not physical.
    index : int
        Its column in ``CriticalSpeedResult.scan_eigenvalues``.
    """

    eigenvalue: complex
    reason: str
    index: int


@dataclass(frozen=True)
class CriticalSpeed:
    """One sign change of the stability function.

    Attributes
    ----------
    speed : float
        Crossing speed (m/s).
    speed_kmh : float
        The same in km/h (``3.6 * speed``), for reports.
    frequency_hz : float
        ``|Im lambda| / (2 pi)`` at the crossing (Hz); 0 for a real (divergence) crossing.
    wavelength_m : float
        ``speed / frequency_hz`` (m); ``inf`` for a real crossing.
    eigenvalue : complex
        The crossing eigenvalue (1/s), the member of its pair with ``Im >= 0``.
    mode : tuple of complex
        Displacement part of its right eigenvector, ordered as ``coordinates``, normalised so
        that the component ``coordinate_pair[0]`` is 1 (or, if that coordinate is absent or
        does not move, the largest component).
    amplitude_ratio : float or None
        ``|q[pair[1]] / q[pair[0]]|``, e.g. ``|psi / y|`` in rad/m; None if the pair is not
        among the coordinates.
    phase_deg : float or None
        Phase of ``q[pair[1]]`` relative to ``q[pair[0]]`` (degrees, in (-180, 180]).
    direction : int
        +1 if the system becomes unstable with increasing speed, -1 if it restabilises.
    """

    speed: float
    speed_kmh: float
    frequency_hz: float
    wavelength_m: float
    eigenvalue: complex
    mode: tuple[complex, ...]
    amplitude_ratio: float | None
    phase_deg: float | None
    direction: int


@dataclass(frozen=True, eq=False)
class CriticalSpeedResult:
    """Outcome of :func:`find_critical_speeds`.

    Attributes
    ----------
    status : str
        ``"stable"`` (``g < 0`` at every scanned speed), ``"crossings"`` (stable at ``V_min``
        with at least one sign change) or ``"unstable_at_V_min"`` (``g(V_min) >= 0``; any
        crossings are still listed).
    crossings : tuple of CriticalSpeed
        All sign changes found, in increasing speed.
    V_min, V_max : float
        Scanned range (m/s).
    zeta_min : float
        Damping-ratio limit used in ``g``.
    excluded_modes : tuple of ExcludedMode
        Modes left out of ``g`` (complex pairs listed once).
    scan_speeds : (n_scan,) ndarray
        Scan grid (m/s).
    scan_growth : (n_scan,) ndarray
        ``g`` on the grid (1/s).
    scan_eigenvalues : (n_scan, 2n) complex ndarray
        All eigenvalues on the grid, columns tracked as modes (for plots).
    n_evaluations : int
        Number of eigenvalue problems solved (scan, refinement and final eigenvectors).
    coordinates : tuple of str
        Coordinate names of the family (the order of ``CriticalSpeed.mode``).
    scan_mode_shapes : (n_scan, n, 2n) complex ndarray or None
        Displacement part of the right eigenvector of each ``scan_eigenvalues`` entry (column
        ``k`` of row ``i`` belongs to ``scan_eigenvalues[i, k]``), unit 2-norm, ordered as
        ``coordinates``; for naming and tracking modes in plots.
    """

    status: str
    crossings: tuple[CriticalSpeed, ...]
    V_min: float
    V_max: float
    zeta_min: float
    excluded_modes: tuple[ExcludedMode, ...]
    scan_speeds: np.ndarray
    scan_growth: np.ndarray
    scan_eigenvalues: np.ndarray
    n_evaluations: int
    coordinates: tuple[str, ...] = ()
    scan_mode_shapes: np.ndarray | None = None

    @property
    def critical_speed(self) -> CriticalSpeed | None:
        """The first destabilising crossing (``direction == +1``), or None."""
        for crossing in self.crossings:
            if crossing.direction > 0:
                return crossing
        return None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready plain types: complex as ``[re, im]``, arrays as lists, inf/NaN as None."""
        return {
            "status": self.status,
            "critical_speed": None if self.critical_speed is None else _plain(self.critical_speed.speed),
            "crossings": [
                {
                    "speed": _plain(c.speed),
                    "speed_kmh": _plain(c.speed_kmh),
                    "frequency_hz": _plain(c.frequency_hz),
                    "wavelength_m": _plain(c.wavelength_m),
                    "eigenvalue": _plain(c.eigenvalue),
                    "mode": [_plain(z) for z in c.mode],
                    "amplitude_ratio": _plain(c.amplitude_ratio),
                    "phase_deg": _plain(c.phase_deg),
                    "direction": int(c.direction),
                }
                for c in self.crossings
            ],
            "V_min": _plain(self.V_min),
            "V_max": _plain(self.V_max),
            "zeta_min": _plain(self.zeta_min),
            "coordinates": list(self.coordinates),
            "excluded_modes": [
                {"eigenvalue": _plain(e.eigenvalue), "reason": e.reason, "index": int(e.index)}
                for e in self.excluded_modes
            ],
            "scan_speeds": [_plain(v) for v in self.scan_speeds],
            "scan_growth": [_plain(v) for v in self.scan_growth],
            "scan_eigenvalues": [[_plain(z) for z in row] for row in self.scan_eigenvalues],
            "scan_mode_shapes": None if self.scan_mode_shapes is None else
            [[[_plain(z) for z in row] for row in shapes] for shapes in self.scan_mode_shapes],
            "n_evaluations": int(self.n_evaluations),
        }


def _plain(x):
    """Python float / [re, im] / None for JSON (which has no complex, inf or NaN)."""
    if x is None:
        return None
    if isinstance(x, (complex, np.complexfloating)):
        return [_plain(float(x.real)), _plain(float(x.imag))]
    x = float(x)
    return x if math.isfinite(x) else None


def _check_inputs(family, V_min, V_max, n_scan, zeta_min, tol, coordinate_pair):
    if not (hasattr(family, "state_matrix") and hasattr(family, "coordinates")):
        raise ValueError("family must provide state_matrix(V) and coordinates (see SpeedFamily)")
    try:
        V_min, V_max, zeta_min, tol = (float(x) for x in (V_min, V_max, zeta_min, tol))
    except (TypeError, ValueError) as exc:
        raise ValueError("V_min, V_max, zeta_min and tol must be real numbers") from exc
    for name, x in (("V_min", V_min), ("V_max", V_max), ("zeta_min", zeta_min), ("tol", tol)):
        if not math.isfinite(x):
            raise ValueError(f"{name} must be finite, got {x!r}")
    if V_min <= 0:
        raise ValueError(f"speeds must be positive (m/s), got V_min = {V_min!r}")
    if V_min >= V_max:
        raise ValueError(f"need V_min < V_max, got V_min = {V_min!r}, V_max = {V_max!r}")
    if not 0.0 <= zeta_min < 1.0:
        raise ValueError(f"zeta_min must lie in [0, 1), got {zeta_min!r}")
    if tol <= 0:
        raise ValueError(f"tol must be positive (m/s), got {tol!r}")
    if isinstance(n_scan, bool) or not isinstance(n_scan, (int, np.integer)):
        raise ValueError(f"n_scan must be an integer, got {n_scan!r}")
    if n_scan < 3:
        raise ValueError(f"n_scan must be at least 3, got {n_scan!r}")
    pair = tuple(coordinate_pair)
    if len(pair) != 2 or not all(isinstance(c, str) for c in pair):
        raise ValueError(f"coordinate_pair must be two coordinate names, got {coordinate_pair!r}")
    return V_min, V_max, int(n_scan), zeta_min, tol, pair


def _track(raw: Sequence[np.ndarray], shapes: np.ndarray, speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Order each speed's eigenvalues (and shapes) so that column k follows one mode across the scan."""
    lam = np.array(raw, dtype=complex)
    first = np.lexsort((lam[0].imag, lam[0].real))  # np.sort_complex's order, as before the shapes
    lam[0], shapes[0] = lam[0][first], shapes[0][:, first]
    order = track_modes(lam, shapes, speeds)
    return np.take_along_axis(lam, order, axis=1), np.take_along_axis(shapes, order[:, None, :], axis=2)


def _classify(tracked: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boolean masks (rigid, undamped) over the tracked modes."""
    magnitude = np.abs(tracked)
    scale = magnitude.max(axis=1, keepdims=True)
    # "At every speed" rather than "at some speed": a real eigenvalue passing through zero is a
    # divergence crossing and must stay physical.
    rigid = np.all(magnitude < RIGID_BODY_RTOL * scale, axis=0)
    undamped = ~rigid & np.all(np.abs(tracked.real) < UNDAMPED_ATOL, axis=0)
    return rigid, undamped


def _excluded_list(tracked, rigid, undamped) -> tuple[ExcludedMode, ...]:
    """One ExcludedMode per real mode or complex-conjugate pair."""
    candidates = [int(k) for k in np.flatnonzero(rigid | undamped)]
    imag_scale = np.abs(tracked).max()
    out, covered = [], set()
    for k in candidates:
        if k in covered:
            continue
        covered.add(k)
        reason = _REASON_RIGID if rigid[k] else _REASON_UNDAMPED
        column = tracked[:, k]
        if np.max(np.abs(column.imag)) > 1e-12 * imag_scale:
            # The partner is the excluded mode that follows conj(column) most closely.
            others = [p for p in candidates if p not in covered]
            if others:
                costs = [np.sum(np.abs(tracked[:, p] - np.conj(column))) for p in others]
                partner = others[int(np.argmin(costs))]
                covered.add(partner)
                if tracked[0, k].imag < 0:
                    k = partner
        out.append(ExcludedMode(eigenvalue=complex(tracked[0, k]), reason=reason, index=k))
    return tuple(out)


def _physical(lam: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Mask of ``lam`` with the eigenvalue nearest to each excluded target removed (one each)."""
    mask = np.ones(lam.size, dtype=bool)
    if targets.size:
        dist = np.abs(lam[None, :] - targets[:, None])
        for row in dist:
            row = np.where(mask, row, np.inf)
            mask[np.argmin(row)] = False
    return mask


def _growth(lam: np.ndarray, zeta_min: float) -> float:
    if lam.size == 0:
        return -math.inf
    return float(np.max(lam.real + zeta_min * np.abs(lam)))


def find_critical_speeds(
    family: SpeedFamily,
    V_min: float,
    V_max: float,
    *,
    n_scan: int = 40,
    zeta_min: float = 0.0,
    tol: float = 1e-6,
    coordinate_pair: tuple[str, str] = ("y", "psi"),
    scan: str = "grid",
    decouple: bool = True,
) -> CriticalSpeedResult:
    """Find every speed in ``[V_min, V_max]`` where the least damping ratio crosses ``zeta_min``.

    Parameters
    ----------
    family : SpeedFamily
        Provides ``state_matrix(V)`` (2n x 2n, state ``[q; q']``) and ``coordinates``;
        e.g. a :class:`~railcore.linear_system.LaurentSpeedFamily`.
    V_min, V_max : float
        Speed range (m/s), ``0 < V_min < V_max``.
    n_scan : int, optional
        Number of evenly spaced scan speeds (>= 3; default 40).
    zeta_min : float, optional
        Damping-ratio limit in ``[0, 1)`` (default 0: the largest real part).
    tol : float, optional
        Absolute tolerance of each crossing speed (m/s), Brent's ``xtol`` (default 1e-6).
    coordinate_pair : (str, str), optional
        Coordinates for the mode ratio, default ``("y", "psi")``: ``mode`` is normalised so
        that the first is 1 and ``amplitude_ratio``/``phase_deg`` describe the second.
    scan : {"grid", "adaptive"}, optional
        ``"grid"`` (default): the even grid of ``n_scan`` speeds and Brent's method.
        ``"adaptive"``: an even grid of ``min(n_scan, ADAPTIVE_INITIAL)`` speeds, each with the
        eigenvalues' speed derivatives, bisected where a mode's cubic Hermite interpolant could
        reach the boundary (eqs. S1-S5 of the module docstring), each crossing refined by a
        safeguarded secant from the interpolant's root; the scan arrays then hold the uneven
        speeds it evaluated.
    decouple : bool, optional
        Adaptive scan only: solve the groups of states that the family does not couple (eq. S5,
        :meth:`~railcore.linear_system.LaurentSpeedFamily.decoupled_blocks`) as separate
        eigenproblems (default True); False solves the whole state matrix at every speed, the
        exact twin.

    Returns
    -------
    CriticalSpeedResult
        ``critical_speed`` is the first destabilising crossing (or None).

    Raises
    ------
    ValueError
        For a non-positive, NaN or empty speed range, ``n_scan < 3``, ``zeta_min`` outside
        ``[0, 1)`` or a non-positive ``tol``.

    Notes
    -----
    Modes are tracked across the scan by :func:`railcore.mode_tracking.track_modes` (optimal
    assignment on eigenvalue distance and mode-shape MAC) so that the exclusion rules ("at every
    scanned speed") refer to one mode. Each bracketing
    interval is refined with :func:`scipy.optimize.brentq` (``xtol=tol``, ``rtol=4 eps``).
    Two sign changes inside one scan interval cancel and are not seen, nor is a tangential
    touch of ``g = 0``: refine the grid (``n_scan``) if the scan plot suggests either.
    Each scan speed costs one ``numpy.linalg.eig`` (the mode shapes, for tracking and plots), each
    refinement step one ``numpy.linalg.eigvals``; eigenvectors are computed once more per crossing.
    """
    V_min, V_max, n_scan, zeta_min, tol, pair = _check_inputs(
        family, V_min, V_max, n_scan, zeta_min, tol, coordinate_pair
    )
    if scan == "adaptive":
        return _adaptive_search(family, V_min, V_max, n_scan, zeta_min, tol, pair, decouple)
    if scan != "grid":
        raise ValueError(f"scan: got {scan!r}, expected 'grid' or 'adaptive'")
    coordinates = tuple(family.coordinates)
    n = len(coordinates)
    n_evaluations = 0

    def eigenvalues(V: float) -> np.ndarray:
        nonlocal n_evaluations
        n_evaluations += 1
        return np.linalg.eigvals(family.state_matrix(V))

    def eigenpairs(V: float) -> tuple[np.ndarray, np.ndarray]:
        # eig instead of eigvals in the scan: the state matrix costs far more than the vectors
        nonlocal n_evaluations
        n_evaluations += 1
        lam, vectors = np.linalg.eig(family.state_matrix(V))
        shapes = vectors[:n]
        return lam, shapes / np.maximum(np.linalg.norm(shapes, axis=0), 1e-300)

    speeds = np.linspace(V_min, V_max, n_scan)
    pairs = [eigenpairs(float(v)) for v in speeds]
    raw = [lam for lam, _ in pairs]
    # internal first-order states (yaw dampers) follow q and q' in the state
    expected = int(getattr(family, "n_states", 2 * n))
    if raw[0].size != expected:
        raise ValueError(f"state_matrix has {raw[0].size} eigenvalues, expected {expected} (2n = {2 * n})")
    tracked, tracked_shapes = _track(raw, np.array([s for _, s in pairs]), speeds)
    rigid, undamped = _classify(tracked)
    excluded = rigid | undamped
    physical = tracked[:, ~excluded]
    if physical.shape[1]:
        growth = np.max(physical.real + zeta_min * np.abs(physical), axis=1)
    else:
        growth = np.full(n_scan, -math.inf)
    unstable = growth >= 0.0

    crossings = []
    for i in np.flatnonzero(unstable[:-1] != unstable[1:]):
        lo, hi = float(speeds[i]), float(speeds[i + 1])
        ex_lo, ex_hi = tracked[i, excluded], tracked[i + 1, excluded]
        g_lo, g_hi = float(growth[i]), float(growth[i + 1])

        def targets(V: float) -> np.ndarray:
            # Between scan speeds the excluded modes are recognised by proximity to their values
            # interpolated from the bracketing scan speeds, not by re-applying the thresholds:
            # the crossing mode itself has |Re lambda| < 1e-8 near the root and a per-speed
            # test would drop it there and corrupt g exactly where brentq needs it.
            t = (V - lo) / (hi - lo)
            return ex_lo + t * (ex_hi - ex_lo)

        def g(V: float) -> float:
            # The endpoint values are known from the scan; brentq asks for them first.
            if V == lo:
                return g_lo
            if V == hi:
                return g_hi
            lam = eigenvalues(V)
            return _growth(lam[_physical(lam, targets(V))], zeta_min)

        from scipy.optimize import brentq

        V_star = float(brentq(g, lo, hi, xtol=tol, rtol=_BRENTQ_RTOL, maxiter=200))
        crossings.append(
            _describe(family, V_star, targets(V_star), zeta_min, coordinates, pair,
                      direction=1 if unstable[i + 1] else -1)
        )
        n_evaluations += 1  # the eigenvector solve in _describe

    if unstable[0]:
        status = "unstable_at_V_min"
    elif crossings:
        status = "crossings"
    else:
        status = "stable"

    for arr in (speeds, growth, tracked, tracked_shapes):
        arr.setflags(write=False)
    return CriticalSpeedResult(
        status=status,
        crossings=tuple(crossings),
        V_min=V_min,
        V_max=V_max,
        zeta_min=zeta_min,
        excluded_modes=_excluded_list(tracked, rigid, undamped),
        scan_speeds=speeds,
        scan_growth=growth,
        scan_eigenvalues=tracked,
        n_evaluations=n_evaluations,
        coordinates=coordinates,
        scan_mode_shapes=tracked_shapes,
    )


def _describe(family, V, targets, zeta_min, coordinates, pair, direction, blocks=None) -> CriticalSpeed:
    """Eigenvalue, frequency and mode shape of the crossing at speed V (``blocks``: eq. S5)."""
    n = len(coordinates)
    if blocks is None:
        lam, vectors = np.linalg.eig(family.state_matrix(V))
        candidates = np.flatnonzero(_physical(lam, targets))
        k = candidates[np.argmax(lam[candidates].real + zeta_min * np.abs(lam[candidates]))]
        eigenvalue, shape = complex(lam[k]), vectors[:n, k]
    else:
        # the crossing mode from every group's eigenvalues, its vector from its own group only
        pairs = [np.linalg.eig(f(V)) for f in _matrices(family, blocks)]
        lam = np.concatenate([p[0] for p in pairs])
        candidates = np.flatnonzero(_physical(lam, targets))
        k = candidates[np.argmax(lam[candidates].real + zeta_min * np.abs(lam[candidates]))]
        sizes = np.cumsum([b.size for b in blocks])
        g = int(np.searchsorted(sizes, k, side="right"))
        b = blocks[g]
        j = int(k - (sizes[g] - b.size))
        eigenvalue = complex(pairs[g][0][j])
        shape = np.zeros(n, dtype=complex)
        rows = b < n
        shape[b[rows]] = pairs[g][1][rows, j]
    return crossing_description(V, eigenvalue, shape, coordinates, pair, direction)


def crossing_description(V: float, eigenvalue: complex, shape, coordinates, pair, direction: int) -> CriticalSpeed:
    """The CriticalSpeed of a crossing at speed V (m/s) from its eigenvalue and the coordinates'
    part of its eigenvector: the upper member of the conjugate pair, the mode normalized to 1 on
    ``pair[0]`` (the largest entry when that one is ~0), the amplitude ratio and phase of
    ``pair[1]`` to ``pair[0]``, the frequency (Hz) and the wavelength (m). Every search's crossings
    (dense, adaptive, sparse) are described by it."""
    eigenvalue, shape = complex(eigenvalue), np.asarray(shape)
    if eigenvalue.imag < 0:
        # For a real matrix the conjugate pair member has the conjugate eigenvector.
        eigenvalue, shape = eigenvalue.conjugate(), np.conj(shape)

    ratio = phase = None
    ref = None
    if pair[0] in coordinates and pair[1] in coordinates:
        i0, i1 = coordinates.index(pair[0]), coordinates.index(pair[1])
        if abs(shape[i0]) > 1e-12 * np.max(np.abs(shape)):
            ref = i0
            r = shape[i1] / shape[i0]
            ratio, phase = float(abs(r)), float(np.degrees(np.angle(r)))
    if ref is None:
        ref = int(np.argmax(np.abs(shape)))
    shape = shape / shape[ref]
    shape[ref] = 1.0  # exactly, not 1 + O(eps) i

    frequency = abs(eigenvalue.imag) / (2.0 * math.pi)
    return CriticalSpeed(
        speed=V,
        speed_kmh=_MS_TO_KMH * V,
        frequency_hz=frequency,
        wavelength_m=V / frequency if frequency > 0 else math.inf,
        eigenvalue=eigenvalue,
        mode=tuple(complex(z) for z in shape),
        amplitude_ratio=ratio,
        phase_deg=phase,
        direction=direction,
    )


# --------------------------------------------------------------------------------------------------
# The adaptive scan (scan="adaptive")
# --------------------------------------------------------------------------------------------------

#: The adaptive scan starts from an even grid of this many speeds (at most n_scan).
ADAPTIVE_INITIAL = 6
#: It evaluates at most this many times n_scan speeds; intervals still unresolved then are judged
#: by the signs of g at their ends, as the grid scan judges all of them (with a RuntimeWarning).
ADAPTIVE_MAX_FACTOR = 4
#: An interval narrower than (V_max - V_min) / ADAPTIVE_MIN_DIVISIONS is not bisected further.
ADAPTIVE_MIN_DIVISIONS = 1024
#: A mode with a damping ratio above zeta_min + ADAPTIVE_DAMPED at both ends of an interval is taken
#: as stable inside it (no Hermite test): where a complex pair splits into two real eigenvalues (a
#: heavily damped mode at low speed) the derivatives are infinite and the test would bisect to the
#: floor for nothing.
ADAPTIVE_DAMPED = 0.3
_CBRT_EPS = float(np.finfo(float).eps ** (1.0 / 3.0))


@dataclass(frozen=True)
class _Point:
    """One speed of the adaptive scan: every eigenvalue (1/s), its mode shape and d(lambda)/dV."""

    V: float
    lam: np.ndarray
    shapes: np.ndarray
    dlam: np.ndarray


def _block_derivatives(A: np.ndarray, dA: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lambda, X, d(lambda)/dV) of one (block of the) state matrix: eq. S1."""
    lam, X = np.linalg.eig(A)
    try:
        Y = np.linalg.inv(X)
    except np.linalg.LinAlgError:  # a defective eigenvalue: no derivative, the interval is bisected
        Y = np.linalg.pinv(X)
    return lam, X, np.sum((Y @ dA) * X.T, axis=1)


def _eigen_point(family, V: float, n: int, blocks=None) -> _Point:
    """Eigenvalues, unit displacement shapes and speed derivatives at V (eq. S1).

    d(lambda_k)/dV = (Y dA/dV X)_kk with Y = X^-1, whose rows are the left eigenvectors scaled so
    that Y X = 1 (the w^H v normalization of :func:`railcore.sensitivity.eigenvalue_derivative`,
    all eigenvalues at once); dA/dV by a central difference of the state matrix with the step
    V eps^(1/3) (as :func:`railcore.sensitivity.state_matrix_speed_derivative`, for any family,
    with or without first-order states). ``blocks``: the family's decoupled state groups (eq. S5),
    each solved on its own (its eigenvectors zero outside it), or None for the whole matrix.
    """
    h = V * _CBRT_EPS
    if blocks is None:
        A = family.state_matrix(V)
        dA = (family.state_matrix(V + h) - family.state_matrix(V - h)) / (2.0 * h)
        lam, X, dlam = _block_derivatives(A, dA)
        shapes = X[:n]
        return _Point(V, lam, shapes / np.maximum(np.linalg.norm(shapes, axis=0), 1e-300), dlam)
    parts = [_block_derivatives(f(V), (f(V + h) - f(V - h)) / (2.0 * h)) for f in _matrices(family, blocks)]
    lam = np.concatenate([p[0] for p in parts])
    dlam = np.concatenate([p[2] for p in parts])
    shapes = np.zeros((n, lam.size), dtype=complex)
    col = 0
    for b, (_, X, _) in zip(blocks, parts):
        rows = b < n
        # a column's norm over its group's displacement rows is its norm over all n (the others are
        # 0, and the norm sums the rows in order), so each group is scaled on its own
        Xq = X[rows]
        shapes[b[rows], col:col + b.size] = Xq / np.maximum(np.linalg.norm(Xq, axis=0), 1e-300)
        col += b.size
    return _Point(V, lam, shapes, dlam)


def _eigenvalues(A: np.ndarray, blocks=None) -> np.ndarray:
    """Every eigenvalue of A (1/s), block by block when ``blocks`` (eq. S5) are given."""
    if blocks is None:
        return np.linalg.eigvals(A)
    return np.concatenate([np.linalg.eigvals(A[ix]) for ix in _grids(blocks)])


class _Groups(tuple):
    """The decoupled state groups (eq. S5) with their index grids and the family's state matrix
    restricted to each (V -> A_g(V)), formed once per search."""

    grids: tuple = ()
    matrices: tuple = ()


def _grids(blocks) -> tuple:
    """``np.ix_(b, b)`` of every group (kept on a :class:`_Groups`)."""
    grids = getattr(blocks, "grids", ())
    return grids if grids else tuple(np.ix_(b, b) for b in blocks)


def _matrices(family, blocks) -> tuple:
    """V -> the state matrix of each group, bit for bit ``family.state_matrix(V)[grid]``: the family's
    own restriction (:meth:`~railcore.linear_system.LaurentSpeedFamily.group_state_matrices`, kept
    on a :class:`_Groups`) or the whole matrix sliced."""
    matrices = getattr(blocks, "matrices", ())
    if matrices:
        return matrices
    return tuple((lambda V, ix=ix: family.state_matrix(V)[ix]) for ix in _grids(blocks))


def _group_eigenvalues(family, V: float, blocks) -> np.ndarray:
    """Every eigenvalue of the state matrix at V (1/s), group by group (eq. S5)."""
    return np.concatenate([np.linalg.eigvals(f(V)) for f in _matrices(family, blocks)])


def _decoupled(family, V_min: float, V_max: float):
    """The family's decoupled state groups on [V_min, V_max] (eq. S5), or None: the family does not
    say (it is not a :class:`~railcore.linear_system.LaurentSpeedFamily`) or nothing decouples."""
    split = getattr(family, "decoupled_blocks", None)
    if split is None:
        return None
    groups = split(V_min, V_max)
    if len(groups) < 2:
        return None
    out = _Groups(groups)
    out.grids = tuple(np.ix_(b, b) for b in groups)
    restrict = getattr(family, "group_state_matrices", None)
    if restrict is not None:
        out.matrices = tuple(restrict(groups))
    return out


def _g_and_slope(lam: np.ndarray, dlam: np.ndarray, zeta_min: float) -> tuple[np.ndarray, np.ndarray]:
    """g = Re lambda + zeta_min |lambda| per eigenvalue and dg/dV (railcore.sensitivity's g_x)."""
    mag = np.maximum(np.abs(lam), 1e-300)
    return lam.real + zeta_min * mag, dlam.real + zeta_min * (np.conj(lam) * dlam).real / mag


def _hermite(ga, gb, ma, mb):
    """Coefficients (c0..c3) of the cubic Hermite H(t) on t in [0, 1] (eq. S2), elementwise."""
    return ga, ma, 3.0 * (gb - ga) - 2.0 * ma - mb, 2.0 * (ga - gb) + ma + mb


def _hermite_extremes(c):
    """(max H, min H, H' has a root in (0, 1), min |H'| on [0, 1]) elementwise, for eq. S3."""
    c0, c1, c2, c3 = c
    H = lambda t: ((c3 * t + c2) * t + c1) * t + c0  # noqa: E731
    dH = lambda t: (3.0 * c3 * t + 2.0 * c2) * t + c1  # noqa: E731
    hmax, hmin = np.maximum(H(0.0), H(1.0)), np.minimum(H(0.0), H(1.0))
    dmin = np.minimum(np.abs(dH(0.0)), np.abs(dH(1.0)))
    a, b = 3.0 * c3, 2.0 * c2
    disc = b * b - 4.0 * a * c1
    root = np.zeros(c0.shape, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        sq = np.sqrt(np.maximum(disc, 0.0))
        quadratic = np.abs(a) > 1e-300
        candidates = (((-b + sq) / (2.0 * a), quadratic & (disc >= 0.0)),
                      ((-b - sq) / (2.0 * a), quadratic & (disc >= 0.0)),
                      (-c1 / b, ~quadratic))  # H' linear
        for t, valid in candidates:
            t = np.where(np.isfinite(t), t, -1.0)
            inside = valid & (t > 0.0) & (t < 1.0)
            ht = H(np.clip(t, 0.0, 1.0))
            hmax, hmin = np.where(inside, np.maximum(hmax, ht), hmax), np.where(inside, np.minimum(hmin, ht), hmin)
            root |= inside
        vertex = np.where(quadratic, -b / (2.0 * a), -1.0)
        inside = (vertex > 0.0) & (vertex < 1.0)
        dmin = np.where(inside, np.minimum(dmin, np.abs(dH(np.clip(vertex, 0.0, 1.0)))), dmin)
    return hmax, hmin, root, dmin


def _adaptive_search(family, V_min, V_max, n_scan, zeta_min, tol, pair, decouple=True) -> CriticalSpeedResult:
    """find_critical_speeds(scan="adaptive"): docstring of the module, eqs. S1-S5."""
    coordinates = tuple(family.coordinates)
    n = len(coordinates)
    expected = int(getattr(family, "n_states", 2 * n))
    count = [0]
    blocks = _decoupled(family, V_min, V_max) if decouple else None

    def point(V: float) -> _Point:
        count[0] += 1
        p = _eigen_point(family, float(V), n, blocks)
        if p.lam.size != expected:
            raise ValueError(f"state_matrix has {p.lam.size} eigenvalues, expected {expected} (2n = {2 * n})")
        return p

    # the initial grid decides which modes are rigid or undamped, as the grid scan does on its own
    initial = np.linspace(V_min, V_max, min(n_scan, ADAPTIVE_INITIAL))
    points = {float(v): point(v) for v in initial}
    first = [points[float(v)] for v in initial]
    tracked0, shapes0 = _track([p.lam for p in first], np.array([p.shapes for p in first]), initial)
    rigid0, undamped0 = _classify(tracked0)
    excluded0 = tracked0[:, rigid0 | undamped0]

    def targets(V: float) -> np.ndarray:
        # excluded modes between the initial speeds: interpolated from them (see find_critical_speeds)
        if not excluded0.shape[1]:
            return excluded0[0]
        return np.array([np.interp(V, initial, c.real) + 1j * np.interp(V, initial, c.imag) for c in excluded0.T])

    ends: dict = {}

    def end(p: _Point) -> tuple:
        """(lambda, d(lambda)/dV, g, dg/dV, |lambda|, damping ratio) of p's physical modes, once per point."""
        e = ends.get(p.V)
        if e is None:
            i = _physical(p.lam, targets(p.V))
            lam, dlam = p.lam[i], p.dlam[i]
            mag = np.abs(lam)
            e = ends[p.V] = (lam, dlam, *_g_and_slope(lam, dlam, zeta_min), mag,
                             -lam.real / np.maximum(mag, 1e-300))
        return e

    def terms(pa: _Point, pb: _Point):
        """(g_a, g_b, h g'_a, h g'_b, defect) of the paired physical modes of [pa.V, pb.V] that are not
        damped at both ends, or None when the ends have different numbers of physical modes."""
        la, da, ga, sa, ma, za = end(pa)
        lb, db, gb, sb, mb, zb = end(pb)
        if la.size != lb.size:
            return None
        h = pb.V - pa.V
        # pair the modes of the two ends by their first-order predictions of each other (S1)
        scale = ma[:, None] + mb[None, :] + 1e-300
        cost = (np.abs(la[:, None] + h * da[:, None] - lb[None, :])
                + np.abs(la[:, None] - (lb[None, :] - h * db[None, :]))) / scale
        rows, cols = assignment(cost)
        # g and its slope are elementwise: taken per point, then paired and filtered
        keep = ~(np.minimum(za[rows], zb[cols]) >= zeta_min + ADAPTIVE_DAMPED)
        rows, cols = rows[keep], cols[keep]
        defect = (1.0 + zeta_min) * np.abs(lb[cols] - la[rows] - 0.5 * h * (da[rows] + db[cols]))  # (S2)
        return ga[rows], gb[cols], h * sa[rows], h * sb[cols], defect

    def resolved_all(intervals) -> list[bool]:
        """Eq. S3 for every physical mode of each interval (a, b): one elementwise Hermite test of all
        the intervals' modes together."""
        found = [terms(points[a], points[b]) for a, b in intervals]
        given = [t for t in found if t is not None]
        if not given:
            return [False] * len(found)
        ga, gb, ha, hb, defect = (np.concatenate(x) for x in zip(*given))
        hmax, hmin, root, dmin = _hermite_extremes(_hermite(ga, gb, ha, hb))
        finite = np.isfinite(defect) & np.isfinite(hmax) & np.isfinite(hmin)
        # (<= 0: a crossing on a scan speed, g = 0 there, is the one root of a monotone H_k)
        one_crossing = (ga * gb <= 0.0) & ~root & (dmin > 4.0 * defect)
        ok = finite & ((hmax + defect < 0.0) | (hmin - defect > 0.0) | one_crossing)  # (S3)
        parts = iter(np.split(ok, np.cumsum([t[0].size for t in given])[:-1]))
        return [False if t is None else bool(np.all(next(parts))) for t in found]

    cap = ADAPTIVE_MAX_FACTOR * n_scan
    width = (V_max - V_min) / ADAPTIVE_MIN_DIVISIONS
    queue = [(float(a), float(b)) for a, b in zip(initial[:-1], initial[1:])]
    verdicts = dict(zip(queue, resolved_all(queue)))  # the initial intervals' at once
    unresolved = []
    while queue:
        a, b = queue.pop()
        if verdicts.pop((a, b)) if (a, b) in verdicts else resolved_all([(a, b)])[0]:
            continue
        if len(points) >= cap or b - a < 2.0 * width:
            unresolved.append((a, b))
            continue
        m = 0.5 * (a + b)
        points[m] = point(m)
        queue += [(m, b), (a, m)]
    if unresolved:
        import warnings

        spans = ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in sorted(unresolved)[:5])
        warnings.warn(f"adaptive critical-speed scan: {len(unresolved)} interval(s) not resolved by the cubic "
                      f"Hermite test (S3) within {cap} speeds or the width {width:.3g} m/s, judged by the signs of "
                      f"g at their ends as the grid scan does: {spans}", RuntimeWarning, stacklevel=3)

    speeds = np.array(sorted(points))
    ordered = [points[float(v)] for v in speeds]
    if speeds.size == initial.size:  # nothing bisected: the initial tracking is the scan's
        tracked, tracked_shapes, rigid, undamped = tracked0, shapes0, rigid0, undamped0
    else:
        tracked, tracked_shapes = _track([p.lam for p in ordered], np.array([p.shapes for p in ordered]), speeds)
        rigid, undamped = _classify(tracked)
    growth = np.array([_growth(end(p)[0], zeta_min) for p in ordered])
    unstable = growth >= 0.0

    def g_of(V: float) -> float:
        count[0] += 1
        lam = np.linalg.eigvals(family.state_matrix(V)) if blocks is None else _group_eigenvalues(family, V, blocks)
        return _growth(lam[_physical(lam, targets(V))], zeta_min)

    crossings = []
    for i in np.flatnonzero(unstable[:-1] != unstable[1:]):
        V_star = _refine_crossing(ordered[i], ordered[i + 1], float(growth[i]), float(growth[i + 1]), g_of,
                                  end, zeta_min, tol)
        crossings.append(_describe(family, V_star, targets(V_star), zeta_min, coordinates, pair,
                                   direction=1 if unstable[i + 1] else -1, blocks=blocks))
        count[0] += 1  # the eigenvector solve in _describe

    status = "unstable_at_V_min" if unstable[0] else ("crossings" if crossings else "stable")
    for arr in (speeds, growth, tracked, tracked_shapes):
        arr.setflags(write=False)
    return CriticalSpeedResult(status=status, crossings=tuple(crossings), V_min=V_min, V_max=V_max,
                               zeta_min=zeta_min, excluded_modes=_excluded_list(tracked, rigid, undamped),
                               scan_speeds=speeds, scan_growth=growth, scan_eigenvalues=tracked,
                               n_evaluations=count[0], coordinates=coordinates, scan_mode_shapes=tracked_shapes)


def _refine_crossing(pa: _Point, pb: _Point, g_a: float, g_b: float, g_of, end, zeta_min: float,
                     tol: float) -> float:
    """The root of g in [pa.V, pb.V] (g_a, g_b of opposite stability) by eq. S4: from the root of
    the crossing mode's Hermite interpolant, secant steps on g with its slope, kept inside the
    bracket (bisection otherwise); stops when a step is below tol/2 (m/s) or the bracket below 2 tol.
    ``end(p)``: (lambda, d(lambda)/dV, g, dg/dV, ...) of p's physical modes."""
    lo, hi = pa.V, pb.V
    up_lo = g_a >= 0.0
    # the crossing mode: the largest g at the unstable end, paired at the other by nearness
    la, da, ga_all, sa_all = end(pa)[:4]
    lb, db, gb_all, sb_all = end(pb)[:4]
    h = hi - lo
    if up_lo:
        k = int(np.argmax(ga_all))
        m = int(np.argmin(np.abs(lb - (la[k] + h * da[k]))))
    else:
        m = int(np.argmax(gb_all))
        k = int(np.argmin(np.abs(la - (lb[m] - h * db[m]))))
    c = _hermite(np.array([ga_all[k]]), np.array([gb_all[m]]), np.array([h * sa_all[k]]), np.array([h * sb_all[m]]))
    roots = np.roots([c[3][0], c[2][0], c[1][0], c[0][0]])
    roots = roots[(np.abs(roots.imag) < 1e-9) & (roots.real >= 0.0) & (roots.real <= 1.0)].real
    t0 = g_a / (g_a - g_b) if g_a != g_b else 0.5  # the chord's root, if the cubic has none inside
    if roots.size:
        t0 = float(roots[np.argmin(np.abs(roots - t0))])
    V = lo + t0 * h
    slope = ((3.0 * c[3][0] * t0 + 2.0 * c[2][0]) * t0 + c[1][0]) / h
    V_prev = g_prev = None
    for _ in range(100):
        g = g_of(V)
        if (g >= 0.0) == up_lo:
            lo = V
        else:
            hi = V
        if V_prev is not None and V != V_prev and g != g_prev:
            slope = (g - g_prev) / (V - V_prev)
        V_new = V - g / slope if slope != 0.0 and math.isfinite(slope) else 0.5 * (lo + hi)
        if not lo < V_new < hi:
            V_new = 0.5 * (lo + hi)
        if abs(V_new - V) <= 0.5 * tol or hi - lo <= 2.0 * tol:
            return float(min(max(V_new, lo), hi))
        V_prev, g_prev, V = V, g, V_new
    return 0.5 * (lo + hi)
