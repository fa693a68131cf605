"""Equivalent conicity (railcore.conicity): EN 15302 integration method and harmonic cross-check.

Tolerances and where they come from:
* linear Delta r = 2 gamma y: gamma_e = gamma and lambda = Klingel to rel 1e-11 on a uniform grid
  (the method is exact for it; measured error <= 1.5e-13), 1e-9 on random grids;
* nonlinear tabulated Delta r: wavelength against an independent ODE integration of
  y'' = -Delta r(y) / (2 e r0) (scipy solve_ivp, rtol 1e-12), rel 1e-6;
* EN 15302 Annex E reference cases E1-E9 (reference tan(gamma_e) to 3 decimals): the Annex F
  band +-min(0.05, 0.5 tan gamma_e) as the standard's acceptance criterion, and the measured
  agreement (<= 0.0007 for E1-E4, E6-E9; <= 0.0062 for E5) with margins 0.001 / 0.007.
  The Delta r tables and reference values are those distributed with the open code
  criogenox/B_ECC (MIT, https://github.com/criogenox/B_ECC-Equivalent-Conicity-Calculation,
  ``src/main/resources/eqcon/mvnver/data/dr_ce_E{N}.dat``, ``ben_E{N}.dat``; the lateral grids
  of the tables are those of its ``Select.java``), shipped in ``tests/data/en15302_annex_e/`` with
  that project's licence.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from railcore.conicity import (
    ConicityResult,
    equivalent_conicity,
    equivalent_conicity_harmonic,
    klingel_wavelength,
    read_delta_r_csv,
)

R0, E = 0.46, 0.75


def _linear(gamma, y0=0.0, lo=-0.008, hi=0.008, n=161):
    y = np.linspace(lo, hi, n)
    return y, 2.0 * gamma * (y - y0)


@pytest.mark.parametrize("gamma", [0.01, 0.05, 0.3])
def test_linear_delta_r_gives_gamma_and_klingel_wavelength(gamma):
    y, dr = _linear(gamma)
    amps = [1e-5, 1e-4, 1e-3, 2.5e-3, 5e-3, 7.99e-3, 8e-3]
    res = equivalent_conicity(y, dr, R0, E, amps)
    assert len(res) == len(amps)
    lam = klingel_wavelength(gamma, R0, E)
    for A, r in zip(amps, res):
        assert isinstance(r, ConicityResult)
        assert r.status == "ok"
        assert r.amplitude == A
        assert r.conicity == pytest.approx(gamma, rel=1e-11)
        assert r.wavelength == pytest.approx(lam, rel=1e-11)
        assert r.wavelength == pytest.approx(2 * math.pi * math.sqrt(R0 * E / gamma), rel=1e-11)
        assert r.y_left == pytest.approx(-A, rel=1e-9)
        assert r.y_right == pytest.approx(A, rel=1e-9)


@settings(max_examples=40, deadline=None)
@given(gamma=st.floats(0.005, 0.6), y0=st.floats(-2e-3, 2e-3), frac=st.floats(0.01, 0.99))
def test_linear_offset_nonuniform_grid(gamma, y0, frac):
    rng = np.random.default_rng(1)
    y = np.sort(np.concatenate(([-0.01, 0.01], rng.uniform(-0.01, 0.01, 40))))
    dr = 2.0 * gamma * (y - y0)
    a_max = min(y0 - y[0], y[-1] - y0)
    A = frac * a_max
    (r,) = equivalent_conicity(y, dr, R0, E, A)
    assert r.status == "ok"
    assert r.conicity == pytest.approx(gamma, rel=1e-9)
    assert r.y_left == pytest.approx(y0 - A, abs=1e-12)
    assert r.y_right == pytest.approx(y0 + A, abs=1e-12)
    (h,) = equivalent_conicity_harmonic(y, dr, R0, E, A)
    assert h.conicity == pytest.approx(gamma, rel=1e-9)


def test_harmonic_linear_exact():
    y, dr = _linear(0.05)
    for r in equivalent_conicity_harmonic(y, dr, R0, E, [1e-4, 3e-3, 8e-3]):
        assert r.status == "ok"
        assert r.conicity == pytest.approx(0.05, rel=1e-12)
        assert r.wavelength == pytest.approx(klingel_wavelength(0.05, R0, E), rel=1e-12)


def _ode_wavelength(y, dr, A_left):
    """Independent check: integrate y'' = -Delta r(y)/(2 e r0) from the turning point y = A_left,
    y' = 0, and measure the distance between successive maxima."""
    def rhs(x, s):
        return [s[1], -np.interp(s[0], y, dr) / (2 * E * R0)]

    def top(x, s):
        return s[1]
    top.direction = -1
    sol = solve_ivp(rhs, [0, 400], [A_left, 0.0], events=top, rtol=1e-12, atol=1e-16, max_step=0.05)
    xs = sol.t_events[0]
    return float(np.mean(np.diff(xs))), float(np.mean(sol.y_events[0][:, 0]))


@pytest.mark.parametrize("y_left", [-1.5e-3, -3e-3, -5.5e-3])
def test_nonlinear_table_against_ode(y_left):
    # a hardening, asymmetric Delta r with a diameter difference (offset)
    y = np.linspace(-0.007, 0.007, 71)
    dr = 2 * 0.04 * y + 900.0 * y**3 + 0.04e-3 + 2.0 * y**2
    lam_ode, y_right = _ode_wavelength(y, dr, y_left)
    A = 0.5 * (y_right - y_left)
    (r,) = equivalent_conicity(y, dr, R0, E, A)
    assert r.status == "ok"
    assert r.y_left == pytest.approx(y_left, abs=1e-9)
    assert r.y_right == pytest.approx(y_right, abs=1e-9)
    assert r.wavelength == pytest.approx(lam_ode, rel=1e-6)
    assert r.conicity == pytest.approx((2 * math.pi / lam_ode) ** 2 * E * R0, rel=2e-6)


def test_beyond_table_flagged_not_extrapolated():
    y, dr = _linear(0.05, lo=-0.006, hi=0.009)  # the left end limits: max amplitude 6 mm
    res = equivalent_conicity(y, dr, R0, E, [3e-3, 6e-3, 6.001e-3, 8e-3])
    assert [r.status for r in res] == ["ok", "ok", "beyond_table", "beyond_table"]
    for r in res[2:]:
        assert math.isnan(r.conicity) and math.isnan(r.wavelength)
        assert math.isnan(r.y_left) and math.isnan(r.y_right)
    h = equivalent_conicity_harmonic(y, dr, R0, E, [6e-3, 6.5e-3])
    assert [r.status for r in h] == ["ok", "beyond_table"]


def test_dead_band_gives_zero_conicity_below_half_width():
    y = np.linspace(-0.006, 0.006, 121)
    w = 0.0015
    dr = np.where(np.abs(y) <= w + 1e-12, 0.0, 2 * 0.2 * (y - np.sign(y) * w))
    res = equivalent_conicity(y, dr, R0, E, [1e-3, 1.5e-3, 1.6e-3, 3e-3])
    assert res[0].conicity == 0.0 and res[0].wavelength == math.inf and res[0].status == "ok"
    assert res[1].conicity == 0.0
    assert 0.0 < res[2].conicity < res[3].conicity < 0.2
    # a linear spring with a gap: lambda = 2 * (dead-band transit + half a harmonic period)
    A = 3e-3
    lam_exact = 2 * (2 * w / (math.sqrt(0.2 / (E * R0)) * (A - w)) + math.pi * math.sqrt(E * R0 / 0.2))
    assert res[3].wavelength == pytest.approx(lam_exact, rel=1e-9)


@pytest.mark.parametrize(
    "y, dr, r0, e, amps, match",
    [
        ([-1, 0.5, 0.2, 1], [-1, 0.5, 0.2, 1], R0, E, 0.1, "strictly increasing"),
        ([-1, 0, 1], [-1, float("nan"), 1], R0, E, 0.1, "NaN"),
        ([-1, 0, 1], [-1, 0, 1], 0.0, E, 0.1, "r0"),
        ([-1, 0, 1], [-1, 0, 1], R0, -1.0, 0.1, "e"),
        ([-1, 0, 1], [-1, 0, 1], float("nan"), E, 0.1, "r0"),
        ([0.1, 0.2, 0.3], [-1, 0, 1], R0, E, 0.05, "span y = 0"),
        ([-1, 0, 1], [1, 2, 3], R0, E, 0.1, "does not change sign"),
        ([-1, 0, 1], [1, 0, -1], R0, E, 0.1, "decreases through zero"),
        ([-2, -1, 0, 1, 2], [-1, 1, -1, 1, 2], R0, E, 0.1, "changes sign 3 times"),
        ([-1, 0, 1], [-1, 0, 1], R0, E, -0.1, "amplitudes"),
        ([-1, 0, 1], [-1, 0], R0, E, 0.1, "same length"),
        ([-1, 1], [-1, 1], R0, E, 0.1, "at least 3"),
    ],
)
def test_input_validation(y, dr, r0, e, amps, match):
    with pytest.raises(ValueError, match=match):
        equivalent_conicity(y, dr, r0, e, amps)


def test_read_delta_r_csv(tmp_path):
    p = tmp_path / "dr.csv"
    p.write_text("# Delta r of a test profile\n\ny_mm,delta_r_mm\n-2,-0.2\n0,0\n# comment\n2,0.2\n")
    y, dr = read_delta_r_csv(p)
    np.testing.assert_allclose(y, [-2e-3, 0.0, 2e-3])
    np.testing.assert_allclose(dr, [-0.2e-3, 0.0, 0.2e-3])
    (r,) = equivalent_conicity(y, dr, R0, E, 1e-3)
    assert r.conicity == pytest.approx(0.05, rel=1e-9)


@pytest.mark.parametrize(
    "text, match",
    [
        ("y,dr\n0,0\n", "line 1: expected the header"),
        ("y_mm,delta_r_mm\n-1,-0.1\n0,zero\n", "line 3: not a number"),
        ("y_mm,delta_r_mm\n-1,-0.1\n\n0,0,5\n", "line 4: expected 2"),
        ("y_mm,delta_r_mm\n-1,nan\n", "line 2: NaN"),
        ("# nothing\n", "no header"),
        ("y_mm,delta_r_mm\n", "no data"),
    ],
)
def test_read_delta_r_csv_errors(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=match):
        read_delta_r_csv(p)


# --- EN 15302 Annex E reference cases (tests/data/en15302_annex_e, MIT, from criogenox/B_ECC) -----
_EN_DIR = Path(__file__).parent / "data" / "en15302_annex_e"
# lateral grids [mm] of B_ECC's tables (its Select.java), step 0.1 mm
_GRIDS = {1: (-6.8, 6.8), 2: (-6.8, 6.8), 3: (-6.8, 6.8), 4: (-7.1, 7.1), 5: (-6.8, 6.8),
          6: (-6.9, 6.8), 7: (-6.8, 6.7), 8: (-7.1, 7.0), 9: (-6.8, 6.8)}
# measured max |gamma_e - reference| (reference rounded to 3 decimals): 0.0005-0.0007, E5 0.0062
_TIGHT = {5: 0.007}


@pytest.mark.parametrize("case", range(1, 10))
def test_en15302_annex_e(case):
    d = _EN_DIR
    dr = np.loadtxt(d / f"dr_ce_E{case}.dat").ravel()
    lo, hi = _GRIDS[case]
    n = int(round((hi - lo) / 0.1)) + 1
    assert dr.size == n
    y = np.linspace(lo, hi, n)
    ben = np.loadtxt(d / f"ben_E{case}.dat")
    amps, ref = ben[:, 0], ben[:, 1]
    # gamma_e does not depend on e and r0 (standard-gauge values used for the wavelength only)
    res = equivalent_conicity(y * 1e-3, dr * 1e-3, 0.46, 0.7175, amps * 1e-3)
    ok = [i for i, r in enumerate(res) if r.status == "ok"]
    assert len(ok) >= 40
    for i, r in enumerate(res):
        if r.status != "ok":
            assert amps[i] > amps[ok[-1]] and math.isnan(r.conicity)
            continue
        band = min(0.05, 0.5 * ref[i])
        dev = abs(r.conicity - ref[i])
        assert dev <= band + 1e-9 or dev <= 5e-4, (amps[i], r.conicity, ref[i])  # Annex F
        assert dev <= _TIGHT.get(case, 1e-3), (amps[i], r.conicity, ref[i])
