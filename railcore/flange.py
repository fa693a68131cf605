"""Flange contact as a dead-band spring, for the conical (knife-edge) wheelset model.

Lateral force of the rails on the wheelset (N) at lateral displacement y (m), flange clearance
delta (m, > 0) and flange (rail lateral) stiffness k_f (N/m, > 0):

    F(y) = -k_f (y - delta)     y >  delta
    F(y) = 0                    |y| <= delta
    F(y) = -k_f (y + delta)     y < -delta

i.e. ``F = -k_f [ramp(y - delta) - ramp(-y - delta)]`` with ``ramp(x) = max(x, 0)``; the
derivative is ``dF/dy = -k_f`` outside the clearance, 0 inside.  This is the flange model of the
Cooperrider bogie; the values of ``docs/references.md``, Cooperrider flange (clearance 9.1 mm,
stiffness 14.6e6 N/m, Kaas-Petersen's reconstruction, unverified) are provided as
:data:`COOPERRIDER_FLANGE_CLEARANCE` and :data:`COOPERRIDER_FLANGE_STIFFNESS`.

Smoothing (optional, never implicit)
------------------------------------
With ``smoothing_width = w > 0`` each corner of the ramp is replaced by a quadratic blend over
``|x| < w/2`` (``x = |y| - delta``):

    ramp_w(x) = 0                  x <= -w/2
              = (x + w/2)^2 / (2w)  |x| < w/2
              = x                  x >= w/2

so F is C1 (dF/dy continuous, linear in the blend), identical to the sharp law outside
``||y| - delta| < w/2``, and differs from it by at most ``k_f w / 8`` (at ``|y| = delta``).  The
force starts at ``|y| = delta - w/2``: the smoothed spring touches *earlier* than the sharp one.
``w`` must satisfy ``0 <= w <= 2 delta`` (the blends of the two flanges must not overlap).
With ``w = 0`` (the default) the law is the sharp dead band.

Complex-step safety: branches are selected on Re(y); each branch is a polynomial, so a complex
step gives the exact derivative except exactly at a branch point of the sharp law (|y| = delta),
where the sharp law is not differentiable (the smoothed law is C1 everywhere; its curvature jumps at
the ends of the blends, which a complex step does not see).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "COOPERRIDER_FLANGE_CLEARANCE",
    "COOPERRIDER_FLANGE_STIFFNESS",
    "FlangeContact",
    "flange_force",
    "flange_force_derivative",
]

#: Cooperrider bogie flange clearance [m] (docs/references.md, Cooperrider flange; unverified).
COOPERRIDER_FLANGE_CLEARANCE = 9.1e-3
#: Cooperrider bogie flange stiffness [N/m] (docs/references.md, Cooperrider flange; unverified).
COOPERRIDER_FLANGE_STIFFNESS = 14.6e6


def _check(clearance, stiffness, smoothing_width) -> tuple[float, float, float]:
    vals = []
    for name, v, unit in (("clearance", clearance, "m"), ("stiffness", stiffness, "N/m")):
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"flange {name} must be a real number > 0 [{unit}], got {v!r}") from None
        if not (math.isfinite(f) and f > 0.0):
            raise ValueError(f"flange {name} must be finite and > 0 [{unit}], got {f!r}")
        vals.append(f)
    try:
        w = float(smoothing_width)
    except (TypeError, ValueError):
        raise ValueError(f"smoothing_width must be a real number >= 0 [m], got {smoothing_width!r}") from None
    if not (math.isfinite(w) and 0.0 <= w <= 2.0 * vals[0]):
        raise ValueError(f"smoothing_width must be finite with 0 <= w <= 2 * clearance "
                         f"({2 * vals[0]!r} m), got {w!r}")
    return vals[0], vals[1], w


def _ramp(x, w):
    """ramp_w(x) and its derivative (element-wise; Re(x) selects the branch)."""
    x = np.asarray(x)
    xr = np.real(x)
    zero = np.zeros_like(x)
    if w == 0.0:
        r = np.where(xr > 0.0, x, zero)
        d = np.where(xr > 0.0, 1.0 + zero, zero)
        return r, d
    h = 0.5 * w
    with np.errstate(over="ignore", invalid="ignore"):  # the blend is unused where it overflows
        blend = (x + h) ** 2 / (2.0 * w)
        dblend = (x + h) / w
    r = np.where(xr <= -h, zero, np.where(xr >= h, x, blend))
    d = np.where(xr <= -h, zero, np.where(xr >= h, 1.0 + zero, dblend))
    return r, d


def _scalar(a):
    a = np.asarray(a)
    return a[()] if a.ndim == 0 else a


def flange_force(y, clearance: float = COOPERRIDER_FLANGE_CLEARANCE,
                 stiffness: float = COOPERRIDER_FLANGE_STIFFNESS, smoothing_width: float = 0.0):
    """Lateral flange force on the wheelset [N] at displacement ``y`` [m] (float, complex, array)."""
    d, k, w = _check(clearance, stiffness, smoothing_width)
    y = np.asarray(y)
    rp, _ = _ramp(y - d, w)
    rm, _ = _ramp(-y - d, w)
    return _scalar(-k * (rp - rm))


def flange_force_derivative(y, clearance: float = COOPERRIDER_FLANGE_CLEARANCE,
                            stiffness: float = COOPERRIDER_FLANGE_STIFFNESS,
                            smoothing_width: float = 0.0):
    """dF/dy [N/m] of :func:`flange_force` (for the sharp law: -k_f outside the clearance, 0 inside,
    and 0 exactly at |y| = delta, the one-sided value from inside)."""
    d, k, w = _check(clearance, stiffness, smoothing_width)
    y = np.asarray(y)
    _, dp = _ramp(y - d, w)
    _, dm = _ramp(-y - d, w)
    return _scalar(-k * (dp + dm))


@dataclass(frozen=True)
class FlangeContact:
    """Dead-band flange spring: ``clearance`` delta [m], ``stiffness`` k_f [N/m],
    ``smoothing_width`` w [m] (0: sharp).  Validated on construction."""

    clearance: float = COOPERRIDER_FLANGE_CLEARANCE
    stiffness: float = COOPERRIDER_FLANGE_STIFFNESS
    smoothing_width: float = 0.0

    def __post_init__(self):
        _check(self.clearance, self.stiffness, self.smoothing_width)

    def force(self, y):
        """Lateral force [N] at ``y`` [m]."""
        return flange_force(y, self.clearance, self.stiffness, self.smoothing_width)

    def derivative(self, y):
        """dF/dy [N/m] at ``y`` [m]."""
        return flange_force_derivative(y, self.clearance, self.stiffness, self.smoothing_width)

    @property
    def max_smoothing_error(self) -> float:
        """Largest |F_smoothed - F_sharp| [N]: k_f w / 8 (at |y| = delta)."""
        return self.stiffness * self.smoothing_width / 8.0
