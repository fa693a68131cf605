"""Internal first-order states (a Maxwell yaw damper's dashpot elongation) in the linear system.

A mass m on a spring k and a Maxwell element (spring k_s in series with a dashpot c):

    m q'' + (k + k_s) q - k_s s = 0,     c s' = k_s (q - s),

has the characteristic polynomial m lambda^3 + m (k_s / c) lambda^2 + (k + k_s) lambda
+ k k_s / c = 0 (eliminate s). Its roots, from numpy.roots, are the independent check of the
(2n + m) state matrix; 1e-10 relative is many digits above the rounding of a 3x3 eigenproblem.
"""

import numpy as np
import pytest

from railcore.critical_speed import find_critical_speeds
from railcore.linear_system import FirstOrderStates, LaurentSpeedFamily, LinearSystem

m, k, k_s, c = 2.0, 50.0, 300.0, 40.0


def maxwell_system(V=1.0):
    fo = FirstOrderStates(("damper",), F=[[-k_s]], G=[[k_s / c]], H=[[0.0]], E=[[-k_s / c]])
    return LinearSystem([[m]], [[0.0]], [[k + k_s]], ("q",), V, fo)


def test_state_matrix_roots_match_the_characteristic_polynomial():
    lam = np.sort_complex(np.linalg.eigvals(maxwell_system().state_matrix()))
    roots = np.sort_complex(np.roots([m, m * k_s / c, k + k_s, k * k_s / c]))
    assert maxwell_system().n_states == 3
    np.testing.assert_allclose(lam, roots, rtol=1e-10)


def test_stiff_dashpot_is_a_parallel_spring_and_soft_one_removes_it():
    """c -> infinity: the series spring acts alone (omega^2 = (k + k_s)/m); c -> 0: only k."""
    for c_, omega2 in ((1e9, (k + k_s) / m), (1e-9, k / m)):
        fo = FirstOrderStates(("d",), F=[[-k_s]], G=[[k_s / c_]], H=[[0.0]], E=[[-k_s / c_]])
        lam = np.linalg.eigvals(LinearSystem([[m]], [[0.0]], [[k + k_s]], ("q",), 1.0, fo).state_matrix())
        osc = lam[np.abs(lam.imag) > 0]
        np.testing.assert_allclose(np.abs(osc.imag) ** 2, omega2, rtol=1e-6)


def test_laurent_family_carries_the_states_and_the_search_accepts_them():
    """C(V) = 1 - 0.5 V (N s/m) alone would destabilize the oscillator at V = 2 m/s; the Maxwell
    dashpot adds damping and moves the crossing up. The search must find the crossing of the
    augmented 3-state system: zero growth there, decay just below and growth just above."""
    fo = FirstOrderStates(("d",), F=[[-k_s]], G=[[k_s / c]], H=[[0.0]], E=[[-k_s / c]])
    fam = LaurentSpeedFamily(M=[[m]], C0=[[1.0]], C_inv=[[0.0]], C_lin=[[-0.5]], K0=[[k + k_s]],
                             K_inv=[[0.0]], K_lin=[[0.0]], coordinates=("q",), first_order=fo)
    assert fam.state_matrix(3.0).shape == (3, 3)
    np.testing.assert_allclose(fam.state_matrix(3.0), fam.at(3.0).state_matrix(), rtol=0, atol=1e-12)
    res = find_critical_speeds(fam, 1.0, 100.0, n_scan=30, coordinate_pair=("q", "q"))
    V = res.critical_speed.speed
    lam = np.linalg.eigvals(fam.state_matrix(V))
    assert abs(np.max(lam.real)) < 1e-6
    assert np.max(np.linalg.eigvals(fam.state_matrix(0.99 * V)).real) < 0 < np.max(
        np.linalg.eigvals(fam.state_matrix(1.01 * V)).real)


def test_shape_errors_are_named():
    with pytest.raises(ValueError, match="F must be n x 1"):
        FirstOrderStates(("d",), F=[[1.0, 2.0]], G=[[1.0]], H=[[0.0]], E=[[-1.0]])
    fo = FirstOrderStates(("d",), F=[[1.0], [1.0]], G=[[1.0, 0.0]], H=[[0.0, 0.0]], E=[[-1.0]])
    with pytest.raises(ValueError, match="couple to 2 coordinates"):
        LinearSystem([[m]], [[0.0]], [[k]], ("q",), 1.0, fo)
