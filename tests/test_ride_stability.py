"""EN 14363 running-stability quantities (railcore/ride/stability.py, docs/ride_quality.md)."""

import math

import numpy as np
import pytest

from railcore.ride.stability import band_pass, bogie_acceleration_limit, guiding_force_limit, sliding_rms


def test_limits_of_the_commonly_quoted_formulas():
    # a 17 t axle: Q0 = 83.4 kN per wheel -> (Sum Y)2m,lim 65.6 kN, its half 32.8 kN; a 3 t bogie: 5.7 m/s^2
    assert guiding_force_limit(83.4e3) == pytest.approx(32.8e3, rel=1e-3)
    assert guiding_force_limit(83.4e3, alpha=0.85) == pytest.approx(0.85 * 32.8e3, rel=1e-3)
    assert bogie_acceleration_limit(3000.0) == pytest.approx(5.7)
    with pytest.raises(ValueError, match="expected Q0 > 0"):
        guiding_force_limit(-1.0)


def test_sliding_rms_of_a_harmonic_and_of_a_step():
    V, fs = 50.0, 200.0
    t = np.arange(int(20 * fs)) / fs
    s = V * t
    ends, r = sliding_rms(3.0 * np.sin(2 * np.pi * 5.0 * t), s)
    # 100 m at 50 m/s is 2 s, ten periods of 5 Hz: A / sqrt 2 up to one sample of the window
    np.testing.assert_allclose(r, 3.0 / math.sqrt(2), rtol=5e-3)
    assert ends[0] == pytest.approx(100.0) and np.allclose(np.diff(ends), 10.0)
    ends, r = sliding_rms(np.where(s < 500.0, 1.0, 0.0), s)
    assert r[ends < 500.0] == pytest.approx(1.0) and r[ends >= 600.0 + 1.0] == pytest.approx(0.0)


def test_band_pass_keeps_f0_and_rejects_the_rest():
    fs, f0 = 200.0, 6.0
    t = np.arange(int(40 * fs)) / fs
    tail = slice(int(10 * fs), None)  # after the filter's start
    keep = band_pass(np.sin(2 * np.pi * f0 * t), fs, f0)[tail]
    assert np.sqrt(np.mean(keep ** 2)) == pytest.approx(1 / math.sqrt(2), rel=2e-2)
    for f in (1.0, 15.0):  # a 4th-order band-pass a few octaves away: below 2 %
        out = band_pass(np.sin(2 * np.pi * f * t), fs, f0)[tail]
        assert np.sqrt(np.mean(out ** 2)) < 0.02 / math.sqrt(2), f
    with pytest.raises(ValueError, match="f0 > 2 Hz"):
        band_pass(np.zeros(100), fs, 1.5)
