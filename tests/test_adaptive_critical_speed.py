"""find_critical_speeds(scan="adaptive"): the same crossings as the grid scan, fewer eigenvalue
evaluations, and the close crossings the grid misses."""

import math
import warnings

import numpy as np
import pytest

from railcore.critical_speed import find_critical_speeds
from railcore.linear_system import LaurentSpeedFamily
from test_critical_speed import TEXTBOOK, V_C, augmented, restabilizing_family

DIVERGENCE = LaurentSpeedFamily(M=[[1.0]], C0=[[50.0]], C_inv=[[0.0]], C_lin=[[0.0]], K0=[[400.0]],
                                K_inv=[[0.0]], K_lin=[[-10.0]], coordinates=("y",))

CASES = {
    "textbook": (TEXTBOOK, 30.0, 200.0, {}),
    "textbook_zeta": (TEXTBOOK, 10.0, 200.0, {"zeta_min": 0.05}),
    "undamped_and_rigid": (augmented(augmented(TEXTBOOK, "z", 10.0, 0.0, 1e4), "x", 1500.0, 2e7, 0.0), 30.0,
                           200.0, {}),
    "restabilizing": (restabilizing_family(), 5.0, 100.0, {"n_scan": 37}),
    "unstable_at_V_min": (restabilizing_family(), 30.0, 80.0, {}),
    "stable": (TEXTBOOK, 5.0, 0.9 * V_C, {}),
    "divergence": (DIVERGENCE, 10.0, 90.0, {"n_scan": 41}),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_adaptive_scan_finds_the_grid_scans_crossings(name):
    family, V_min, V_max, kw = CASES[name]
    grid = find_critical_speeds(family, V_min, V_max, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # every interval resolved: no warning
        fast = find_critical_speeds(family, V_min, V_max, scan="adaptive", **kw)
    assert fast.status == grid.status
    assert [c.direction for c in fast.crossings] == [c.direction for c in grid.crossings]
    # both refine to tol = 1e-6 m/s (Brent's xtol; the secant stops on a step below tol / 2)
    assert [c.speed for c in fast.crossings] == pytest.approx([c.speed for c in grid.crossings], abs=2e-6)
    assert [c.frequency_hz for c in fast.crossings] == pytest.approx([c.frequency_hz for c in grid.crossings],
                                                                     rel=1e-6, abs=1e-9)
    assert sorted(e.reason for e in fast.excluded_modes) == sorted(e.reason for e in grid.excluded_modes)
    assert fast.n_evaluations < grid.n_evaluations
    assert np.all(np.diff(fast.scan_speeds) > 0) and fast.scan_speeds[0] == V_min and fast.scan_speeds[-1] == V_max
    assert fast.scan_eigenvalues.shape == (fast.scan_speeds.size, grid.scan_eigenvalues.shape[1])


def test_textbook_crossing_in_few_evaluations():
    res = find_critical_speeds(TEXTBOOK, 30.0, 200.0, scan="adaptive")
    assert res.critical_speed.speed == pytest.approx(V_C, rel=1e-8)
    assert res.n_evaluations <= 16  # 8 speeds with derivatives, a few secant steps, one eigenvector solve


@pytest.mark.parametrize("V1, V2", [(40.0, 42.0), (40.0, 40.5)])
def test_close_crossings_the_grid_misses_are_found(V1, V2):
    # g = -c_lin (V - V1)(V - V2) / (2 m V): unstable on (V1, V2), narrower than the 3.7 m/s grid step
    family = restabilizing_family(V1, V2)
    grid = find_critical_speeds(family, 5.0, 150.0)
    assert grid.crossings == ()  # the grid scan cannot see them: this test can fail
    res = find_critical_speeds(family, 5.0, 150.0, scan="adaptive")
    assert [c.direction for c in res.crossings] == [1, -1]
    assert [c.speed for c in res.crossings] == pytest.approx([V1, V2], abs=2e-6)
    f = math.sqrt(1e5 / 100.0) / (2 * math.pi)
    assert [c.frequency_hz for c in res.crossings] == pytest.approx([f, f], rel=1e-6)


def test_unresolvable_crossings_are_named():
    # 0.1 m/s apart, below the scan's width floor (145 m/s / 1024): a RuntimeWarning names the interval,
    # one that holds both (its ends depend on the initial grid: [39.89, 40.12] from 6 speeds)
    with pytest.warns(RuntimeWarning, match=r"not resolved .*\[39\.\d+, 40\.1\d*\]"):
        find_critical_speeds(restabilizing_family(40.0, 40.1), 5.0, 150.0, scan="adaptive")


def test_bad_scan_raises():
    with pytest.raises(ValueError, match="scan: got 'coarse'"):
        find_critical_speeds(TEXTBOOK, 30.0, 200.0, scan="coarse")


def _random_hunting_family(rng, n=3):
    """Stable at rest (K0 positive definite, some damping), creep-like damping C_inv / V and a
    non-conservative stiffness growing with V: crossings somewhere in most draws."""
    M = rng.normal(size=(n, n))
    M = M @ M.T + n * np.eye(n)
    K0 = rng.normal(size=(n, n)) * 1e3
    C_inv = rng.normal(size=(n, n)) * 1e2
    z = np.zeros((n, n))
    return LaurentSpeedFamily(M=M, C0=5.0 * np.eye(n), C_inv=C_inv @ C_inv.T / 1e2, C_lin=z,
                              K0=K0 @ K0.T / 1e3 + 1e3 * np.eye(n), K_inv=z, K_lin=rng.normal(size=(n, n)) * 20.0,
                              coordinates=tuple(f"q{i}" for i in range(n)))


def test_random_families_same_crossings_as_a_fine_grid():
    # the adaptive scan from 8 speeds finds the crossings of a 300-speed grid to 1e-4 m/s, statuses
    # included (200 such draws checked by hand: 192 crossings, no mismatch; 41 draws named an
    # interval it judged by the signs at its ends, where two modes meet)
    rng = np.random.default_rng(1)
    compared = 0
    for _ in range(12):
        family = _random_hunting_family(rng)
        grid = find_critical_speeds(family, 5.0, 150.0, n_scan=300)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            fast = find_critical_speeds(family, 5.0, 150.0, scan="adaptive")
        assert fast.status == grid.status
        assert [c.speed for c in fast.crossings] == pytest.approx([c.speed for c in grid.crossings], abs=1e-4)
        assert [c.direction for c in fast.crossings] == [c.direction for c in grid.crossings]
        compared += len(grid.crossings)
    assert compared >= 10  # the draws do cross (13 crossings in these 12)


def _two_groups(rng, coupling):
    """Two random hunting families interleaved in one (coordinates a0, b0, a1, b1, ...), joined by
    stiffness entries of relative size ``coupling`` in both directions."""
    a, b = _random_hunting_family(rng), _random_hunting_family(rng)
    n = a.n_dof + b.n_dof
    order = np.argsort(np.r_[2 * np.arange(a.n_dof), 2 * np.arange(b.n_dof) + 1])  # position of each old index
    parts = {}
    for name in ("M", "C0", "C_inv", "C_lin", "K0", "K_inv", "K_lin"):
        X = np.zeros((n, n))
        X[np.ix_(order[:a.n_dof], order[:a.n_dof])] = getattr(a, name)
        X[np.ix_(order[a.n_dof:], order[a.n_dof:])] = getattr(b, name)
        parts[name] = X
    E = rng.normal(size=(n, n)) * coupling * np.max(np.abs(parts["K0"]))
    same = np.add.outer(order < a.n_dof, order < a.n_dof) != 1  # entries within one group
    parts["K0"] = parts["K0"] + np.where(same, 0.0, E)
    return LaurentSpeedFamily(coordinates=tuple(f"q{i}" for i in range(n)), **parts), order[:a.n_dof]


def test_decoupled_groups_solved_apart_equal_the_whole_matrix():
    # eq. S5: couplings of 1e-14 (below DECOUPLING_RTOL of the largest entry) are noise: two groups,
    # every eigenvalue of the groups equal to the whole matrix's to ~1e-13 (second order in the
    # couplings), the adaptive scan's crossings equal to those of the dense twin (decouple=False)
    from railcore.critical_speed import _eigenvalues

    rng = np.random.default_rng(7)
    compared = 0
    for _ in range(4):
        family, first = _two_groups(rng, 1e-14)
        groups = family.decoupled_blocks(5.0, 150.0)
        assert len(groups) == 2
        states = np.r_[first, first + family.n_dof]
        assert sorted(groups[0].tolist() + groups[1].tolist()) == list(range(2 * family.n_dof))
        assert any(set(g.tolist()) == set(states.tolist()) for g in groups)
        for V in (5.0, 61.0, 150.0):
            A = family.state_matrix(V)
            dense = np.sort_complex(np.linalg.eigvals(A))
            split = np.sort_complex(_eigenvalues(A, groups))
            assert np.max(np.abs(split - dense)) <= 1e-11 * np.max(np.abs(dense))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            fast = find_critical_speeds(family, 5.0, 150.0, scan="adaptive")
            twin = find_critical_speeds(family, 5.0, 150.0, scan="adaptive", decouple=False)
        assert fast.status == twin.status
        assert [c.speed for c in fast.crossings] == pytest.approx([c.speed for c in twin.crossings], abs=1e-9)
        assert [c.frequency_hz for c in fast.crossings] == pytest.approx([c.frequency_hz for c in twin.crossings],
                                                                         rel=1e-9)
        for c, d in zip(fast.crossings, twin.crossings):  # the same mode shape (normalised alike)
            assert np.allclose(c.mode, d.mode, rtol=0.0, atol=1e-8)
        compared += len(fast.crossings)
    assert compared >= 2
    # a coupling of 1e-6 is physics, not noise: one group, the whole matrix
    coupled, _ = _two_groups(rng, 1e-6)
    assert len(coupled.decoupled_blocks(5.0, 150.0)) == 1
