"""Mode tracking across a speed scan and mode names (railcore.mode_tracking)."""

import numpy as np
import pytest

from railcore.mode_tracking import conjugate_partners, mac_matrix, name_modes, track_modes


def shuffled(rows, rng):
    """Each row in a random order, with the permutation applied (columns = true branches)."""
    perms = [rng.permutation(rows.shape[1]) for _ in rows]
    return np.array([r[p] for r, p in zip(rows, perms)]), perms


def test_mac_parallel_orthogonal_and_zero():
    a = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], complex)
    b = np.array([[2j, 0.0, 1.0], [0.0, -3.0, 1.0]], complex)
    m = mac_matrix(a, b)
    assert m[0, 0] == pytest.approx(1.0) and m[1, 1] == pytest.approx(1.0)
    assert m[0, 1] == 0.0 and m[0, 2] == pytest.approx(0.5)
    assert mac_matrix(a[:, 2:], b)[0].tolist() == [0.0, 0.0, 0.0]


def test_two_branches_crossing_head_on_keep_their_identity():
    # nearest-neighbour matching bounces them off each other at the crossing (t = 1)
    t = np.linspace(0.0, 2.0, 21)
    rows = np.column_stack([-1 + 1j * (1 + t), -1 + 1j * (3 - t), -5.0 + 0 * t])
    got, _ = shuffled(rows, np.random.default_rng(1))
    got[0] = rows[0]
    tracked = np.take_along_axis(got, track_modes(got, speeds=t), axis=1)
    np.testing.assert_array_equal(tracked, rows)


def test_branches_through_the_same_point_separated_by_their_shapes():
    # the branches touch tangentially at t = 1: the extrapolation alone bounces them back
    t = np.linspace(0.0, 2.0, 21)
    rows = np.column_stack([-1 + 1j * t + (t - 1) ** 2, -1 + 1j * t - (t - 1) ** 2])
    shapes = np.repeat(np.array([[[1.0, 0.2], [0.1, 1.0]]], complex), t.size, axis=0)
    rng = np.random.default_rng(2)
    got, perms = shuffled(rows, rng)
    got_shapes = np.array([s[:, p] for s, p in zip(shapes, perms)])
    got[0], got_shapes[0] = rows[0], shapes[0]
    order = track_modes(got, got_shapes, t)
    np.testing.assert_array_equal(np.take_along_axis(got, order, axis=1), rows)
    without = np.take_along_axis(got, track_modes(got, speeds=t), axis=1)
    assert not np.array_equal(without, rows)


def test_crossing_real_branches_keep_their_identity():
    V = np.linspace(5.0, 50.0, 10)
    rows = np.column_stack([-100.0 / V, -0.2 * V])  # cross at V = 22.4 m/s
    got = rows[:, ::-1].copy()
    got[0] = rows[0]
    np.testing.assert_array_equal(np.take_along_axis(got, track_modes(got, speeds=V), axis=1), rows)


def test_bad_shapes_rejected():
    with pytest.raises(ValueError):
        track_modes(np.zeros((3, 2), complex), np.zeros((3, 2, 3), complex))


def test_names_and_conjugate_pairs():
    V = np.linspace(5.0, 100.0, 20)
    hunting = -1.0 + 0.02 * V + 1j * 0.4 * V
    creep = -5000.0 / V + 0j
    slow = -0.05 * V + 0j
    lam = np.column_stack([hunting, np.conj(hunting), creep, slow])
    shapes = np.zeros((V.size, 3, 4), complex)
    shapes[:, 1, :2] = 1.0          # y
    shapes[:, 2, :2] = 0.4j         # psi
    shapes[:, 2, 2] = 1.0           # yaw dominated
    shapes[:, 0, 3] = 1.0           # x
    np.testing.assert_array_equal(conjugate_partners(lam), [1, 0, -1, -1])
    names = name_modes(V, lam, shapes, ("x", "y", "psi"), [50.0], [complex(hunting[np.argmin(abs(hunting.real))])])
    assert names == ["hunting", "hunting", "creep-damped yaw", "longitudinal"]
    # a creep-damped pair that moves y and psi alike (S1002/UIC60) names both
    coupled = np.column_stack([creep + 10j, creep - 10j])
    both = np.zeros((V.size, 3, 2), complex)
    both[:, 1:, :] = [[0.69], [0.73]]
    assert name_modes(V, coupled, both, ("x", "y", "psi")) == ["creep-damped lateral-yaw"] * 2
    # without a crossing and without shapes: from the eigenvalues alone, repeats numbered
    names = name_modes(V, np.column_stack([lam, slow]), None, ())
    assert names == ["oscillatory", "oscillatory", "creep-damped real", "real", "real 2"]
