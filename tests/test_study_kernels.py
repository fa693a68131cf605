"""The linearization's batched kernel calls a study's samples rely on (docs/studies.md, "Cost"):
``_Kernel.rows`` evaluates the compiled forward dynamics at every perturbed state in one call of
``_vdynamics_rows`` instead of one Python call per row; it must be bit for bit its twin
``_Kernel.rows_each``, at the centred pose and about a non-centred state, at several speeds.
"""

from __future__ import annotations

import numpy as np

from native_model.vehicle.compiled_linearization import _Kernel
from native_model.vehicle.model import vehicle_model
from railcore.case_file import load_case


def test_kernel_rows_in_one_call_equal_one_call_per_row_bit_for_bit():
    model = vehicle_model(load_case("manchester_car"))
    n, m = model.n_dof, len(model.dampers)
    rng = np.random.default_rng(11)
    for q_ref in (np.zeros(n), 1e-4 * rng.standard_normal(n)):
        kernel = _Kernel(model, q_ref)
        x0 = np.concatenate([q_ref, np.zeros(n + m)])
        X = x0 + 1e-5 * rng.standard_normal((37, 2 * n + m))
        for V in (20.0, 55.6, 111.2):
            batched, each = kernel.rows(X, V), kernel.rows_each(X, V)
            assert batched.shape == (37, n + m)
            assert np.array_equal(batched, each)
            # a row is the single evaluation (the kernel's __call__) of that state
            assert np.array_equal(batched[5], kernel(X[5], V))
        # the rows differ from state to state (not one row repeated)
        assert not np.array_equal(batched[0], batched[1])
