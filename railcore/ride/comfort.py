"""Ride comfort from floor accelerations: EN 12299's mean comfort N_MV and continuous comfort,
and Sperling's ride index Wz (``docs/ride_quality.md``, section "Comfort").

EN 12299, standard (simplified) method, eq. (R3):

    N_MV = 6 sqrt( (a_XP95^Wd)^2 + (a_YP95^Wd)^2 + (a_ZP95^Wb)^2 ),

a_iP95^W the 95th percentile of the r.m.s. values of the W-weighted acceleration over
consecutive, non-overlapping 5 s blocks (m/s^2). The continuous comfort C_C(t) is the r.m.s. of
the weighted acceleration over the 5 s before t (m/s^2, no factor).

Sperling, eq. (R4): over each 5 s block, the one-sided PSD G(f) of the acceleration (m^2/s^4/Hz),

    Wz = ( 2 integral (100 B(f))^2 G(f) df )^0.15,

100 converting to cm/s^2 and 2 the squared ratio of a harmonic's peak to its r.m.s.: for one
harmonic of peak b (cm/s^2) at f it is (b B(f))^0.3, the classical 0.896 (b^3 F(f) / f)^0.1
with Sperling's frequency factor F.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railcore.ride.weighting import sperling_weight, weight

#: EN 12299 block length, s.
BLOCK = 5.0
#: EN 12299's comfort scale for N_MV (upper bounds, labels): as commonly quoted for EN 12299 /
#: UIC 513; not checked against the standard's text (docs/ride_quality.md).
COMFORT_SCALE = ((1.0, "very comfortable"), (2.0, "comfortable"), (4.0, "medium"), (5.0, "uncomfortable"),
                 (float("inf"), "very uncomfortable"))


def _blocks(x: np.ndarray, fs: float, block: float) -> np.ndarray:
    n = int(round(block * fs))
    if n < 2 or x.size < n:
        raise ValueError(f"signal of {x.size / fs:g} s: expected at least one {block:g} s block at {fs:g} Hz")
    m = x.size // n
    return x[: m * n].reshape(m, n)


def block_rms(a, fs: float, block: float = BLOCK) -> np.ndarray:
    """R.m.s. of consecutive, non-overlapping blocks of ``block`` s (a trailing part is left out)."""
    return np.sqrt(np.mean(_blocks(np.asarray(a, float), fs, block) ** 2, axis=1))


def continuous_comfort(a_w, fs: float, step: float = 1.0, block: float = BLOCK) -> tuple[np.ndarray, np.ndarray]:
    """C_C(t): the r.m.s. of the weighted acceleration ``a_w`` over the ``block`` s before t, every
    ``step`` s; returns (t in s, C_C in m/s^2)."""
    a_w = np.asarray(a_w, float)
    n, k = int(round(block * fs)), int(round(step * fs))
    if not (n >= 2 and k >= 1 and a_w.size >= n):
        raise ValueError(f"continuous comfort: a {a_w.size / fs:g} s signal at {fs:g} Hz needs >= {block:g} s "
                         f"and a step of >= 1 sample")
    c = np.concatenate([[0.0], np.cumsum(a_w ** 2)])
    ends = np.arange(n, a_w.size + 1, k)
    return ends / fs, np.sqrt((c[ends] - c[ends - n]) / n)


@dataclass(frozen=True)
class ComfortResult:
    """EN 12299 mean comfort at one floor point.

    Attributes
    ----------
    N_MV : float
        Mean comfort index, eq. (R3).
    a95 : tuple of float
        (a_XP95^Wd, a_YP95^Wd, a_ZP95^Wb), m/s^2.
    rms : tuple of float
        Weighted r.m.s. over the whole record (x, y, z), m/s^2.
    blocks : int
        Number of 5 s blocks.
    vertical_weighting : str
        "Wb" (ISO 2631-4 / ISO 8041) or "Wb_env12299".
    """

    N_MV: float
    a95: tuple[float, float, float]
    rms: tuple[float, float, float]
    blocks: int
    vertical_weighting: str

    @property
    def scale(self) -> str:
        """The comfort scale's word for N_MV."""
        return comfort_label(self.N_MV)


def comfort_label(N: float) -> str:
    """The word of :data:`COMFORT_SCALE` for a comfort index N."""
    return next(label for upper, label in COMFORT_SCALE if N < upper)


def mean_comfort(ax, ay, az, fs: float, *, vertical: str = "Wb", block: float = BLOCK) -> ComfortResult:
    """N_MV, eq. (R3), from floor accelerations (m/s^2, vehicle axes, no gravity) at ``fs`` Hz.

    The 95th percentile is numpy's (linear interpolation between order statistics) over the
    blocks of the whole record.
    """
    if vertical not in ("Wb", "Wb_env12299"):
        raise ValueError(f"vertical weighting: got {vertical!r}, expected 'Wb' or 'Wb_env12299'")
    weighted = [weight(ax, fs, "Wd"), weight(ay, fs, "Wd"), weight(az, fs, vertical)]
    per_block = [block_rms(w, fs, block) for w in weighted]
    a95 = tuple(float(np.percentile(b, 95)) for b in per_block)
    rms = tuple(float(np.sqrt(np.mean(w ** 2))) for w in weighted)
    return ComfortResult(6.0 * float(np.sqrt(sum(a ** 2 for a in a95))), a95, rms, per_block[0].size, vertical)


def sperling_index(a, fs: float, direction: str = "vertical", block: float = BLOCK) -> np.ndarray:
    """Wz of each ``block`` s of the acceleration ``a`` (m/s^2), eq. (R4): the block's one-sided
    periodogram (rectangular window, mean removed, resolution 1 / block Hz) weighted by B(f)."""
    blocks = _blocks(np.asarray(a, float), fs, block)
    blocks = blocks - blocks.mean(axis=1, keepdims=True)
    n = blocks.shape[1]
    X = np.fft.rfft(blocks, axis=1)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    G = 2.0 * np.abs(X) ** 2 / (fs * n)   # one-sided PSD, m^2/s^4/Hz
    G[:, 0] /= 2.0
    if n % 2 == 0:
        G[:, -1] /= 2.0
    df = fs / n
    return (2.0 * np.sum((100.0 * sperling_weight(f, direction)) ** 2 * G, axis=1) * df) ** 0.15


__all__ = ["BLOCK", "COMFORT_SCALE", "ComfortResult", "block_rms", "comfort_label", "continuous_comfort",
           "mean_comfort", "sperling_index"]
