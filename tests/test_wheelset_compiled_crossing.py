"""The compiled wheelset's two treatments of a breakpoint crossing: "dense" and its exact twin "redo".

``crossing="dense"`` accepts a step across a contact jump up to the crossing on its dense output
(the 4th-order Dormand-Prince interpolant), ``"redo"`` cuts the step back to the crossing and
redoes it (docs/compiled_dynamics.md, "Integrating across contact jumps").

References, each independent of the crossing treatment under test:
- SciPy's DOP853 on the same compiled equations with the region chosen by y at every evaluation
  (no breakpoint logic at all) at rtol 1e-12: both twins at rtol 1e-10 agree with it to 1e-9 m
  (seen: 9e-15 m over 0.3 s and 8 crossings); the run that never switches region (the crossings
  skipped: the start region's polynomials throughout) is 2.6 mm away, so the bound cannot pass
  with a skipped crossing;
- the redo twin at rtol 1e-10: each twin's error at rtol 1e-6 and 1e-8 relative to max |y| is of
  the tolerance's order (seen: 3.6e-7 / 3.0e-7 at 1e-6, 9.1e-10 / 9.5e-10 at 1e-8, dense / redo;
  bound: rtol, and the two errors within a factor 3 of each other).
"""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from native_model.wheelset.compiled_dynamics import compile_wheelset
from native_model.wheelset.compiled_simulation import DONE, integrate
from native_model.wheelset.equations_of_motion import wheelset_model
from railcore.case_file import load_case
from railcore.contact_model import ContactForceModel
from railcore.flange import FlangeContact

from wheelset_references import region_by_y_rhs

S0 = [0.0, 1e-3, 0.0, 0.0, 0.0, 0.0]  # 1 mm at rest: the hunting crosses the +-0.209 mm jumps
V = 40.0  # m/s


@pytest.fixture(scope="module")
def cw():
    case = load_case("s1002_uic60_wheelset")
    return compile_wheelset(wheelset_model(case, ContactForceModel("shen_hedrick_elkins", 0.3, FlangeContact())))


def _run(cw, t_end, rtol, crossing):
    t, s, code, *_, stats = integrate(cw, S0, t_end, V0=V, rtol=rtol, atol=rtol * 1e-3, output_period=1e-3,
                                      crossing=crossing)
    assert code == DONE
    return t, s[:, 1], stats


def test_both_twins_follow_the_region_by_y_solution(cw):
    t_end = 0.3

    f = region_by_y_rhs(cw, V)
    t, _, _ = _run(cw, t_end, 1e-10, "dense")
    ref = solve_ivp(f, (0.0, t_end), S0, method="DOP853", rtol=1e-12, atol=1e-15, t_eval=t).y[1]
    for crossing in ("dense", "redo"):
        t_c, y, stats = _run(cw, t_end, 1e-10, crossing)
        assert np.array_equal(t_c, t) and stats["breakpoint_crossings"] >= 5
        assert stats["cut_backs"] == (0 if crossing == "dense" else stats["breakpoint_crossings"])
        assert np.max(np.abs(y - ref)) < 1e-9, crossing  # m
    # the bound sees a skipped crossing: breakpoints at -inf / +inf around the start region keep its
    # polynomials throughout
    r = cw.region(S0[1])
    stuck = dataclasses.replace(cw, breakpoints=np.array([-np.inf] * r + [np.inf] * (cw.breakpoints.size - r)))
    _, y_stuck, stats = _run(stuck, t_end, 1e-10, "dense")
    assert stats["breakpoint_crossings"] == 0 and np.max(np.abs(y_stuck - ref)) > 1e-6


def test_dense_and_redo_errors_are_of_the_tolerances_order(cw):
    t_end = 0.5
    _, ref, ref_stats = _run(cw, t_end, 1e-10, "redo")
    scale = np.max(np.abs(ref))
    for rtol in (1e-6, 1e-8):
        err = {}
        for crossing in ("dense", "redo"):
            _, y, stats = _run(cw, t_end, rtol, crossing)
            assert stats["breakpoint_crossings"] == ref_stats["breakpoint_crossings"] >= 10
            err[crossing] = np.max(np.abs(y - ref)) / scale
            assert err[crossing] < rtol, (rtol, crossing, err)
        assert 1 / 3 < err["dense"] / err["redo"] < 3, (rtol, err)


def test_crossing_option_is_checked(cw):
    with pytest.raises(ValueError, match="crossing must be one of 'redo', 'dense', got 'skip'"):
        integrate(cw, S0, 0.01, V0=V, crossing="skip")
