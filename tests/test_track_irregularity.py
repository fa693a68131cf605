"""Track-irregularity spectra and realizations (railcore/track_irregularity.py, docs/track_irregularities.md)."""

import math

import numpy as np
import pytest

from railcore.errors import CaseError
from railcore.track_irregularity import (CHANNELS, fra_spectrum, german_spectrum, read_irregularity_csv, realize,
                                         spectrum)

# S(Omega) in m^2/(rad/m) at Omega = 0.1 and 1.0 rad/m, computed independently from the formulas
# (T2)/(T3) with the published constants (4 significant figures)
GERMAN_TABLE = {
    ("low", "level"): (3.812e-5, 1.631e-7), ("low", "alignment"): (2.003e-5, 8.573e-8),
    ("low", "cross_level"): (3.357e-6, 2.433e-7), ("low", "gauge"): (2.492e-7, 1.806e-8),
    ("high", "level"): (1.021e-4, 4.369e-7), ("high", "alignment"): (5.791e-5, 2.478e-7),
    ("high", "cross_level"): (8.993e-6, 6.518e-7), ("high", "gauge"): (4.834e-7, 3.503e-8),
}
FRA_LEVEL_TABLE = {1: (2.983e-3, 1.225e-5), 2: (2.508e-3, 1.030e-5), 3: (1.679e-3, 6.896e-6),
                   4: (1.325e-3, 5.439e-6), 5: (5.162e-4, 2.120e-6), 6: (8.352e-5, 3.430e-7)}


@pytest.mark.parametrize("level, channel", sorted(GERMAN_TABLE))
def test_german_spectra_against_the_tabulated_values(level, channel):
    # the table has 4 significant figures: 1e-3 relative
    got = german_spectrum(level).psd(channel, [0.1, 1.0])
    np.testing.assert_allclose(got, GERMAN_TABLE[level, channel], rtol=1e-3)


@pytest.mark.parametrize("track_class", sorted(FRA_LEVEL_TABLE))
def test_fra_level_against_the_tabulated_values(track_class):
    np.testing.assert_allclose(fra_spectrum(track_class).psd("level", [0.1, 1.0]), FRA_LEVEL_TABLE[track_class],
                               rtol=1e-3)


def test_german_vertical_rms_over_3_to_150_m():
    # independently computed: 2.86 mm (low) and 4.69 mm (high) over wavelengths 3 .. 150 m
    for level, rms in (("low", 2.86e-3), ("high", 4.69e-3)):
        assert math.sqrt(german_spectrum(level).variance("level", band=(3.0, 150.0))) == pytest.approx(rms, rel=2e-3)


def test_realization_rms_equals_the_integral_of_the_psd():
    """The variance of (T4) is the rectangle rule of (T1) on dOmega = 2 pi / L: on 20 km the
    rule's error against the integral is ~1e-4 of it (the PSD is smooth on that scale)."""
    spec = german_spectrum("high")
    track = realize(spec, 20_000.0, seed=3)
    for c in CHANNELS:
        assert track.rms(c) ** 2 == pytest.approx(spec.variance(c), rel=2e-3), c


def test_realization_psd_matches_the_target_by_welch():
    """Welch's estimate (Hann, 2 km segments, half overlap) of a 40 km realization within 5 %
    of the target, band-averaged over 12 log-spaced wavelength bands inside 4 .. 50 m (away from
    the band edges, where the 2 km window smears the cut). With ~40 averaged segments and the
    averaging over each band, the statistical scatter is below ~3 % (seen 2.8 % at most)."""
    from scipy.signal import welch

    spec = german_spectrum("low")
    track = realize(spec, 40_000.0, seed=11)
    fs = 1.0 / track.ds  # samples per metre
    for c in ("alignment", "level", "cross_level", "gauge"):
        n, S_n = welch(track.channel(c), fs=fs, nperseg=int(2000 * fs), window="hann")  # one-sided, per cycle/m
        Omega, S = 2 * np.pi * n[1:], S_n[1:] / (2 * np.pi)  # per rad/m
        edges = np.geomspace(2 * np.pi / 50.0, 2 * np.pi / 4.0, 13)
        for lo, hi in zip(edges[:-1], edges[1:]):
            k = (Omega >= lo) & (Omega < hi)
            ratio = S[k].mean() / spec.psd(c, Omega[k]).mean()
            assert ratio == pytest.approx(1.0, abs=0.05), (c, lo, ratio)


def test_realization_is_reproducible_and_band_limited():
    spec = spectrum("german_high")
    a = realize(spec, 5000.0, seed=7)
    b = realize(spec, 5000.0, seed=7)
    c = realize(spec, 5000.0, seed=8)
    assert all(np.array_equal(a.channel(k), b.channel(k)) for k in CHANNELS)
    assert not np.allclose(a.channel("level"), c.channel("level"))
    # a channel's phases do not depend on which other channels are realized
    only = realize(spec, 5000.0, seed=7, channels=["gauge"])
    assert np.array_equal(only.channel("gauge"), a.channel("gauge"))
    assert not np.any(only.channel("level"))
    # nothing outside 3 .. 70 m: the FFT of the periodic realization has no energy there
    X = np.fft.rfft(a.channel("alignment"))
    lam = np.divide(a.length, np.arange(X.size), out=np.full(X.size, np.inf), where=np.arange(X.size) > 0)
    out = (lam < 3.0 * (1 - 1e-9)) | (lam > 70.0 * (1 + 1e-9))
    assert np.max(np.abs(X[out])) < 1e-12 * np.max(np.abs(X))


def test_fra_has_no_unverified_channels_and_bad_input_is_named():
    with pytest.raises(ValueError, match="channel 'gauge' is not defined"):
        fra_spectrum(4).psd("gauge", 1.0)
    with pytest.raises(ValueError, match="expected an integer 1 .. 6"):
        fra_spectrum(7)
    with pytest.raises(ValueError, match="expected one of german_low"):
        spectrum("erri_medium")
    with pytest.raises(ValueError, match="lambda_min < lambda_max"):
        realize(german_spectrum("low"), 1000.0, band=(70.0, 3.0))
    with pytest.raises(ValueError, match="shorter than the longest wavelength"):
        realize(german_spectrum("low"), 50.0)


def test_measured_csv(tmp_path):
    p = tmp_path / "track.csv"
    s = np.arange(0.0, 100.0, 0.25)
    rows = ["distance_m,alignment_mm,level_mm,cross_level_mrad"]
    rows += [f"{x},{np.sin(x / 10):.9f},{np.cos(x / 7):.9f},{0.5 * np.sin(x / 5):.9f}" for x in s]
    p.write_text("\n".join(rows) + "\n")
    t = read_irregularity_csv(p)
    np.testing.assert_allclose(t.channel("alignment"), 1e-3 * np.sin(s / 10), atol=1e-12)
    np.testing.assert_allclose(t.channel("cross_level"), 0.5e-3 * np.sin(s / 5), atol=1e-12)
    assert not np.any(t.channel("gauge")) and t.ds == pytest.approx(0.25)

    bad = tmp_path / "bad.csv"
    bad.write_text("distance_m,cross_level_mm\n0,1\n1,2\n2,3\n")
    with pytest.raises(CaseError, match=r"bad.csv: cross_level_mm: .*'_rad' or '_mrad'"):
        read_irregularity_csv(bad)
    bad.write_text("distance_m,level_mm\n0,1\n1,x\n2,3\n")
    with pytest.raises(CaseError, match="row 3: expected numbers"):
        read_irregularity_csv(bad)
    bad.write_text("distance_m,level_mm\n0,1\n1,2\n3,3\n")
    with pytest.raises(CaseError, match="even steps"):
        read_irregularity_csv(bad)
