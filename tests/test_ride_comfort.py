"""Frequency weightings, EN 12299 mean comfort and Sperling's index (railcore/ride/, docs/ride_quality.md)."""

import math

import numpy as np
import pytest

from railcore.ride.comfort import block_rms, comfort_label, continuous_comfort, mean_comfort, sperling_index
from railcore.ride.weighting import gain, sperling_weight, weight, weighting_sos

# ISO 8041-1:2017 Annex B, magnitudes at the exact third-octave centres f = 10^(n/10) Hz
ANNEX_B = {
    -10: {"Wb": 0.02494, "Wc": 0.06238, "Wd": 0.06242, "Wk": 0.03121, "Wj": 0.03099},
    0: {"Wb": 0.3853, "Wc": 0.991, "Wd": 1.011, "Wk": 0.4825, "Wj": 0.4844},
    6: {"Wb": 0.885, "Wc": 1.024, "Wd": 0.5143, "Wk": 0.9648, "Wj": 0.6251},
    8: {"Wb": 1.054, "Wc": 0.9739, "Wd": 0.3226, "Wk": 1.054, "Wj": 0.947},
    10: {"Wb": 0.9745, "Wc": 0.7762, "Wd": 0.2017, "Wk": 0.9884, "Wj": 1.03},
    12: {"Wb": 0.8144, "Wc": 0.5166, "Wd": 0.1266, "Wk": 0.7743},
    16: {"Wb": 0.395, "Wc": 0.2002, "Wd": 0.04965, "Wk": 0.316},
    20: {"Wb": 0.1154, "Wc": 0.05665, "Wd": 0.01414, "Wk": 0.08873},
}
# ISO 2631-1:1997 Table 3 at nominal frequencies (x 1000); Wd at 10 Hz is 202 (the table's
# transcriptions print 212, which neither the formula nor ISO 8041's 0.2017 supports)
TABLE_3 = {
    0.5: {"Wk": 418, "Wd": 853, "Wc": 843, "We": 862, "Wj": 417},
    2.0: {"Wk": 531, "Wd": 890, "Wc": 1012, "We": 512, "Wj": 482},
    5.0: {"Wk": 1039, "Wd": 409, "Wc": 1013, "We": 202, "Wj": 793},
    10.0: {"Wk": 988, "Wd": 202, "Wc": 776, "We": 100, "Wj": 1030},
    31.5: {"Wk": 405, "Wd": 63.2, "Wc": 256, "We": 31.6, "Wj": 1001},
    80.0: {"Wk": 132, "Wd": 21.1, "Wc": 84.4, "We": 10.5, "Wj": 843},
}


@pytest.mark.parametrize("n", sorted(ANNEX_B))
def test_weightings_against_iso_8041_annex_b(n):
    # the table has 4 significant figures; the largest rounding is Wb at n = 8 (1.0545 printed 1.054): 1e-3
    f = 10 ** (n / 10)
    for name, value in ANNEX_B[n].items():
        assert gain(name, f) == pytest.approx(value, rel=1e-3), name


@pytest.mark.parametrize("f", sorted(TABLE_3))
def test_weightings_against_iso_2631_1_table_3(f):
    # 3 significant figures at nominal frequencies: 0.5 %
    for name, value in TABLE_3[f].items():
        assert 1000 * gain(name, f) == pytest.approx(value, rel=5e-3), name


def test_gains_at_100_rad_per_s_and_the_env12299_variant():
    # the reference gains at 100 rad/s (4 figures); the EN(V) 12299 variant of Wb differs from
    # ISO's by up to 13 % (independently computed ratios at 3.98 and 15.85 Hz)
    f = 100 / (2 * math.pi)
    for name, value in {"Wb": 0.8126, "Wc": 0.5145, "Wd": 0.1261, "We": 0.06287, "Wj": 1.019}.items():
        assert gain(name, f) == pytest.approx(value, rel=5e-4), name
    ratio = gain("Wb_env12299", [10 ** 0.6, 10 ** 1.2]) / gain("Wb", [10 ** 0.6, 10 ** 1.2])
    np.testing.assert_allclose(ratio, [0.925, 1.133], atol=1e-3)


def test_digital_weighting_follows_the_analog_gain():
    """The bilinear transform warps f to (fs/pi) atan(pi f/fs): at 500 Hz (the vehicle runs' 2 ms
    output) the gain stays within 0.4 % to 16 Hz and 1.5 % at 31.5 Hz (seen 0.34 % and 1.34 %, Wd),
    over the vehicle-body band."""
    from scipy.signal import sosfreqz

    f = np.array([0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 31.5])
    for name in ("Wb", "Wd", "Wb_env12299"):
        _, h = sosfreqz(weighting_sos(name, 500.0), worN=f, fs=500.0)
        err = np.abs(np.abs(h) / gain(name, f) - 1)
        assert np.all(err[:-1] < 4e-3) and err[-1] < 1.5e-2, (name, err)
    with pytest.raises(ValueError, match="expected >= 400 Hz"):
        weighting_sos("Wb", 100.0)


def test_mean_comfort_of_harmonics():
    """Harmonic floor accelerations: the weighted r.m.s. is A |H(f)| / sqrt 2 once the filters'
    start has died out (0.4 Hz band limit: ~2 s); the 95th percentile of 12 blocks is such a
    block. 0.3 % covers the block edges' partial periods and the digital gain (above)."""
    fs, T = 500.0, 60.0
    t = np.arange(int(T * fs)) / fs
    A = {"x": (0.1, 1.3), "y": (0.3, 0.8), "z": (0.5, 6.0)}   # m/s^2, Hz
    ax, ay, az = (a * np.sin(2 * np.pi * f * t) for a, f in A.values())
    r = mean_comfort(ax, ay, az, fs)
    expected = [A["x"][0] * gain("Wd", A["x"][1]), A["y"][0] * gain("Wd", A["y"][1]),
                A["z"][0] * gain("Wb", A["z"][1])]
    expected = [float(e) / math.sqrt(2) for e in expected]
    np.testing.assert_allclose(r.a95, expected, rtol=3e-3)
    assert r.N_MV == pytest.approx(6 * math.sqrt(sum(e ** 2 for e in expected)), rel=3e-3)
    assert r.blocks == 12 and r.scale == comfort_label(r.N_MV)
    assert comfort_label(0.5) == "very comfortable" and comfort_label(4.5) == "uncomfortable"
    alt = mean_comfort(ax, ay, az, fs, vertical="Wb_env12299")
    assert alt.a95[2] / r.a95[2] == pytest.approx(gain("Wb_env12299", 6.0) / gain("Wb", 6.0), rel=3e-3)


def test_block_rms_and_continuous_comfort():
    fs = 100.0
    a = np.concatenate([np.ones(500), 2 * np.ones(500), np.ones(250)])
    np.testing.assert_allclose(block_rms(a, fs), [1.0, 2.0])
    t, cc = continuous_comfort(a, fs)
    assert t[0] == 5.0 and cc[0] == pytest.approx(1.0) and cc[5] == pytest.approx(2.0)
    assert cc[3] == pytest.approx(math.sqrt((2 * 1 + 3 * 4) / 5))
    with pytest.raises(ValueError, match="at least one 5 s block"):
        block_rms(np.ones(10), fs)


def test_sperling_index_of_a_harmonic():
    """A harmonic of peak b on a bin of the 5 s periodogram: Wz = (100 b B(f))^0.3 (eq. R4) to
    rounding; and B_z against the classical Sperling form 0.896 (b^3 F / f)^0.1, i.e.
    B = 0.6935 (F / f)^(1/3) with F = 0.325 f^2 below 5.9 Hz: within 3 % over 1 .. 4 Hz."""
    fs = 500.0
    t = np.arange(int(20 * fs)) / fs
    for f, b, direction in ((1.2, 0.3, "vertical"), (4.0, 0.5, "lateral")):
        wz = sperling_index(b * np.sin(2 * np.pi * f * t), fs, direction)
        np.testing.assert_allclose(wz, (100 * b * sperling_weight(f, direction)) ** 0.3, rtol=1e-9)
    f = np.array([1.0, 2.0, 3.0, 4.0])
    classical = 0.896 ** (10 / 3) * (0.325 * f ** 2 / f) ** (1 / 3)
    np.testing.assert_allclose(sperling_weight(f) / classical, 1.0, atol=0.03)
    with pytest.raises(ValueError, match="'vertical' or 'lateral'"):
        sperling_weight(1.0, "longitudinal")


def test_weighting_is_causal_not_zero_phase():
    # a forward-backward filter would square the gain: the weighted harmonic's amplitude is |H|, once
    fs = 1000.0
    t = np.arange(int(20 * fs)) / fs
    y = weight(np.sin(2 * np.pi * 4.0 * t), fs, "Wd")
    assert np.max(np.abs(y[-5000:])) == pytest.approx(gain("Wd", 4.0), rel=2e-3)
