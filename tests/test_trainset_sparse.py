"""Trainsets at large N (docs/trainsets.md, "Large N"): the block assembly (T11-T13) against the
dense whole-trainset linearization entry by entry, and the least-damped search (T7-T10) against the
dense search: the same g(V) at every scan speed and the same crossings to 1e-6 relative."""

from __future__ import annotations

import numpy as np
import pytest

from railcore.critical_speed import find_critical_speeds
from railcore.errors import ModelError
from tests.test_trainset import CAR, SOFT, trainset


class _Dense:
    """The sparse family's A(V) densely: the dense search's input (the same matrices)."""

    def __init__(self, family):
        self.family, self.coordinates, self.n_states = family, family.coordinates, family.n_states

    def state_matrix(self, V):
        return self.family.dense_state_matrix(V)


@pytest.mark.parametrize("n", [2, 3])
def test_block_assembly_equals_the_dense_trainset_linearization(n):
    """A(V) of (T11)-(T13) equals the compiled family of the whole trainset (one forest, every
    coupler element and inter-car damper differenced with the cars) entry by entry, to 1e-9 of
    max|A| (both are differences of the same kernel, each 1e-11 of ||K|| from the complex step);
    and the couplers' blocks alone (T13) equal the dense K, C minus the cars' own, to 1e-8 of the
    coupler's largest entry (what a wrong arm or sign would change by O(1))."""
    from native_model.vehicle.compiled_linearization import compiled_speed_family
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.trainset_linearization import coupler_blocks, trainset_sparse_family
    from railcore.vehicle_assembly import assemble_trainset

    case = trainset(n, **SOFT, c_yd=5e4)  # lateral, yaw pair and inter-car yaw dampers
    sparse, info = trainset_sparse_family(case, info=True)
    assert info.distinct_cars == 1 and info.car_of == (0,) * n
    dense = compiled_speed_family(vehicle_model(case), reference="centred")
    assert sparse.n_states == dense.n_states and sparse.coordinates == dense.coordinates
    for V in (20.0, 108.0):
        As, Ad = sparse.dense_state_matrix(V), dense.state_matrix(V)
        assert np.max(np.abs(As - Ad)) <= 1e-9 * np.max(np.abs(Ad))
    # the couplers' K, C against the dense ones less the cars' own blocks (T13), and that they are
    # not trivially zero
    cpl = coupler_blocks(assemble_trainset(case.vehicle, case.kinematics))
    car = info.families[0]
    k = car.n_dof
    V = 60.0
    for X, Xd, Xcar in ((cpl.K, dense.stiffness(V), car.stiffness(V)), (cpl.C, dense.damping(V), car.damping(V))):
        rest = Xd.copy()
        for i in range(n):
            rest[i * k:(i + 1) * k, i * k:(i + 1) * k] -= Xcar
        X = X.toarray()
        assert np.max(np.abs(X)) >= 1e5  # k_y l^2 and k_psi scale
        assert np.max(np.abs(X - rest)) <= 1e-8 * np.max(np.abs(X))


@pytest.mark.parametrize("n, manchester", [(2, False), (5, True)])
def test_sparse_search_equals_the_dense_search(n, manchester):
    """The least-damped search (seeded shift-invert) finds g(V) = max Re lambda of the dense
    eigenvalues at every scan speed (1e-9 1/s: both are the same eigenvalue to ARPACK's and
    LAPACK's rounding, measured 1.6e-13) and the same crossings to 1e-6 relative (both refined to
    1e-9 m/s; measured 1e-12 relative on manchester_trainset_3's cars, N = 2, 5, 10). The
    Manchester cars with yaw couplers 2000 times stiffer (k_psi 1e9 N m/rad): their carbodies hunt
    collectively (85.51 m/s at N = 5 against 96.70 for the chosen couplers), a mode that the 3-car
    sub-train has well inside the seed depth, found only through its light damping (the seeding
    by damping ratio; without it the search gave 90.22 m/s)."""
    from native_model.vehicle.trainset_linearization import trainset_seeds, trainset_sparse_family
    from railcore.sparse_critical_speed import find_critical_speeds_sparse

    if manchester:
        from validation.trainset_studies import _trainset

        case = _trainset(n, {"coupler.k_psi": 1e9})
    else:
        case = trainset(n, **SOFT)
    family, info = trainset_sparse_family(case, info=True)
    pair = ("c1.w1.y", "c1.w1.psi")
    s = case.speed
    sparse = find_critical_speeds_sparse(family, s.V_min, s.V_max, seeds=trainset_seeds(case, info), n_scan=8,
                                         tol=1e-9, coordinate_pair=pair)
    dense = find_critical_speeds(_Dense(family), s.V_min, s.V_max, n_scan=8, tol=1e-9, coordinate_pair=pair)
    assert np.max(np.abs(sparse.scan_growth - dense.scan_growth)) <= 1e-9
    assert len(sparse.crossings) == len(dense.crossings) >= 1
    for a, b in zip(sparse.crossings, dense.crossings):
        assert a.direction == b.direction
        assert a.speed == pytest.approx(b.speed, rel=1e-6)
        assert a.frequency_hz == pytest.approx(b.frequency_hz, rel=1e-6)


def test_distinct_cars_share_nothing_and_a_car_case_is_refused():
    """Cars that differ (a steeper wheelset on c2) get their own linearization (two families, and
    the assembly still equals the dense one); a case that is not a trainset is refused by name."""
    import copy

    from native_model.vehicle.compiled_linearization import compiled_speed_family
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.trainset_linearization import trainset_sparse_family
    from tests.test_trainset import single_car

    car = copy.deepcopy(CAR)
    car["c2"] = {"wheelset": {"w1": {"gamma": 0.2}}}
    case = trainset(3, car, **SOFT)
    family, info = trainset_sparse_family(case, info=True)
    assert info.distinct_cars == 2 and info.car_of == (0, 1, 0)
    Ad = compiled_speed_family(vehicle_model(case), reference="centred").state_matrix(80.0)
    assert np.max(np.abs(family.dense_state_matrix(80.0) - Ad)) <= 1e-9 * np.max(np.abs(Ad))
    with pytest.raises(ModelError, match="block assembly is for trainsets"):
        trainset_sparse_family(single_car())


@pytest.mark.parametrize("n", [2, 3, 5])
def test_component_synthesis_search_equals_the_dense_and_the_arnoldi_search(n):
    """The component mode synthesis search (T14-T17) on manchester_trainset_3's cars finds the same
    crossings as the dense search on the same matrices and as the seeded Arnoldi search (its twin),
    to 1e-6 relative (all refined to 1e-9 m/s; measured 1e-11 relative), and g(V) at every scan
    speed equal to the dense eigenvalues' largest real part to 1e-9 1/s (the refinement stops at a
    residual 1e-12 of ||A||_1 in the balanced coordinates: 1e-11 1/s or less here)."""
    from native_model.vehicle.trainset_linearization import trainset_seeds, trainset_sparse_family
    from railcore.sparse_critical_speed import find_critical_speeds_cms, find_critical_speeds_sparse
    from validation.trainset_studies import _trainset

    case = _trainset(n)
    family, info = trainset_sparse_family(case, info=True)
    pair = ("c1.w1.y", "c1.w1.psi")
    s = case.speed
    cms = find_critical_speeds_cms(family, s.V_min, s.V_max, n_scan=8, tol=1e-9, coordinate_pair=pair)
    dense = find_critical_speeds(_Dense(family), s.V_min, s.V_max, n_scan=8, tol=1e-9, coordinate_pair=pair)
    arnoldi = find_critical_speeds_sparse(family, s.V_min, s.V_max, seeds=trainset_seeds(case, info), n_scan=8,
                                          tol=1e-9, coordinate_pair=pair)
    assert np.max(np.abs(cms.scan_growth - dense.scan_growth)) <= 1e-9
    assert len(cms.crossings) == len(dense.crossings) == len(arnoldi.crossings) >= 1
    for a, b, c in zip(cms.crossings, dense.crossings, arnoldi.crossings):
        assert a.direction == b.direction == c.direction
        assert a.speed == pytest.approx(b.speed, rel=1e-6)
        assert a.speed == pytest.approx(c.speed, rel=1e-6)
        assert a.frequency_hz == pytest.approx(b.frequency_hz, rel=1e-6)


def test_component_synthesis_finds_the_carbodies_collective_mode():
    """Five Manchester cars with yaw couplers 2000 times the case's (k_psi 1e9 N m/rad): the
    critical mode is the carbodies' collective hunting (85.51 m/s against 96.70 with the chosen
    couplers; the car alone hunts with its bogies at 96.74), a mode the couplers make. The car
    blocks carry the couplers' own stiffness, so their modes include it; the synthesis finds the
    dense search's crossings (1e-6 relative) and V_cr below 90 m/s (a search that kept only the
    bogie-hunting clusters would give about 96.7)."""
    from native_model.vehicle.trainset_linearization import trainset_sparse_family
    from railcore.sparse_critical_speed import find_critical_speeds_cms
    from validation.trainset_studies import _trainset

    case = _trainset(5, {"coupler.k_psi": 1e9})
    family = trainset_sparse_family(case)
    pair = ("c1.w1.y", "c1.w1.psi")
    s = case.speed
    cms = find_critical_speeds_cms(family, s.V_min, s.V_max, n_scan=8, tol=1e-9, coordinate_pair=pair)
    dense = find_critical_speeds(_Dense(family), s.V_min, s.V_max, n_scan=8, tol=1e-9, coordinate_pair=pair)
    assert len(cms.crossings) == len(dense.crossings) >= 1
    for a, b in zip(cms.crossings, dense.crossings):
        assert a.speed == pytest.approx(b.speed, rel=1e-6)
    assert cms.critical_speed.speed < 90.0


def test_balancing_makes_the_cluster_well_conditioned():
    """The balancing (T16) is a similarity (S^-1 A S has the eigenvalues of A: the rightmost equal to
    1e-10 of |lambda|), and it is what keeps the hunting cluster well conditioned: the condition
    number ||w|| ||v|| / |w^H v| of the rightmost eigenvalue grows with N in A (measured 58.5, 91.4
    and 424 for 5, 10 and 20 cars at 96.7 m/s: the chain's couplings are unequal both ways) and stays
    at the car's level in S^-1 A S (50.4, 50.3, 50.3). Checked for 5 and 10 cars: A's grows by more
    than 30 %, the balanced one's changes by less than 5 % and is below A's."""
    import scipy.linalg as sl

    from native_model.vehicle.trainset_linearization import trainset_sparse_family
    from railcore.sparse_critical_speed import ComponentSpace, _balanced, component_clusters
    from validation.trainset_studies import _trainset

    def rightmost_condition(M):
        lam, W, R = sl.eig(M.toarray(), left=True, right=True)
        k = int(np.argmax(lam.real))
        w, v = W[:, k], R[:, k]
        return lam[k], np.linalg.norm(w) * np.linalg.norm(v) / abs(np.vdot(w, v))

    kappa = {}
    for n in (5, 10):
        space = ComponentSpace(trainset_sparse_family(_trainset(n)))
        Ap = space.matrix(96.7)
        c = max(component_clusters(space, Ap), key=lambda c: c.rightmost.real)
        (lam_a, kappa_a), (lam_s, kappa_s) = rightmost_condition(Ap), rightmost_condition(_balanced(Ap, c.scale))
        assert abs(lam_a - lam_s) <= 1e-10 * abs(lam_a)
        kappa[n] = (kappa_a, kappa_s)
    assert kappa[10][0] > 1.3 * kappa[5][0]
    assert abs(kappa[10][1] / kappa[5][1] - 1.0) < 0.05
    assert kappa[10][1] < kappa[10][0] and kappa[5][1] < kappa[5][0]
