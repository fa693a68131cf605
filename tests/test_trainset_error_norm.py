"""The compiled integrator's per-car error norm (simulate_compiled(error_norm="car")).

References, each independent of the kernel: the norm written out in NumPy (largest over the
groups of each group's RMS of h sum_j E_j K_j scaled by atol + rtol max(|y|, |y_new|)), the
wheelset integrator's whole-state norm (_rk_error_norm, SciPy's RK45 norm) for one group, and
the inequality RMS(all) <= max over groups of RMS(group) (the whole state's mean square is the
groups' mean squares weighted by their sizes), which makes the per-car norm the stricter one.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import RK45

from vehicle_cases import CONE_CAR

from native_model.vehicle.compiled_kernels import _group_error_norm
from native_model.vehicle.compiled_simulation import car_groups, simulate_compiled
from native_model.vehicle.model import vehicle_model
from native_model.wheelset.compiled_kernels import _rk_error_norm
from railcore.case_file import case_from_mapping
from test_trainset import SOFT, trainset

E = np.ascontiguousarray(RK45.E, dtype=float)


def _numpy_norm(K, y, y_new, h, atol, rtol, group):
    err = h * (E @ K) / (atol + rtol * np.maximum(np.abs(y), np.abs(y_new)))
    return max(np.sqrt(np.mean(err[group == g] ** 2)) for g in np.unique(group))


def test_group_norm_against_numpy_and_the_whole_state_norm():
    rng = np.random.default_rng(4)
    for n, n_groups in ((7, 1), (40, 3), (120, 20)):
        K = rng.normal(size=(7, n)) * rng.uniform(1e-3, 1e3, n)
        y, y_new = rng.normal(size=n), rng.normal(size=n)
        group = np.sort(rng.integers(0, n_groups, n)) if n_groups > 1 else np.zeros(n, np.int64)
        group = np.searchsorted(np.unique(group), group).astype(np.int64)  # no empty group
        ng = int(group.max()) + 1
        h, atol, rtol = 1e-3, 1e-9, 1e-6
        got = _group_error_norm(E, np.ascontiguousarray(K), y, y_new, h, atol, rtol, group, ng, np.empty(2 * ng))
        # rounding of a sum of n squares: 1e-13 relative is 10^3 above it
        assert got == pytest.approx(_numpy_norm(K, y, y_new, h, atol, rtol, group), rel=1e-13)
        whole = _rk_error_norm(E, np.ascontiguousarray(K), y, y_new, h, atol, rtol)
        if ng == 1:
            assert got == whole  # the same function
        else:
            assert got >= whole * (1.0 - 1e-14)


def test_car_groups_follow_the_body_names():
    model = vehicle_model(trainset(2, **SOFT, c_yd=5e4))
    group, n_groups = car_groups(model)
    assert n_groups == 2 and group.size == 2 * model.n_dof + len(model.dampers)
    for i, name in enumerate(model.coordinates):
        assert group[i] == group[model.n_dof + i] == int(name.startswith("c2."))
    for k, d in enumerate(model.dampers):
        assert group[2 * model.n_dof + k] == int(d.lower.startswith("c2."))


def test_one_vehicle_runs_the_same_steps_with_either_norm_and_bad_input_is_refused():
    model = vehicle_model(case_from_mapping(dict(CONE_CAR), "cone_car.toml"))
    kw = dict(y0=2e-3, t_end=0.05, rtol=1e-6, atol=1e-9, derived=False)
    a = simulate_compiled(model, 50.0, **kw)
    b = simulate_compiled(model, 50.0, error_norm="car", **kw)
    assert a.stats["nfev"] == b.stats["nfev"]
    np.testing.assert_array_equal(a.q, b.q)
    with pytest.raises(ValueError, match="error_norm"):
        simulate_compiled(model, 50.0, error_norm="cars", **kw)
