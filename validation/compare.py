"""Formulation-neutral comparison metrics: eigenvalue pairing, response errors, frequencies,
and the record of one validation check (:func:`check`).

Small pure functions used by the validation report; each is tested on inputs
with a known answer (tests/test_compare.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment


@dataclass(frozen=True)
class EigenPair:
    """One native eigenvalue and the Exudyn eigenvalue paired with it.

    Attributes
    ----------
    native, other : complex
        Eigenvalues, 1/s (upper half plane for oscillatory modes).
    relative_error : float
        |other - native| / |native|.
    damping_ratio_difference : float
        zeta(other) - zeta(native), with zeta = -Re / |lambda|.
    """

    native: complex
    other: complex
    relative_error: float
    damping_ratio_difference: float


def damping_ratio(lam) -> np.ndarray:
    """zeta = -Re(lambda) / |lambda| (1 for a real negative eigenvalue)."""
    lam = np.asarray(lam)
    return -lam.real / np.abs(lam)


def _upper(lam):
    lam = np.asarray(lam, dtype=complex)
    return lam[lam.imag >= 0.0]


def pair_eigenvalues(native, other) -> tuple[list[EigenPair], np.ndarray]:
    """Pair every native eigenvalue with one of the other model's, by optimal assignment.

    The assignment runs over the full spectra, conjugates included: near a
    coalescence two real eigenvalues of one model may be a complex pair in the
    other, and only the full spectra pair them consistently. Pairs and unpaired
    eigenvalues are then reported by their upper (Im >= 0) members. The other
    model may have more eigenvalues (an elastic contact adds stiff contact modes).

    The cost is the relative distance |lambda_o - lambda_n| / |lambda_n|, so that
    a slow hunting mode is not traded for a fast creep mode.

    Returns
    -------
    pairs : list of EigenPair
        Native eigenvalues with Im >= 0, each with its partner.
    unpaired : ndarray
        The other model's eigenvalues (Im >= 0) left unpaired.
    """
    n = np.asarray(native, dtype=complex)
    o = np.asarray(other, dtype=complex)
    if o.size < n.size:
        raise ValueError(f"cannot pair {n.size} native eigenvalues with {o.size} others")
    cost = np.abs(o[None, :] - n[:, None]) / np.abs(n)[:, None]
    rows, cols = linear_sum_assignment(cost)
    pairs = [EigenPair(complex(n[r]), complex(o[c]), float(cost[r, c]),
                     float(damping_ratio(o[c]) - damping_ratio(n[r])))
             for r, c in zip(rows, cols) if n[r].imag >= 0.0]
    unpaired = _upper(np.delete(o, cols))
    return pairs, unpaired


def resample(t, y, grid) -> np.ndarray:
    """Linear interpolation of y(t) on ``grid`` (t increasing)."""
    return np.interp(grid, np.asarray(t), np.asarray(y))


def nrms(t_ref, y_ref, t_other, y_other, step: float = 1e-3) -> float:
    """RMS(y_other - y_ref) / RMS(y_ref) on a common grid of spacing ``step`` (s).

    The grid spans the common time interval of the two histories.
    """
    t0 = max(float(t_ref[0]), float(t_other[0]))
    t1 = min(float(t_ref[-1]), float(t_other[-1]))
    if t1 <= t0:
        raise ValueError("the two time histories do not overlap")
    grid = np.arange(t0, t1 + 0.5 * step, step)
    grid = grid[grid <= t1]
    a = resample(t_ref, y_ref, grid)
    b = resample(t_other, y_other, grid)
    return float(np.sqrt(np.mean((b - a) ** 2)) / np.sqrt(np.mean(a ** 2)))


def dominant_frequency(t, y, skip: float = 0.0) -> float:
    """Oscillation frequency (Hz) from the zero crossings of y after ``skip`` seconds.

    Uses the mean period between the first and last upward zero crossings,
    each located by linear interpolation; exact for a sinusoid of any growth.

    Raises
    ------
    ValueError
        If fewer than two upward crossings are found.
    """
    t = np.asarray(t)
    y = np.asarray(y)
    keep = t >= t[0] + skip
    t, y = t[keep], y[keep]
    up = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    if up.size < 2:
        raise ValueError("fewer than two upward zero crossings: no oscillation to measure")
    tc = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    return float((up.size - 1) / (tc[-1] - tc[0]))


def extrapolate_inverse_stiffness(stiffness, values) -> tuple[float, float]:
    """Fit values = v_inf + c / k by least squares; return (v_inf, c).

    The elastic-contact critical speed approaches the rigid (constrained) value
    as 1/k_n; v_inf is the extrapolated rigid limit.
    """
    k = np.asarray(stiffness, dtype=float)
    v = np.asarray(values, dtype=float)
    A = np.column_stack([np.ones_like(k), 1.0 / k])
    (v_inf, c), *_ = np.linalg.lstsq(A, v, rcond=None)
    return float(v_inf), float(c)


#: How a check's error is measured: a ratio (|b / a - 1|, NRMS, ...) or a difference in the
#: check's unit (damping ratios, lengths, angles).
ERROR_KINDS = ("relative", "absolute")


def check(name: str, native, reference, error, tolerance: float, unit: str = "", detail: str = "", *,
          kind: str = "relative") -> dict:
    """One validation check as the report records it (metrics.json, REPORT.md).

    Parameters
    ----------
    name : str
        What is compared.
    native, reference : float or None
        The two figures, in ``unit``, where the check has them.
    error : float or None
        The measured error (None: the check could not be made, and fails).
    tolerance : float
        The check passes when ``error <= tolerance``.
    unit : str
        Unit of ``native`` and ``reference`` (and of ``error`` when ``kind`` is "absolute").
    detail : str
        Where the error is largest, settings, ...
    kind : {"relative", "absolute"}
        Whether ``error`` (and ``tolerance``) is a ratio or a difference in ``unit``.
    """
    if kind not in ERROR_KINDS:
        raise ValueError(f"check kind: got {kind!r}, expected one of {ERROR_KINDS}")
    return {"name": name, "native": native, "reference": reference, "error": error, "error_kind": kind,
            "tolerance": tolerance, "unit": unit, "detail": detail,
            "pass": bool(error is not None and error <= tolerance)}


def eigenvalue_checks(family_native, family_other, V_cr: float, eig_rtol: float, zeta_atol: float,
                      fractions=(0.5, 0.8, 0.95)) -> tuple[list[dict], dict]:
    """Every native eigenvalue paired with the other model's at ``fractions`` of ``V_cr`` (m/s).

    Returns the checks (worst relative eigenvalue error <= ``eig_rtol``, worst damping-ratio
    difference <= ``zeta_atol`` per speed) and the pairs per fraction for metrics.json.
    """
    checks, record = [], {}
    for frac in fractions:
        lam_n = np.linalg.eigvals(family_native.state_matrix(frac * V_cr))
        lam_o = np.linalg.eigvals(family_other.state_matrix(frac * V_cr))
        pairs, unpaired = pair_eigenvalues(lam_n, lam_o)
        record[f"{frac:g}"] = {
            "pairs": [[p.native.real, p.native.imag, p.other.real, p.other.imag, p.relative_error,
                       p.damping_ratio_difference] for p in pairs],
            "unpaired_exudyn": [[z.real, z.imag] for z in unpaired]}
        worst = max(pairs, key=lambda p: p.relative_error)
        checks.append(check(f"eigenvalues at {frac:g} V_cr, worst relative error ({len(pairs)} modes)", None, None,
                            worst.relative_error, eig_rtol, detail=f"{worst.native:.5g} vs {worst.other:.5g} 1/s"))
        dz = max(abs(p.damping_ratio_difference) for p in pairs)
        checks.append(check(f"damping ratios at {frac:g} V_cr, worst difference", None, None, dz, zeta_atol,
                            kind="absolute"))
    return checks, record
