"""The compiled wheelset equals the reference DeNOC path, and its integrator handles breakpoints.

Reference: ``native_model.wheelset.equations_of_motion.dynamics`` (the general DeNOC algorithms).
The compiled kernel evaluates the same equations with the products N^T (...) done by hand, so the
two agree to rounding: 1e-10 relative is ~10^5 times the differences seen (1e-15), and far below
anything a modelling difference would give (a dropped gyroscopic or convective term is ~1e-3).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from native_model.wheelset.compiled_dynamics import compile_wheelset
from native_model.wheelset.compiled_simulation import LEFT_TABLE, NOT_FINITE, STOPPED, integrate
from native_model.wheelset.equations_of_motion import dynamics, wheelset_model
from native_model.wheelset.nonlinear_simulator import native_simulator
from native_model.wheelset.simulation import simulate
from railcore.case_file import load_case
from railcore.contact_model import ContactForceModel
from railcore.errors import ContactTableRangeError, ModelError, SimulationError
from railcore.flange import FlangeContact

from wheelset_references import region_by_y_rhs


@pytest.fixture(scope="module")
def case():
    return load_case("s1002_uic60_wheelset")


def _model(case, law="shen_hedrick_elkins", flange=FlangeContact()):
    return wheelset_model(case, ContactForceModel(law, 0.3, flange))


FORCES = [("linear", None), ("johnson_vermeulen", FlangeContact()),
          ("shen_hedrick_elkins", FlangeContact()), ("shen_hedrick_elkins", FlangeContact(smoothing_width=2e-3))]


@pytest.mark.parametrize("law,flange", FORCES)
def test_kernel_equals_reference_dynamics(case, law, flange):
    model = _model(case, law, flange)
    cw = compile_wheelset(model)
    rng = np.random.default_rng(7)
    # y over the table, with points near the contact jumps (+-0.209, +-4.85, +-6.25 mm) and the
    # flange corners (+-9.1 mm, +-1 mm of smoothing)
    ys = np.concatenate([rng.uniform(-9.9e-3, 9.9e-3, 8), [0.0, 2.0e-4, -2.2e-4, 4.9e-3, -6.3e-3, 9.05e-3, -8.2e-3]])
    for y in ys:
        q = np.array([rng.normal(0.0, 2e-3), y, rng.normal(0.0, 4e-3)])
        q_dot = rng.normal(0.0, [0.05, 0.1, 0.2])
        V = rng.uniform(10.0, 90.0)
        a_ref, n_ref, r_ref = dynamics(model, q, q_dot, V)
        a, n, r = cw.dynamics(q, q_dot, V)
        scale = np.maximum(np.abs(a_ref), 1e-6)
        assert np.all(np.abs(a - a_ref) <= 1e-10 * scale), (y, a, a_ref)
        assert np.allclose(n, n_ref, rtol=1e-10, atol=1e-6), (y, n, n_ref)
        assert abs(r - r_ref) <= 1e-8 * model.case.wheelset.W


def test_kernel_rejects_what_the_reference_rejects(case):
    cw = compile_wheelset(_model(case))
    with pytest.raises(ContactTableRangeError, match="outside the contact table"):
        cw.dynamics([0.0, 0.0105, 0.0], [0.0, 0.0, 0.0], 30.0)
    cone = wheelset_model(load_case("suspended_wheelset_exact"))
    with pytest.raises(ModelError, match="tabulated profile contact"):
        compile_wheelset(cone)
    with pytest.raises(ModelError, match="engine 'reference'"):
        simulate(cone, 30.0, [0.0, 1e-3, 0.0], t_end=0.01, engine="compiled")


def test_breakpoints_cover_jumps_and_flange_corners(case):
    cw = compile_wheelset(_model(case, flange=FlangeContact(smoothing_width=1e-3)))
    jumps = [j.y for j in cw.model.kinematics.table.jumps]
    corners = [s * 9.1e-3 + d for s in (1, -1) for d in (-5e-4, 5e-4)]
    for y in jumps + corners:
        assert np.min(np.abs(cw.breakpoints - y)) < 1e-15
    assert np.all(np.diff(cw.breakpoints) > 0.0) and cw.breakpoints.size == len(set(jumps)) + 4
    # a corner beyond the table (10 mm) is not a breakpoint
    wide = compile_wheelset(_model(case, flange=FlangeContact(smoothing_width=2e-3)))
    assert np.all(np.abs(wide.breakpoints) < 0.01) and wide.breakpoints.size == len(set(jumps)) + 2


def test_integrator_against_scipy_on_the_same_equations(case):
    """The breakpoint-restarting RK45 and SciPy's DOP853 (on the same compiled equations, region
    chosen by y at every evaluation) agree on 2 s of hunting that crosses the +-0.209 mm
    contact jumps ~30 times; both at tight tolerances, so the difference measures the
    integrators (seen: 3e-10 m)."""
    cw = compile_wheelset(_model(case))
    s0 = np.array([0.0, 1.0e-3, 0.0, 0.0, 0.0, 0.0])
    V = 40.0
    t, states, code, *_, stats = integrate(cw, s0, 2.0, V0=V, rtol=1e-11, atol=1e-14, output_period=1e-2)
    assert code == 0 and stats["breakpoint_crossings"] > 20

    f = region_by_y_rhs(cw, V)
    ref = solve_ivp(f, (0.0, 2.0), s0, method="DOP853", rtol=1e-12, atol=1e-15, t_eval=t)
    assert np.max(np.abs(states[:, 1] - ref.y[1])) < 1e-8   # m, against a 1 mm motion


def test_compiled_engine_equals_reference_engine(case):
    """End to end over 40 ms that crosses a contact jump (y from 0.3 mm towards -0.2 mm)."""
    model = _model(case)
    kw = dict(t_end=0.04, output_period=2e-3, rtol=1e-10, atol=1e-13)
    a = simulate(model, 40.0, [0.0, 3e-4, 0.0], [0.0, -0.02, 0.0], engine="reference", **kw)
    b = simulate(model, 40.0, [0.0, 3e-4, 0.0], [0.0, -0.02, 0.0], engine="compiled", **kw)
    assert a.y.min() < 2.09e-4 < a.y.max()  # the jump is crossed
    assert np.max(np.abs(a.y - b.y)) < 1e-9
    assert np.max(np.abs(a.psi - b.psi)) < 1e-9
    assert np.max(np.abs(a.z - b.z)) < 1e-12 and np.max(np.abs(a.phi - b.phi)) < 1e-12
    assert b.stats["engine"] == "compiled" and a.stats["engine"] == "reference"


def test_compiled_ramp_equals_reference_ramp(case):
    model = _model(case)
    ref = native_simulator(model, output_period=2e-3, rtol=1e-10, atol=1e-13, engine="reference")
    fast = native_simulator(model, output_period=2e-3, rtol=1e-10, atol=1e-13, engine="compiled")
    a = ref.simulate(40.0, 1e-3, 0.03, ramp=(40.0, 30.0))
    b = fast.simulate(40.0, 1e-3, 0.03, ramp=(40.0, 30.0))
    assert np.allclose(a.speed, b.speed, rtol=0, atol=1e-12)
    assert np.max(np.abs(a.y - b.y)) < 1e-9
    assert ref.fingerprint != fast.fingerprint  # verdicts of one engine are not reused for the other


def test_leaving_the_table_is_a_failure_with_speed_and_time(case):
    cw = compile_wheelset(_model(case, "linear", None))
    *_, code, t_final, final, _ = integrate(cw, [0.0, 9e-3, 0.0, 0.0, 2.0, 0.0], 0.1, V0=30.0)
    assert code == LEFT_TABLE and abs(final[1]) > 0.01 and 0.0 < t_final < 0.01
    with pytest.raises(SimulationError, match=r"V = 30 m/s, t = 0\.00\d+ s: \|y\| = 1\d\.\d+ mm left the contact table"):
        simulate(cw.model, 30.0, [0.0, 9e-3, 0.0], [0.0, 2.0, 0.0], t_end=0.1)


def test_stop_event(case):
    model = _model(case, "linear", None)
    args = (model, 30.0, [0.0, 1e-3, 0.0], [0.0, 0.5, 0.0])
    free = simulate(*args, t_end=0.2)
    y_stop = 0.5 * (1e-3 + np.max(np.abs(free.y)))
    t_reach = free.t[np.argmax(np.abs(free.y) >= y_stop)]
    r = simulate(*args, t_end=0.2, y_stop=y_stop)
    assert r.stopped_by_event and t_reach - 1e-3 <= r.t[-1] <= t_reach
    assert not free.stopped_by_event


def test_start_on_a_jump_and_chunking_do_not_change_the_result(case):
    """A start exactly on the 0.209 mm contact jump moving up must follow the start one ulp above
    it (the region below holds it only for an instant); the chunks of the run (progress reports)
    must not change a single bit."""
    cw = compile_wheelset(_model(case))
    jump = min((j.y for j in cw.model.kinematics.table.jumps if j.y > 0), key=abs)
    kw = dict(V0=40.0, rtol=1e-10, atol=1e-13, output_period=1e-3)
    on = integrate(cw, [0.0, jump, 0.0, 0.0, 0.05, 0.0], 0.01, **kw)
    above = integrate(cw, [0.0, np.nextafter(jump, 1.0), 0.0, 0.0, 0.05, 0.0], 0.01, **kw)
    assert np.max(np.abs(on[1][:, 1] - above[1][:, 1])) < 1e-10
    whole = integrate(cw, [0.0, 1e-3, 0.0, 0.0, 0.0, 0.0], 0.5, **kw)
    chunked = integrate(cw, [0.0, 1e-3, 0.0, 0.0, 0.0, 0.0], 0.5, chunk_steps=7, **kw)
    assert np.array_equal(whole[1], chunked[1]) and whole[5]["nfev"] == chunked[5]["nfev"]


def test_non_finite_right_hand_side_is_reported_as_such(case):
    cw = compile_wheelset(_model(case, "linear", None))
    *_, code, t_final, _, _ = integrate(cw, [0.0, 1e-3, 0.0, 0.0, 0.0, 0.0], 0.1, V0=0.0)  # creepage / V
    assert code == NOT_FINITE and t_final == 0.0


def test_stop_event_is_located(case):
    cw = compile_wheelset(_model(case, "linear", None))
    *_, code, t_final, final, _ = integrate(cw, [0.0, 1e-3, 0.0, 0.0, 0.5, 0.0], 0.2, V0=30.0, y_stop=1.2e-3,
                                            rtol=1e-10, atol=1e-13)
    assert code == STOPPED and abs(abs(final[1]) - 1.2e-3) < 1e-12 and 0.0 < t_final < 0.2
