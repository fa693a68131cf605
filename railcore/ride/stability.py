"""Running stability by EN 14363's criteria (``docs/ride_quality.md``, section "Running stability").

Normal method: the sum of the guiding forces of a wheelset, (Sum Y) = Y_left + Y_right (N,
lateral forces of the wheels on the rails), band-passed to f0 +- 2 Hz around the hunting
frequency f0, its r.m.s. over 100 m of track every 10 m (eq. R5), against

    (Sum Y)_rms,lim = (alpha / 2) (10 kN + 2 Q0 / 3),                                    (R6)

Q0 the static wheel force (N), alpha = 1 for passenger vehicles (0.85 for freight): half the
Prud'homme limit. Simplified method: the bogie frame's lateral acceleration, band-passed the same
way, r.m.s. over 100 m every 10 m, against

    (y_ddot)_rms,lim = (12 - m_b / 5 t) / 2  m/s^2,                                       (R7)

m_b the bogie mass. The windows, the filter and the limits are the ones commonly quoted for
EN 14363:2016; they could not be checked against its text (``docs/ride_quality.md``), and the
filter here (4th-order Butterworth band-pass, applied causally) is a choice.
"""

from __future__ import annotations

import numpy as np

WINDOW = 100.0        #: m, the sliding r.m.s. window
STEP = 10.0           #: m, its step
HALF_BAND = 2.0       #: Hz, half the band-pass width around f0


def band_pass(x, fs: float, f0: float, half_width: float = HALF_BAND, order: int = 4) -> np.ndarray:
    """``x`` (sampled at ``fs`` Hz) band-passed to f0 +- half_width Hz, Butterworth, causal."""
    from scipy import signal

    lo, hi = f0 - half_width, f0 + half_width
    if not (0.0 < lo and hi < 0.5 * fs):
        raise ValueError(f"band {lo:g} .. {hi:g} Hz: expected inside 0 .. fs/2 = {0.5 * fs:g} Hz "
                         f"(f0 > {half_width:g} Hz)")
    sos = signal.butter(order, [lo, hi], btype="bandpass", fs=fs, output="sos")
    return signal.sosfilt(sos, np.asarray(x, float))


def sliding_rms(x, s, window: float = WINDOW, step: float = STEP) -> tuple[np.ndarray, np.ndarray]:
    """R.m.s. of ``x`` over ``window`` m of track every ``step`` m, eq. (R5).

    Parameters
    ----------
    x : array_like (n,)
        The signal, sampled along the run.
    s : array_like (n,)
        Distance travelled at each sample, m (increasing).

    Returns
    -------
    (s_end, rms) : ndarray, ndarray
        The distance at each window's end (m) and the r.m.s. over the window.
    """
    x, s = np.asarray(x, float), np.asarray(s, float)
    if x.shape != s.shape or x.ndim != 1:
        raise ValueError("sliding_rms: x and s must be 1-D and of one length")
    if not np.all(np.diff(s) > 0):
        raise ValueError("sliding_rms: the distance must increase")
    if s[-1] - s[0] < window:
        raise ValueError(f"sliding_rms: a run of {s[-1] - s[0]:g} m is shorter than the {window:g} m window")
    c = np.concatenate([[0.0], np.cumsum(x ** 2)])
    ends = np.arange(s[0] + window, s[-1] + 1e-9 * window, step)
    hi = np.searchsorted(s, ends, side="right")
    lo = np.searchsorted(s, ends - window, side="right")  # the window (end - window, end]
    return ends, np.sqrt((c[hi] - c[lo]) / (hi - lo))


def guiding_force_limit(Q0: float, alpha: float = 1.0) -> float:
    """(Sum Y)_rms,lim of eq. (R6), N, from the static wheel force Q0 (N)."""
    if not Q0 > 0.0 or not 0.0 < alpha <= 1.0:
        raise ValueError(f"guiding force limit: got Q0 = {Q0!r} N, alpha = {alpha!r}; expected Q0 > 0, 0 < alpha <= 1")
    return 0.5 * alpha * (10e3 + 2.0 * Q0 / 3.0)


def bogie_acceleration_limit(m_b: float) -> float:
    """(y_ddot)_rms,lim of eq. (R7), m/s^2, from the bogie mass m_b (kg)."""
    if not m_b > 0.0:
        raise ValueError(f"bogie acceleration limit: got m_b = {m_b!r} kg, expected > 0")
    return 0.5 * (12.0 - m_b / 5000.0)


__all__ = ["HALF_BAND", "STEP", "WINDOW", "band_pass", "bogie_acceleration_limit", "guiding_force_limit",
           "sliding_rms"]
