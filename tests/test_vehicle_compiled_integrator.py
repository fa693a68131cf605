"""The compiled vehicle integrator's options against their exact twins.

- ``crossing="dense"`` (a step that carries a wheelset across a contact jump is accepted up to the
  crossing on its dense output) against ``crossing="redo"`` (the step is redone up to the
  crossing) and both against a run at rtol 1e-10: the same accuracy, fewer evaluations.
- ``loads="fast"`` (the normal-load passes on once-inverted 3 x 3 systems) against the plain loop
  at random states on irregular track: the same fixed point, pass for pass.
"""

from __future__ import annotations

import numpy as np
import pytest

from native_model.vehicle import compiled_kernels as vk
from native_model.vehicle.compiled_simulation import compiled, simulate_compiled
from native_model.vehicle.dynamics import TOL, static_normal_loads
from native_model.vehicle.model import vehicle_model
from railcore.case_file import load_case


def _lateral(r):
    return np.array([r.lateral(w) for w in ("w1", "w2")])


def test_dense_crossings_are_as_accurate_as_redone_steps():
    # the S1002 bogie from 3 mm at 60 m/s crosses the +-0.209 mm jumps 13 times in 0.3 s
    case = load_case("manchester_bogie")
    model = vehicle_model(case, forces=case.contact_forces)
    kw = dict(y0=3e-3, t_end=0.3, derived=False)
    ref = simulate_compiled(model, 60.0, rtol=1e-10, atol=1e-13, crossing="redo", **kw)
    scale = np.abs(_lateral(ref)).max()
    for rtol in (1e-4, 1e-6):
        redo = simulate_compiled(model, 60.0, rtol=rtol, atol=rtol * 1e-3, crossing="redo", **kw)
        dense = simulate_compiled(model, 60.0, rtol=rtol, atol=rtol * 1e-3, crossing="dense", **kw)
        assert dense.stats["crossing"] == "dense" and redo.stats["crossing"] == "redo"
        assert dense.stats["breakpoint_crossings"] == redo.stats["breakpoint_crossings"] >= 10
        assert dense.stats["cut_backs"] == 0 and redo.stats["cut_backs"] >= 10
        assert dense.stats["nfev"] < redo.stats["nfev"]
        e_redo = np.abs(_lateral(redo) - _lateral(ref)).max() / scale
        e_dense = np.abs(_lateral(dense) - _lateral(ref)).max() / scale
        # the global error of a 5(4) pair run at rtol is some rtol (seen 0.06-0.11 rtol for both);
        # the dense output is of order 4 on a step the error estimate accepted, so the landing on
        # the crossing adds an error of the step's own order: the two within 50 % of each other
        # and both within 1 rtol (a lost order at the crossings would be ~rtol^(4/5), 6-16 rtol)
        assert e_dense <= rtol and e_redo <= rtol
        assert e_dense <= 1.5 * e_redo + 1e-3 * rtol
        # and the two twins within their own errors of each other
        assert np.abs(_lateral(dense) - _lateral(redo)).max() / scale <= 2.0 * rtol


def test_bad_crossing_and_loads_options_are_refused():
    case = load_case("manchester_bogie")
    model = vehicle_model(case, forces=case.contact_forces)
    with pytest.raises(ValueError, match="crossing must be one of 'redo', 'dense'"):
        simulate_compiled(model, 60.0, t_end=0.01, crossing="interpolate")
    with pytest.raises(ValueError, match="loads must be one of 'plain', 'fast'"):
        simulate_compiled(model, 60.0, t_end=0.01, loads="newton")


def test_fast_load_passes_equal_the_plain_loop_on_irregular_track():
    from validation.ride_runs import build_track

    case = load_case("manchester_car")
    model = vehicle_model(case, forces=case.contact_forces)
    cv = compiled(model)
    assert cv.loads_iterate  # Shen-Hedrick-Elkins: the loads feed back into the creep forces
    track = build_track("german_high", length=200.0, seed=0).track
    T = cv.track_arrays(track)
    rng = np.random.default_rng(1)
    n, nw, nd = model.n_dof, cv.n_wheelsets, cv.n_dampers
    passes = []
    for _ in range(30):
        q, qd = 1e-3 * rng.standard_normal(n), 1e-2 * rng.standard_normal(n)
        for i in cv.y_index:  # over the table, across the S1002 jumps
            q[i] = rng.uniform(-6e-3, 6e-3)
        state = np.concatenate([q, qd, 1e-4 * rng.standard_normal(nd)])
        # a start 5 % off the static loads: 4-9 passes to the 1e-9 stopping rule
        guess = np.ascontiguousarray(static_normal_loads(model) * (1.0 + 0.05 * rng.standard_normal((nw, 2))))
        x = rng.uniform(20.0, 150.0)
        out = []
        for solve in (1, 2):  # the plain loop, the fast passes
            qdd, wout, sdot, force = np.empty(n), np.empty((nw, 7)), np.empty(nd), np.empty(nd)
            vk._vdynamics_t(state, 50.0, cv.regions(q), cv.arrays, guess.copy(), solve, qdd, wout, sdot, force,
                            T[0], T[1], T[2], x, 0.0, True)
            out.append((qdd, wout))
        (qa, wa), (qb, wb) = out
        assert np.all(wa[:, 4] == 1.0) and np.all(wb[:, 4] == 1.0)  # both converged
        # pass for pass the same iteration: the same passes, the same loads to rounding (seen
        # 5e-16 of the largest), far inside the stopping rule's 1e-9
        np.testing.assert_array_equal(wa[:, 3], wb[:, 3])
        assert np.abs(wa[:, :2] - wb[:, :2]).max() <= 1e-3 * TOL * np.abs(wa[:, :2]).max()
        assert np.abs(qa - qb).max() <= 1e-12 * np.abs(qa).max()
        assert np.abs(wa[:, 5:7] - wb[:, 5:7]).max() <= 1e-12 * np.abs(wa[:, 5:7]).max()
        passes.append(wa[:, 3].max())
    assert max(passes) >= 4  # the iteration did iterate


def test_fast_loads_run_equals_the_plain_run():
    case = load_case("manchester_bogie")
    model = vehicle_model(case, forces=case.contact_forces)
    a = simulate_compiled(model, 60.0, y0=3e-3, t_end=0.3, rtol=1e-6, atol=1e-9, loads="plain")
    b = simulate_compiled(model, 60.0, y0=3e-3, t_end=0.3, rtol=1e-6, atol=1e-9, loads="fast")
    assert a.stats["nfev"] == b.stats["nfev"]
    scale = np.abs(_lateral(a)).max()
    # rounding differences only (the inverse instead of the elimination), carried over 0.3 s
    assert np.abs(_lateral(a) - _lateral(b)).max() <= 1e-9 * scale
    np.testing.assert_allclose(b.normal_loads, a.normal_loads, rtol=1e-8)
