"""What the fast linear critical speed shares and restricts (docs/vehicle_model.md, "Fast
linearization and search"), each held to the plain computation it replaces: the connected
components of the state coupling against scipy's, the groups' state matrices against slices of the
whole one, the planned difference batches against one column at a time, the wheelsets' shared
linkage builds against their own builds."""

import dataclasses

import numpy as np
import pytest

from railcore.case_file import load_case
from railcore.linear_system import LaurentSpeedFamily, _components


def test_components_equal_scipys_connected_components():
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(11)
    for _ in range(300):
        N = int(rng.integers(1, 90))
        coupled = rng.random((N, N)) < rng.choice([0.002, 0.02, 0.05, 0.3])
        coupled |= coupled.T
        perm = rng.permutation(N)
        coupled = coupled[np.ix_(perm, perm)]
        groups = _components(coupled)
        count, label = connected_components(coupled, directed=False)
        expected = sorted((np.flatnonzero(label == k) for k in range(count)), key=lambda g: g[0])
        assert len(groups) == count
        for g, e in zip(groups, expected):
            assert np.array_equal(g, e)


def test_group_state_matrices_are_the_whole_matrix_sliced_bit_for_bit():
    rng = np.random.default_rng(5)
    n = 5
    z = np.zeros((n, n))
    family = LaurentSpeedFamily(M=np.eye(n) + 0.1 * np.diag(rng.random(n)), C0=rng.normal(size=(n, n)),
                                C_inv=rng.normal(size=(n, n)), C_lin=z, K0=rng.normal(size=(n, n)), K_inv=z,
                                K_lin=rng.normal(size=(n, n)), coordinates=tuple(f"q{i}" for i in range(n)))
    groups = (np.array([0, 3, 4, 7]), np.array([1, 2, 5, 6, 8, 9]))
    for V in (3.0, 41.7, 150.0):
        A = family.state_matrix(V)
        for g, f in zip(groups, family.group_state_matrices(groups)):
            assert np.array_equal(f(V), A[np.ix_(g, g)])


def test_planned_differences_equal_one_column_at_a_time():
    # the batches (V10: bodies with disjoint neighbourhoods perturbed together, scattered by index
    # arrays) against each column differenced alone by its own stencil: the same J to rounding
    # (1e-12 of its largest entry; measured ~1e-16: the columns that share a direction do not
    # enter each other's rows)
    from native_model.vehicle import compiled_linearization as cl
    from native_model.vehicle.model import vehicle_model

    model = vehicle_model(load_case("manchester_bogie"))
    n = model.n_dof
    x0 = np.zeros(2 * n)
    jac = cl._Jacobians(model, x0)
    V = 30.0
    J = jac.at(V)
    kernel, f0 = jac.kernel, jac.kernel(x0, V)
    single = np.zeros_like(J)
    for b, part in enumerate(model.parts):
        for k, col in enumerate(jac.structure.index[b]):
            for shift, stencil, step in ((0, cl._position_class(part, k), None), (n, cl._velocity_class(part, k), 1.0)):
                d = np.zeros(2 * n)
                d[col + shift] = 1.0
                h = cl._POSITION_STEPS[stencil] if step is None else step
                single[:, col + shift] = cl._difference(kernel, x0, V, d, stencil, h, f0)
    assert np.max(np.abs(J - single)) <= 1e-12 * np.max(np.abs(single))
    # a second model of the same structure reuses the plan and gives the same J bit for bit
    again = cl._Jacobians(vehicle_model(load_case("manchester_bogie")), x0)
    assert again.structure is jac.structure
    assert np.array_equal(again.at(V), J)


def test_equal_wheelsets_share_one_linkage_build_and_a_different_one_does_not():
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.wheelset_linkage import wheelset_submodel

    case = load_case("manchester_car")
    wheelsets = list(case.vehicle.wheelsets)
    wheelsets[2] = dataclasses.replace(wheelsets[2], m_w=1.1 * wheelsets[2].m_w)
    uneven = dataclasses.replace(case, vehicle=dataclasses.replace(case.vehicle, wheelsets=tuple(wheelsets)))
    for c, shared in ((case, 1), (uneven, 2)):
        model = vehicle_model(c)
        parts = [p for p in model.parts if p.is_wheelset]
        assert len({id(p.wheelset.chain) for p in parts}) == shared
        for p in parts:  # every field as the wheelset's own build gives it
            own = wheelset_submodel(c.vehicle, p.body.index, c.kinematics, model.forces, c.speed, c.name)
            got = p.wheelset
            assert repr(got.case) == repr(own.case)
            assert got.case.name == f"{c.name}.w{p.body.index}"
            assert (got.z_ref, got.rolling_radius, got.side_creep, got.forces) == \
                (own.z_ref, own.rolling_radius, own.side_creep, own.forces)
            assert type(got.kinematics) is type(own.kinematics)
            assert got.kinematics.table is own.kinematics.table
            assert [(lk.mass, lk.inertia.tolist()) for lk in got.chain.links] == \
                [(lk.mass, lk.inertia.tolist()) for lk in own.chain.links]


@pytest.mark.parametrize("name", ["manchester_bogie"])
def test_the_family_of_a_rebuilt_model_is_the_same_bit_for_bit(name):
    from native_model.vehicle.compiled_linearization import compiled_speed_family
    from native_model.vehicle.model import vehicle_model

    a = compiled_speed_family(vehicle_model(load_case(name)))
    b = compiled_speed_family(vehicle_model(load_case(name)))
    for attr in ("M", "C0", "C_inv", "C_lin", "K0", "K_inv", "K_lin"):
        assert np.array_equal(getattr(a, attr), getattr(b, attr))


def test_assignment_is_the_hungarian_methods():
    # the shortcut (each row's strict minimum in its own column) against linear_sum_assignment on
    # permutation-like costs (where it applies), rounded costs (ties), NaN (refused by both) and inf
    from scipy.optimize import linear_sum_assignment

    from railcore.mode_tracking import assignment

    rng = np.random.default_rng(2)
    shortcut = 0
    for t in range(2000):
        m = int(rng.integers(1, 40))
        cost = rng.random((m, m))
        if t % 2 == 0:
            cost = 1e-3 * cost - np.eye(m)[rng.permutation(m)]
        if t % 7 == 0:
            cost = np.round(cost, 1)
        if t % 11 == 0:
            cost[rng.integers(m), rng.integers(m)] = np.nan
        if t % 13 == 0:
            cost[rng.integers(m), rng.integers(m)] = np.inf
        try:
            expected = linear_sum_assignment(cost)
        except ValueError:
            with pytest.raises(ValueError):
                assignment(cost)
            continue
        rows, cols = assignment(cost)
        assert np.array_equal(rows, expected[0]) and np.array_equal(cols, expected[1])
        shortcut += t % 2 == 0 and t % 7 and t % 11 and t % 13
    assert shortcut > 500  # the shortcut's case was drawn
