"""Frequency weightings of whole-body vibration (ISO 2631-1, ISO 8041), and Sperling's
(``docs/ride_quality.md``, section "Weightings").

Each weighting W is the product of a band limit, a transition and an upward step, eq. (R1):

    H(s) = K H_h(s) H_l(s) H_t(s) H_s(s),
    H_h = s^2 / (s^2 + w1 s / Q1 + w1^2),           H_l = w2^2 / (s^2 + w2 s / Q2 + w2^2),
    H_t = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2),
    H_s = (s^2 + w5 s / Q5 + w5^2) / (s^2 + w6 s / Q6 + w6^2),

w_i = 2 pi f_i, Q1 = Q2 = 1 / sqrt 2, with the parameters of ISO 8041:2005 Table 4 (=
ISO 8041-1:2017) in :data:`WEIGHTINGS`; f3 = inf drops the numerator of H_t, no f5 drops H_s.
``Wb`` is ISO 2631-4's (the same filter). ``Wb_env12299`` is the vertical weighting several open
implementations of ENV/EN 12299 use (Q4 0.63, Q5 = Q6 0.8; their K 0.4 multiplies the step in
the form K (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2), which is this form with
K (f6/f5)^2 = 1.024): which of the two EN 12299 prints could not be checked, so both are here and
the ride commands say which they use (``docs/ride_quality.md``).

Sperling's weighting of the ride index, eq. (R2), f in Hz:

    B_z(f) = 0.588 sqrt((1.911 f^2 + (0.25 f^2)^2) / ((1 - 0.277 f^2)^2 + (1.563 f - 0.0368 f^3)^2)),
    B_y(f) = 1.25 B_z(f).

Signals are weighted causally by the bilinear transform of (R1) (:func:`weighting_sos`): a
zero-phase (forward-backward) filter would square the gain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Weighting:
    """Parameters of one weighting, eq. (R1): corner frequencies in Hz, quality factors, gain K.
    ``f3 = inf`` or ``f5 = None`` leave out the transition's zero or the upward step."""

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    Q4: float
    f5: float | None = None
    Q5: float | None = None
    f6: float | None = None
    Q6: float | None = None
    K: float = 1.0


_INF = math.inf
#: ISO 8041:2005 Table 4 (ISO 8041-1:2017), and the ENV/EN 12299 variant of Wb (module docstring).
WEIGHTINGS = {
    "Wb": Weighting("Wb", 0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024),
    "Wc": Weighting("Wc", 0.4, 100.0, 8.0, 8.0, 0.63),
    "Wd": Weighting("Wd", 0.4, 100.0, 2.0, 2.0, 0.63),
    "We": Weighting("We", 0.4, 100.0, 1.0, 1.0, 0.63),
    "Wj": Weighting("Wj", 0.4, 100.0, _INF, _INF, 1.0, 3.75, 0.91, 5.32, 0.91),
    "Wk": Weighting("Wk", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wb_env12299": Weighting("Wb_env12299", 0.4, 100.0, 16.0, 16.0, 0.63, 2.5, 0.8, 4.0, 0.8, 0.4 * (4.0 / 2.5) ** 2),
}
_Q12 = 1.0 / math.sqrt(2.0)


def weighting(name: str) -> Weighting:
    """The weighting called ``name`` (a key of :data:`WEIGHTINGS`)."""
    try:
        return WEIGHTINGS[name]
    except KeyError:
        raise ValueError(f"weighting: got {name!r}, expected one of {', '.join(WEIGHTINGS)}") from None


def analog_polynomials(w: Weighting) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of H(s), eq. (R1), in powers of s (highest first; s in rad/s)."""
    w1, w2, w4 = (2 * math.pi * f for f in (w.f1, w.f2, w.f4))
    num, den = np.array([w.K]), np.array([1.0])
    num, den = np.polymul(num, [1.0, 0.0, 0.0]), np.polymul(den, [1.0, w1 / _Q12, w1 ** 2])  # H_h
    num, den = np.polymul(num, [w2 ** 2]), np.polymul(den, [1.0, w2 / _Q12, w2 ** 2])        # H_l
    if math.isfinite(w.f4):                                                                   # H_t
        zero = [1.0] if not math.isfinite(w.f3) else [1.0 / (2 * math.pi * w.f3), 1.0]
        num, den = np.polymul(num, zero), np.polymul(den, [1.0 / w4 ** 2, 1.0 / (w.Q4 * w4), 1.0])
    if w.f5 is not None:                                                                      # H_s
        w5, w6 = 2 * math.pi * w.f5, 2 * math.pi * w.f6
        num, den = np.polymul(num, [1.0, w5 / w.Q5, w5 ** 2]), np.polymul(den, [1.0, w6 / w.Q6, w6 ** 2])
    return num, den


def gain(name: str, f) -> np.ndarray:
    """|H(j 2 pi f)| of weighting ``name``, eq. (R1); f in Hz."""
    num, den = analog_polynomials(weighting(name))
    s = 2j * math.pi * np.asarray(f, dtype=float)
    return np.abs(np.polyval(num, s) / np.polyval(den, s))


#: Lowest sampling rate for the digital weightings, Hz: the bilinear transform maps the analog
#: frequency f to (fs / pi) atan(pi f / fs); at 400 Hz the 16 Hz corner moves by 0.5 %, and the
#: band limit at 100 Hz (far above any vehicle-body response) to 80 Hz.
MIN_SAMPLING_RATE = 400.0


def weighting_sos(name: str, fs: float) -> np.ndarray:
    """Second-order sections of the digital weighting at sampling rate ``fs`` (Hz): the bilinear
    transform of eq. (R1), no prewarping."""
    from scipy import signal

    if not fs >= MIN_SAMPLING_RATE:
        raise ValueError(f"sampling rate: got {fs!r} Hz, expected >= {MIN_SAMPLING_RATE:g} Hz for the weighting "
                         f"filters (resample the signal, or record at a finer output period)")
    num, den = analog_polynomials(weighting(name))
    z, p, k = signal.tf2zpk(num, den)
    zd, pd, kd = signal.bilinear_zpk(z, p, k, fs)
    return signal.zpk2sos(zd, pd, kd)


def weight(a, fs: float, name: str) -> np.ndarray:
    """The signal ``a`` (m/s^2, sampled at ``fs`` Hz) weighted by ``name``, causally."""
    from scipy import signal

    return signal.sosfilt(weighting_sos(name, fs), np.asarray(a, dtype=float))


def sperling_weight(f, direction: str = "vertical") -> np.ndarray:
    """Sperling's B(f), eq. (R2); ``direction`` "vertical" or "lateral"; f in Hz."""
    if direction not in ("vertical", "lateral"):
        raise ValueError(f"Sperling direction: got {direction!r}, expected 'vertical' or 'lateral'")
    f = np.asarray(f, dtype=float)
    Bz = 0.588 * np.sqrt((1.911 * f ** 2 + (0.25 * f ** 2) ** 2)
                         / ((1.0 - 0.277 * f ** 2) ** 2 + (1.563 * f - 0.0368 * f ** 3) ** 2))
    return Bz * (1.25 if direction == "lateral" else 1.0)


__all__ = ["MIN_SAMPLING_RATE", "WEIGHTINGS", "Weighting", "analog_polynomials", "gain", "sperling_weight",
           "weight", "weighting", "weighting_sos"]
