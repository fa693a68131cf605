"""Interpolation of contact tables: cubic splines between the contact jumps, never across one.

Both models interpolate the same railcore contact table the same way (the native instantaneous
linkage, the Exudyn tabulated contact, and the per-contact creep coefficients of either): each
column is a cubic spline (scipy ``CubicSpline``, not-a-knot) on each interval between two contact
jumps, so a jump stays a discontinuity. The polynomials are evaluated from their coefficients, so
a complex y (complex-step differentiation) goes through; the interval is chosen on Re(y), and a y
beyond a segment's last node (up to the jump) is served by that segment's end polynomial.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline


@dataclass(frozen=True)
class TableSegment:
    """Splines of all columns between two jumps: nodes x and coefficients c[k, interval, column]
    (k = 0..3, highest power first, as scipy's PPoly); the segment serves y_low < y <= y_high."""

    y_low: float
    y_high: float
    x: np.ndarray
    c: np.ndarray

    def values(self, y, nu: int = 0):
        """All columns (nu = 0) or their first derivatives (nu = 1) at real or complex y."""
        i = min(max(int(np.searchsorted(self.x, float(np.real(y)))) - 1, 0), self.x.size - 2)
        c = self.c[:, i, :]
        d = y - self.x[i]
        if nu == 0:
            return ((c[0] * d + c[1]) * d + c[2]) * d + c[3]
        return (3.0 * c[0] * d + 2.0 * c[1]) * d + c[2]


def piecewise_splines(table, data) -> list[TableSegment]:
    """The segments of the columns of ``data`` (one row per entry of ``table``), split at the
    table's jumps.

    Raises
    ------
    ValueError
        If two jumps hold fewer than 2 table entries between them (refine the table).
    """
    y = np.asarray(table.y, dtype=float)
    data = np.asarray(data, dtype=float)
    cuts = sorted({float(j.y) for j in table.jumps})
    edges = [float(y[0])] + cuts + [float(y[-1])]
    segments = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (y >= lo) & (y <= hi)  # a jump lies between grid points, never on one
        # (a short segment between two close jumps may hold only the two points that bound it:
        # its spline is then linear; CubicSpline handles 2 and 3 points)
        if np.count_nonzero(inside) < 2:
            raise ValueError(f"contact table: fewer than 2 points between the jumps at y = {lo:.6g} and "
                             f"{hi:.6g} m; use refined_contact_table or tabulate more finely")
        spline = CubicSpline(y[inside], data[inside], axis=0)
        segments.append(TableSegment(lo, hi, np.array(spline.x), np.array(spline.c)))
    return segments


def segment_of(segments, y) -> TableSegment:
    """The segment serving y (y on a jump belongs to the segment below it)."""
    yr = float(np.real(y))
    for seg in segments:
        if yr <= seg.y_high:
            return seg
    return segments[-1]


__all__ = ["TableSegment", "piecewise_splines", "segment_of"]
