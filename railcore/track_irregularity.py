"""Track irregularities: the standard spectra and reproducible realizations along the track
(``docs/track_irregularities.md``).

Four channels, functions of the distance s along the track (m):

* ``alignment``: lateral displacement of the track centre line, m (+y to the left);
* ``level``: vertical displacement of the track centre line, m (+z up);
* ``cross_level``: roll angle of the track, rad (+ left rail up);
* ``gauge``: change of the distance between the rails, m (+ wider).

Spectra are one-sided power spectral densities in the spatial angular frequency Omega (rad/m),
S(Omega) in m^2/(rad/m) (rad^2/(rad/m) for the cross level), so that the variance over a band is
the integral of S dOmega over it (eq. T1). In cycles per metre, n = Omega / 2 pi and
S_n(n) = 2 pi S(Omega).

The German high-speed spectra (ERRI B176 "low" and "high" disturbance), eq. (T2):

    S_a(Omega) = A_a Omega_c^2 / ((Omega^2 + Omega_r^2) (Omega^2 + Omega_c^2))
    S_v(Omega) = A_v Omega_c^2 / ((Omega^2 + Omega_r^2) (Omega^2 + Omega_c^2))
    S_c(Omega) = (A_v / b^2) Omega_c^2 Omega^2 / ((Omega^2 + Omega_r^2) (Omega^2 + Omega_c^2) (Omega^2 + Omega_s^2))
    S_g(Omega) = A_g Omega_c^2 Omega^2 / ((Omega^2 + Omega_r^2) (Omega^2 + Omega_c^2) (Omega^2 + Omega_s^2))

with Omega_c = 0.8246, Omega_r = 0.0206, Omega_s = 0.438 rad/m, b = 0.75 m (half the distance of
the rails' contact points: S_c is the spectrum of the roll angle) and A_a, A_v, A_g of
:data:`GERMAN_LEVELS`. The FRA (US) spectra of track classes 1 to 6, eq. (T3):

    S_v(Omega) = k A_v Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2)),   k = 0.25, Omega_c = 0.8245 rad/m,
    S_a(Omega) = k A_a Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2)),

A_v, A_a of :data:`FRA_CLASSES` (cm^2 rad/m). The sources and what of them is unverified are in
``docs/track_irregularities.md`` and ``docs/references.md``; FRA cross level and gauge are not
offered (their forms could not be checked).

A realization is the sum of harmonics with the spectrum's amplitudes and random phases, eq. (T4),

    u(s) = sum_k sqrt(2 S(Omega_k) dOmega) cos(Omega_k s + phi_k),   Omega_k = k dOmega,
    dOmega = 2 pi / L,  2 pi / lambda_max <= Omega_k <= 2 pi / lambda_min,

evaluated by one inverse real FFT on the grid s = 0, ds, ..., L - ds: periodic over the length L,
its variance exactly the sum of (T1)'s rectangle rule over the band. The phases come from
``numpy.random.default_rng(seed)``, one stream per channel in :data:`CHANNELS` order: the same
seed gives the same track on every machine.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railcore.errors import CaseError

CHANNELS = ("alignment", "level", "cross_level", "gauge")
#: Units of the channels inside railhunt.
CHANNEL_UNITS = {"alignment": "m", "level": "m", "cross_level": "rad", "gauge": "m"}

#: German spectra, eq. (T2): Omega_c, Omega_r, Omega_s (rad/m) and b (m).
GERMAN_OMEGA_C, GERMAN_OMEGA_R, GERMAN_OMEGA_S, GERMAN_B = 0.8246, 0.0206, 0.438, 0.75
#: German spectra, eq. (T2): A_a, A_v, A_g (m rad) per disturbance level.
GERMAN_LEVELS = {"low": (2.119e-7, 4.032e-7, 5.32e-8), "high": (6.125e-7, 1.080e-6, 1.032e-7)}

#: FRA spectra, eq. (T3): k and Omega_c (rad/m).
FRA_K, FRA_OMEGA_C = 0.25, 0.8245
#: FRA spectra, eq. (T3): (A_v, A_a) in cm^2 rad/m per track class. A_v is from two independent
#: sources; A_a is the commonly quoted set, not verified against the FRA report.
FRA_CLASSES = {1: (1.2107, 3.3634), 2: (1.0181, 1.2107), 3: (0.6816, 0.4128), 4: (0.5376, 0.3027),
               5: (0.2095, 0.0762), 6: (0.0339, 0.0339)}
_CM2 = 1e-4

#: Default wavelength band of a realization, m: the band of vehicle-dynamics interest (shorter
#: wavelengths excite the wheel-rail contact rather than the suspension, longer ones are below
#: the lowest body mode at running speeds).
DEFAULT_BAND = (3.0, 70.0)


def _check_omega(Omega) -> np.ndarray:
    Omega = np.asarray(Omega, dtype=float)
    if np.any(~np.isfinite(Omega)) or np.any(Omega <= 0.0):
        raise ValueError("Omega: expected finite spatial frequencies > 0 rad/m")
    return Omega


@dataclass(frozen=True)
class IrregularitySpectrum:
    """A standard track-irregularity spectrum (the PSDs of its channels).

    Attributes
    ----------
    name : str
        E.g. ``"german_low"``, ``"fra_4"``.
    channels : tuple of str
        The channels it defines (a subset of :data:`CHANNELS`).
    """

    name: str
    channels: tuple[str, ...]
    _psd: dict = field(repr=False, compare=False, default_factory=dict)

    def psd(self, channel: str, Omega) -> np.ndarray:
        """S(Omega), m^2/(rad/m) (rad^2/(rad/m) for the cross level), one-sided; Omega in rad/m."""
        if channel not in self.channels:
            raise ValueError(f"spectrum {self.name!r}: channel {channel!r} is not defined; it has "
                             f"{', '.join(self.channels)}")
        return self._psd[channel](_check_omega(Omega))

    def variance(self, channel: str, band=DEFAULT_BAND, n: int = 20001) -> float:
        """Integral of S over the wavelength band (lambda_min, lambda_max) in m, eq. (T1), by
        Simpson's rule on a logarithmic grid (m^2 or rad^2)."""
        from scipy.integrate import simpson

        lo, hi = _band_omegas(band)
        u = np.linspace(math.log(lo), math.log(hi), n)
        Omega = np.exp(u)
        return float(simpson(self.psd(channel, Omega) * Omega, x=u))


def german_spectrum(level: str) -> IrregularitySpectrum:
    """The German high-speed spectrum of disturbance ``level`` ("low" or "high"), eq. (T2)."""
    if level not in GERMAN_LEVELS:
        raise ValueError(f"German spectrum level: got {level!r}, expected 'low' or 'high'")
    A_a, A_v, A_g = GERMAN_LEVELS[level]
    wc2, wr2, ws2 = GERMAN_OMEGA_C ** 2, GERMAN_OMEGA_R ** 2, GERMAN_OMEGA_S ** 2

    def base(W):
        return wc2 / ((W ** 2 + wr2) * (W ** 2 + wc2))

    psd = {"alignment": lambda W: A_a * base(W), "level": lambda W: A_v * base(W),
           "cross_level": lambda W: A_v / GERMAN_B ** 2 * base(W) * W ** 2 / (W ** 2 + ws2),
           "gauge": lambda W: A_g * base(W) * W ** 2 / (W ** 2 + ws2)}
    return IrregularitySpectrum(f"german_{level}", CHANNELS, psd)


def fra_spectrum(track_class: int) -> IrregularitySpectrum:
    """The FRA spectrum of ``track_class`` 1 .. 6 (alignment and level), eq. (T3)."""
    if track_class not in FRA_CLASSES:
        raise ValueError(f"FRA track class: got {track_class!r}, expected an integer 1 .. 6")
    A_v, A_a = (a * _CM2 for a in FRA_CLASSES[track_class])
    wc2 = FRA_OMEGA_C ** 2

    def base(W):
        return FRA_K * wc2 / (W ** 2 * (W ** 2 + wc2))

    psd = {"alignment": lambda W: A_a * base(W), "level": lambda W: A_v * base(W)}
    return IrregularitySpectrum(f"fra_{track_class}", ("alignment", "level"), psd)


#: The spectra by the names ``railhunt`` accepts.
SPECTRA = ("german_low", "german_high", *(f"fra_{k}" for k in FRA_CLASSES))


def spectrum(name: str) -> IrregularitySpectrum:
    """The spectrum called ``name`` (one of :data:`SPECTRA`)."""
    if name.startswith("german_"):
        if name[7:] in GERMAN_LEVELS:
            return german_spectrum(name[7:])
    elif name.startswith("fra_") and name[4:].isdigit() and int(name[4:]) in FRA_CLASSES:
        return fra_spectrum(int(name[4:]))
    raise ValueError(f"track spectrum: got {name!r}, expected one of {', '.join(SPECTRA)}")


def _band_omegas(band) -> tuple[float, float]:
    lam_min, lam_max = (float(b) for b in band)
    if not (0.0 < lam_min < lam_max and math.isfinite(lam_max)):
        raise ValueError(f"wavelength band: got {band!r}, expected 0 < lambda_min < lambda_max (m)")
    return 2.0 * math.pi / lam_max, 2.0 * math.pi / lam_min


@dataclass(frozen=True)
class TrackIrregularity:
    """Irregularities on an even grid of distance along the track.

    Attributes
    ----------
    s : ndarray (n,)
        Distance along the track, m, from 0 in steps of ``ds``.
    values : dict of str to ndarray (n,)
        Per channel (m, or rad for the cross level); a channel not given is zero.
    source : str
        Where it comes from: the spectrum, band and seed, or the file.
    periodic : bool
        True for a realization (periodic over its length ``len(s) * ds``).
    """

    s: np.ndarray
    values: dict
    source: str
    periodic: bool = False

    @property
    def ds(self) -> float:
        """Grid step, m."""
        return float(self.s[1] - self.s[0])

    @property
    def length(self) -> float:
        """Length covered, m (the period of a realization)."""
        return float(self.s[-1] - self.s[0]) + (self.ds if self.periodic else 0.0)

    def channel(self, name: str) -> np.ndarray:
        """The samples of one channel (zeros when it was not given)."""
        if name not in CHANNELS:
            raise ValueError(f"track channel: got {name!r}, expected one of {', '.join(CHANNELS)}")
        return self.values.get(name, np.zeros_like(self.s))

    def rms(self, name: str) -> float:
        """Root mean square of one channel over the grid (m or rad)."""
        return float(np.sqrt(np.mean(self.channel(name) ** 2)))


def _grid(length: float, band, ds):
    lo, hi = _band_omegas(band)
    if not (length > 0.0 and math.isfinite(length)):
        raise ValueError(f"track length: got {length!r}, expected > 0 m")
    ds = band[0] / 20.0 if ds is None else float(ds)
    if not 0.0 < ds <= band[0] / 4.0:
        raise ValueError(f"ds: got {ds!r} m, expected 0 < ds <= lambda_min / 4 = {band[0] / 4.0:g} m")
    if length < band[1]:
        raise ValueError(f"track length {length:g} m is shorter than the longest wavelength of the band, "
                         f"{band[1]:g} m")
    n = int(round(length / ds))
    return n, length / n, lo, hi


def _harmonics(spec, length, band, ds, seed, channels):
    """Grid size and step, the harmonics' Omega_k (rad/m) and, per channel of :data:`CHANNELS`,
    the amplitudes a_k and phases phi_k of (T4) (None for a channel not realized)."""
    n, ds, lo, hi = _grid(length, band, ds)
    dOmega = 2.0 * math.pi / length
    k = np.arange(n // 2 + 1)
    Omega = k * dOmega
    keep = (Omega >= lo * (1 - 1e-12)) & (Omega <= hi * (1 + 1e-12))
    channels = spec.channels if channels is None else tuple(channels)
    amplitudes, phases = [], []
    for index, name in enumerate(CHANNELS):
        rng = np.random.default_rng([seed, index])  # one stream per channel: adding one keeps the others
        phi = rng.uniform(0.0, 2.0 * math.pi, size=k.size)
        if name not in channels:
            amplitudes.append(None)
            phases.append(None)
            continue
        amp = np.zeros(k.size)
        amp[keep] = np.sqrt(2.0 * spec.psd(name, Omega[keep]) * dOmega)
        amplitudes.append(amp)
        phases.append(phi)
    return n, ds, Omega, amplitudes, phases


def _irfft_sum(amp, phases, n):
    # irfft(X)[j] = (1/n) sum_k c_k X_k e^{i 2 pi k j / n}: X_k = n a_k e^{i phi_k} / 2 for 0 < k < n/2
    return np.fft.irfft(0.5 * n * amp * np.exp(1j * phases), n)


def harmonics(spec: IrregularitySpectrum, length: float, channel: str, *, band=DEFAULT_BAND,
              ds: float | None = None, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The harmonics of one channel of :func:`realize`'s realization (same arguments), eq. (T4).

    Returns
    -------
    Omega, amplitude, phase : ndarray
        Omega_k (rad/m), a_k (m or rad; zero outside the band) and phi_k (rad), so that the
        realization is sum_k a_k cos(Omega_k s + phi_k) (an exact, grid-free twin of its samples).
    """
    if channel not in spec.channels:
        raise ValueError(f"spectrum {spec.name!r}: channel {channel!r} is not defined; it has "
                         f"{', '.join(spec.channels)}")
    _, _, Omega, amplitudes, phases = _harmonics(spec, length, band, ds, seed, (channel,))
    i = CHANNELS.index(channel)
    return Omega, amplitudes[i], phases[i]


def realize(spec: IrregularitySpectrum, length: float, *, band=DEFAULT_BAND, ds: float | None = None,
            seed: int = 0, channels=None) -> TrackIrregularity:
    """A realization of ``spec`` over ``length`` m, eq. (T4).

    Parameters
    ----------
    spec : IrregularitySpectrum
    length : float
        Track length, m (the realization is periodic over it).
    band : (float, float)
        Wavelengths (lambda_min, lambda_max) kept, m (default :data:`DEFAULT_BAND`).
    ds : float, optional
        Grid step, m (default lambda_min / 20: 20 points per shortest wavelength).
    seed : int
        Seed of the phases.
    channels : sequence of str, optional
        The channels to realize (default all of the spectrum's).

    Returns
    -------
    TrackIrregularity
    """
    n, ds, Omega, amplitudes, phases = _harmonics(spec, length, band, ds, seed, channels)
    values = {name: _irfft_sum(a, p, n) for name, (a, p) in zip(CHANNELS, zip(amplitudes, phases)) if a is not None}
    s = np.arange(n) * ds
    return TrackIrregularity(s, values, f"{spec.name}, wavelengths {band[0]:g}..{band[1]:g} m, seed {seed}",
                             periodic=True)


_UNIT_SCALE = {"m": 1.0, "mm": 1e-3, "rad": 1.0, "mrad": 1e-3}


def read_irregularity_csv(path) -> TrackIrregularity:
    """Measured irregularities from a CSV file.

    The header names the distance and each channel with its unit, ``<name>_<unit>``:
    ``distance_m`` first, then any of ``alignment_mm``, ``level_mm``, ``gauge_mm`` (or ``_m``) and
    ``cross_level_mrad`` (or ``_rad``). Distances must increase in even steps (to 1e-6 of the step).

    Raises
    ------
    railcore.errors.CaseError
        Naming the file, the column or row, and what is allowed.
    """
    path = Path(path)
    src = str(path)
    try:
        with path.open(newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    except OSError as exc:
        raise CaseError(src, "", f"cannot read the track file: {exc.strerror or exc}") from None
    if len(rows) < 3:
        raise CaseError(src, "", "expected a header and at least two rows")
    header = [h.strip() for h in rows[0]]
    if header[0] not in ("distance_m", "distance_km"):
        raise CaseError(src, header[0], "the first column must be the distance, 'distance_m' (or 'distance_km')")
    columns = []
    for h in header[1:]:
        name, _, unit = h.rpartition("_")
        allowed = ("rad", "mrad") if name == "cross_level" else ("m", "mm")
        if name not in CHANNELS or unit not in allowed:
            raise CaseError(src, h, f"expected a channel of {', '.join(CHANNELS)} with its unit "
                                    f"('_m' or '_mm'; the cross level, a roll angle: '_rad' or '_mrad')")
        columns.append((name, _UNIT_SCALE[unit]))
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:]])
    except ValueError:
        bad = next(i for i, r in enumerate(rows[1:], start=2) if not _all_float(r))
        raise CaseError(src, f"row {bad}", "expected numbers in every column") from None
    if data.shape[1] != len(header):
        raise CaseError(src, "", f"expected {len(header)} columns in every row")
    if not np.all(np.isfinite(data)):
        raise CaseError(src, "", "every value must be finite")
    s = data[:, 0] * (1e3 if header[0] == "distance_km" else 1.0)
    step = np.diff(s)
    if not (np.all(step > 0) and np.ptp(step) <= 1e-6 * step[0]):
        raise CaseError(src, header[0], "distances must increase in even steps")
    values = {name: data[:, i + 1] * scale for i, (name, scale) in enumerate(columns)}
    return TrackIrregularity(s - s[0], values, f"file {path.name}")


def _all_float(row) -> bool:
    try:
        [float(x) for x in row]
        return True
    except ValueError:
        return False


__all__ = ["CHANNELS", "CHANNEL_UNITS", "DEFAULT_BAND", "FRA_CLASSES", "GERMAN_LEVELS", "IrregularitySpectrum",
           "SPECTRA", "TrackIrregularity", "fra_spectrum", "german_spectrum", "harmonics", "read_irregularity_csv", "realize",
           "spectrum"]
