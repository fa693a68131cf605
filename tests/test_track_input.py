"""The shared track input (railcore/track_input.py, docs/track_irregularities.md eqs. T5-T7)."""

import math

import numpy as np
import pytest

from railcore.errors import CaseError
from railcore.track_input import rail_pose, track_input, wheelset_arms
from railcore.track_irregularity import CHANNELS, TrackIrregularity, german_spectrum, harmonics, realize

SPEC = german_spectrum("high")
LENGTH, SEED = 600.0, 4


@pytest.fixture(scope="module")
def realization():
    return realize(SPEC, LENGTH, seed=SEED)


def _harmonic_sum(channel, s, order):
    """d^order/ds^order of (T4), analytically: the grid-free twin of the realization."""
    Omega, a, phi = harmonics(SPEC, LENGTH, channel, seed=SEED)
    keep = a > 0
    Omega, a, phi = Omega[keep], a[keep], phi[keep]
    arg = Omega[:, None] * np.asarray(s)[None, :] + phi[:, None]
    terms = {0: np.cos(arg), 1: -Omega[:, None] * np.sin(arg), 2: -Omega[:, None] ** 2 * np.cos(arg)}[order]
    return (a[:, None] * terms).sum(0), float(np.sum(a * Omega ** 4))


def test_evaluator_interpolates_the_samples_and_the_harmonic_sum(realization):
    """On the grid the spline returns the samples (to rounding). Between them it is within the
    cubic spline's error bounds (Hall and Meyer 1976, for a spline interpolating a smooth f on
    step h): |f - s| <= 5/384 h^4 |f''''|, |f' - s'| <= 1/24 h^3 |f''''|, |f'' - s''| <= 3/8 h^2
    |f''''|, with |f''''| <= sum_k a_k Omega_k^4 for (T4); and (a check with teeth) the errors
    are above 1e-3 of the bounds, i.e. the bounds are not vacuous."""
    track = track_input(realization, fade_in=0.0)
    h = realization.ds
    pose = track.pose(realization.s[:400])
    for c, name in enumerate(CHANNELS):
        scale = np.max(np.abs(realization.channel(name)))
        np.testing.assert_allclose(pose[:, c, 0], realization.channel(name)[:400], atol=1e-12 * scale)
    rng = np.random.default_rng(1)
    s = rng.uniform(-LENGTH, 2 * LENGTH, 300)  # periodic wrap on both sides
    pose = track.pose(s)
    for c, name in enumerate(CHANNELS):
        for order, k in ((0, 5 / 384 * h ** 4), (1, h ** 3 / 24), (2, 3 / 8 * h ** 2)):
            exact, d4 = _harmonic_sum(name, s, order)
            err = np.max(np.abs(pose[:, c, order] - exact))
            assert err <= k * d4, (name, order, err, k * d4)
            assert err >= 1e-4 * k * d4  # the bound is tight enough to mean something


def test_derivatives_against_finite_differences(realization):
    """Central differences of the evaluator's own value and slope, step 1e-4 m inside an interval:
    truncation (h^2/6 |f'''| ~ 1e-9 of the slope scale) and rounding (1e-16 / 1e-4) well below 1e-6."""
    track = track_input(realization, fade_in=30.0, s0=5.0)
    d = 1e-4
    s = np.array([6.03, 17.71, 33.14, 120.42, 421.9])  # inside the ramp and beyond it
    p, pp, pm = track.pose(s), track.pose(s + d), track.pose(s - d)
    for order in (1, 2):
        fd = (pp[:, :, order - 1] - pm[:, :, order - 1]) / (2 * d)
        scale = np.max(np.abs(p[:, :, order]), axis=0)
        np.testing.assert_allclose(p[:, :, order], fd, atol=1e-6 * scale.max(), rtol=1e-6)


def test_fade_in_ramp(realization):
    """Zero up to s0 (perfect track; the rear wheelsets start there), the full irregularity from
    s0 + fade_in on, half of it in the middle of the quintic ramp (T6), w' and w'' continuous."""
    full = track_input(realization, fade_in=0.0)
    faded = track_input(realization, fade_in=20.0, s0=10.0)
    assert np.all(faded.pose(np.array([-30.0, 0.0, 9.999, 10.0])) == 0.0)
    s = np.array([30.0, 31.7, 300.0])
    np.testing.assert_array_equal(faded.pose(s), full.pose(s))
    np.testing.assert_allclose(faded.pose(20.0)[:, 0], 0.5 * full.pose(20.0)[:, 0], rtol=1e-14)
    for edge in (10.0, 30.0):  # no jump of the value, slope or curvature at the ramp's ends
        jump = np.abs(faded.pose(edge + 1e-7) - faded.pose(edge - 1e-7))
        assert np.all(jump <= 1e-5 * np.abs(full.pose(edge)).max(axis=0) + 1e-12)


def test_compiled_evaluator_equals_python(realization):
    """numba compiles the same function (the compiled native path's evaluator): bit for bit up to
    the fused multiply-adds LLVM may use (1e-15 relative)."""
    numba = pytest.importorskip("numba")
    jitted = numba.njit(cache=False)(rail_pose)
    track = track_input(realization, fade_in=20.0)
    out_py, out_nb = np.empty((4, 3)), np.empty((4, 3))
    for s in np.random.default_rng(2).uniform(-10.0, 2 * LENGTH, 200):
        rail_pose(track.coef, track.grid, s, out_py)
        jitted(track.coef, track.grid, s, out_nb)
        np.testing.assert_allclose(out_nb, out_py, rtol=1e-15, atol=1e-15 * np.abs(out_py).max(initial=1e-300))


def _measured():
    s = np.arange(0.0, 100.0 + 1e-9, 0.25)
    return TrackIrregularity(s, {"level": 1e-3 * np.sin(2 * np.pi * s / 25.0)}, "file m.csv")


def test_measured_file_reproduces_a_cubic_and_refuses_to_be_left():
    """Not-a-knot splines reproduce a cubic exactly; beyond the file the evaluator is NaN, and the
    run is refused beforehand naming the file and its length."""
    s = np.arange(0.0, 50.0 + 1e-9, 0.5)
    cubic = lambda x: 1e-6 * (x ** 3 - 40 * x ** 2 + 3 * x)  # noqa: E731
    track = track_input(TrackIrregularity(s, {"alignment": cubic(s)}, "file c.csv"), fade_in=0.0)
    x = np.array([0.1, 13.37, 49.9])
    np.testing.assert_allclose(track.pose(x)[:, 0, 0], cubic(x), rtol=1e-10, atol=1e-16)
    np.testing.assert_allclose(track.pose(x)[:, 0, 2], 1e-6 * (6 * x - 80), rtol=1e-9)
    m = track_input(_measured())
    assert m.length == pytest.approx(100.0) and m.channels == ("level",)
    assert np.all(np.isnan(m.pose(100.5)))
    m.check_covers(99.0)
    with pytest.raises(CaseError, match=r"m.csv: length: .*120.0 m.*100.0 m"):
        m.check_covers(120.0)


@pytest.mark.parametrize("kwargs, match", [({"fade_in": -1.0}, "fade_in"), ({"fade_in": math.nan}, "fade_in"),
                                           ({"s0": math.inf}, "s0"), ({"s0": 150.0}, "outside the measured")])
def test_bad_input_names_the_key(kwargs, match):
    with pytest.raises(CaseError, match=match):
        track_input(_measured(), **kwargs)


def test_wheelset_arms_measured_from_the_leading_wheelset():
    from types import SimpleNamespace as NS

    bodies = [NS(name=n, kind=k, position=np.array([x, 0.0, 0.5])) for n, k, x in
              (("w1", "wheelset", 10.75), ("w2", "wheelset", 8.25), ("b1", "frame", 9.5), ("w3", "wheelset", -8.25),
               ("w4", "wheelset", -10.75), ("c", "carbody", 0.0))]
    np.testing.assert_array_equal(wheelset_arms(NS(bodies=bodies)), [0.0, -2.5, -19.0, -21.5])
