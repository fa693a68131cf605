"""Tread hollowing of a wheel profile: wear as a continuous variable of the real contact geometry.

A hollow-worn wheel has lost material over its running band: its tread sits lower there
(a smaller rolling radius), between two shoulders, the flange-side one and the field-side one
(the "false flange"). This module deforms a wheel profile (:class:`railcore.profiles.Profile`,
e.g. S1002) by a depression of depth ``d`` (m) over a band of half-width ``a`` around the
band's centre ``c`` (the tape circle, ``c = 0``, by default), with C2 shoulders of width ``b``:

    z_worn(u) = z(u) + d g((|u - c| - a) / b),                                   (W1)
    g(t) = 1 for t <= 0,   g(t) = 1 - S(t) for 0 < t < 1,   g(t) = 0 for t >= 1,
    S(t) = 10 t^3 - 15 t^4 + 6 t^5                                              (W2)

(``z`` up in the wheel's profile frame: the rolling radius ``r0 - z`` drops by ``d`` over the
band). S is the quintic "smootherstep": S(0) = 0, S(1) = 1 and S', S'' vanish at both ends, so
the worn profile is C2 wherever the unworn one is, its curvature (Hertz, creep) continuous. The
bottom of the band keeps the unworn tread's shape and curvature (only lowered), so the contact of
the centred wheelset changes its radius, not its curvatures: a shape centred on a depression's
lowest point with its own curvature (a raised cosine of depth d and width w adds a concave
curvature pi^2 d / (w/2)^2 ... 6 d / (w/2)^2 there) would make the S1002 tread more conformal
than the UIC60 head already at d ~ 20 um (S1002's transverse curvature at the tape circle,
-3.1 1/m, nearly cancels UIC60's 3.3 1/m) and so end the single-point Hertz contact at y = 0.

The shape (W1, W2) is a chosen one, not a measured wear profile: it has the two features of
hollow wear that matter for hunting, a lowered running band and the shoulders on both sides,
which the contact reaches at larger lateral displacements; hollow-worn wheels are known to
raise the equivalent conicity (Sawley and Wu 2005, docs/references.md). Measured worn profiles
can be given as profile files instead (``[wheelset.wJ.left] wheel = "worn.prw"``).

Zero depth returns the unworn data unchanged (the spline of equal data: the contact to the bit).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from railcore.errors import CaseError

#: Defaults of the case-file keys (m): the band's half-width and the shoulders' width. The
#: centred S1002/UIC60 contact runs within +-8 mm of the tape circle for lateral displacements of
#: the wheelset up to about 3 mm (docs/studies.md, "Worn profiles"), so a 12 mm half-width keeps
#: small oscillations on the band's bottom and larger ones reach the shoulders.
DEFAULT_HALF_WIDTH = 0.012
DEFAULT_SHOULDER = 0.010


def smootherstep(t):
    """S(t) = 10 t^3 - 15 t^4 + 6 t^5 on [0, 1], 0 below and 1 above (eq. W2); S, S', S'' continuous."""
    t = np.clip(np.asarray(t, dtype=float), 0.0, 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


def hollow_shape(u, depth: float, half_width: float = DEFAULT_HALF_WIDTH, shoulder: float = DEFAULT_SHOULDER,
                 centre: float = 0.0):
    """The lift d g((|u - c| - a) / b) of the worn tread (eq. W1), m, at profile coordinates ``u`` (m)."""
    t = (np.abs(np.asarray(u, dtype=float) - centre) - half_width) / shoulder
    return depth * (1.0 - smootherstep(t))


def hollowed_wheel(wheel, depth: float, half_width: float = DEFAULT_HALF_WIDTH, shoulder: float = DEFAULT_SHOULDER,
                   centre: float = 0.0, where: str = "hollow_depth"):
    """``wheel`` worn hollow by ``depth`` (eq. W1): a new :class:`railcore.profiles.Profile`.

    Parameters
    ----------
    wheel : railcore.profiles.Profile
        A wheel profile (its own frame: u lateral towards the field side, z up, origin at the
        tape circle).
    depth : float
        d, m (>= 0; 0 returns a profile of the same data).
    half_width, shoulder, centre : float
        a, b, c of eq. (W1), m.
    where : str
        The case-file key named in an error.

    Returns
    -------
    railcore.profiles.Profile
        Same spline method, flange back and source; its name says the wear (``"S1002 hollow
        0.3 mm"``), its digest differs from the unworn one's for d > 0 (the contact tables' cache
        key).

    Raises
    ------
    CaseError
        A wheel that is not a wheel, a negative depth, non-positive widths, or a band and its
        shoulders that do not lie within the profile's data.
    """
    source = wheel.source or wheel.name
    if wheel.kind != "wheel":
        raise CaseError(source, where, f"tread hollowing applies to wheel profiles, got a {wheel.kind} profile")
    for name, value, low in (("hollow_depth", depth, 0.0), ("hollow_half_width", half_width, None),
                             ("hollow_shoulder", shoulder, None)):
        if not math.isfinite(value) or (value < 0.0 if low is not None else value <= 0.0):
            raise CaseError(source, where, f"{name} = {value!r}: expected a finite number "
                            f"{'>= 0' if low is not None else '> 0'} (m)")
    lo, hi = centre - half_width - shoulder, centre + half_width + shoulder
    if lo < wheel.y_min or hi > wheel.y_max or (wheel.flange_back is not None and lo < wheel.flange_tip):
        raise CaseError(source, where, f"the hollow band with its shoulders, u = {lo * 1e3:.1f} .. {hi * 1e3:.1f} mm, "
                        f"must lie on the tread: between the flange tip ({wheel.flange_tip * 1e3:.1f} mm) and the "
                        f"profile's end ({wheel.y_max * 1e3:.1f} mm)")
    z = wheel.z + hollow_shape(wheel.y, depth, half_width, shoulder, centre)
    name = f"{wheel.name} hollow {depth * 1e3:g} mm" if depth > 0 else wheel.name
    return replace(wheel, z=z, name=name)


def hollow_suffix(depth: float, half_width: float, shoulder: float) -> str:
    """What a worn wheel's name carries (``" + hollow(d = 0.3 mm, a = 12 mm, b = 10 mm)"``); ``""`` for d = 0."""
    if depth == 0.0:
        return ""
    return f" + hollow(d = {depth * 1e3:g} mm, a = {half_width * 1e3:g} mm, b = {shoulder * 1e3:g} mm)"


__all__ = ["DEFAULT_HALF_WIDTH", "DEFAULT_SHOULDER", "hollow_shape", "hollow_suffix", "hollowed_wheel", "smootherstep"]
