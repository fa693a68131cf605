"""The partitioned (per-car) time simulation of trainsets against the monolithic compiled run.

Reference: the monolithic run (:func:`native_model.vehicle.compiled_simulation.simulate_compiled`,
one DOPRI5 over the trainset) at rtol 1e-10. Tolerance: the partitioned run at rtol 1e-6 must be
of the order of the monolithic run at rtol 1e-6, i.e. at most the monolithic run's error at a
tolerance one decade looser (rtol 1e-5): the coupling error it adds (the neighbours' motion
extrapolated over a macro step, O(H^4) per step) may not cost a decade of tolerance; and at the
default macro step at most twice the monolithic rtol 1e-6 run's. Measured (3 cars, 0.5 s, H 5 ms):
partitioned 1.5e-9 m and 1.7e-7 m/s, monolithic 1.1e-9 m and 1.9e-7 m/s at rtol 1e-6, 2.1e-8 m at
rtol 1e-5; over 2 s (5 cars) 5.6e-9 m against 6.2e-9 and 8.7e-8 m. The check fails at a 50 ms
macro step (tested below).
"""

from __future__ import annotations


import numpy as np
import pytest

from native_model.vehicle import compiled_kernels as ck
from native_model.vehicle import partitioned_simulation as ps
from native_model.vehicle.compiled_simulation import simulate_compiled
from native_model.vehicle.model import vehicle_model
from railcore.case_file import load_case, trainset_with_parameters
from validation.trainset_convergence import trainset_of

V = 77.388  # m/s: 0.8 of the single car's linear critical speed (96.7 m/s), the benchmark's speed


@pytest.fixture(scope="module")
def base():
    return load_case("manchester_trainset_3")


def _model(base, n, changes=None):
    case = trainset_of(base, n)
    if changes:
        case = trainset_with_parameters(case, changes)
    return vehicle_model(case, forces=case.contact_forces)


def _start(model, n):
    """3 mm on every car's leading wheelset (the benchmark's --disturb every)."""
    s0 = np.zeros(2 * model.n_dof)
    for i in range(1, n + 1):
        s0[model.coordinates.index(f"c{i}.w1.y")] = 3e-3
    return s0


def _mono(model, s0, t_end, rtol, period=1e-3):
    r = simulate_compiled(model, V, s0, t_end=t_end, rtol=rtol, atol=rtol * 1e-3, derived=False, error_norm="car",
                          output_period=period)
    return r.t, np.vstack([r.q, r.q_dot])


def _errors(ref, t, X, n):
    """Largest |X - ref| of q (m, rad) and q' over the times t (grid times of ref's output)."""
    idx = [int(np.argmin(np.abs(ref[0] - ti))) for ti in t]
    assert np.allclose(ref[0][idx], t, atol=1e-9)
    d = np.abs(X - ref[1][:, idx])
    return d[:n].max(), d[n:].max()


def test_single_car_is_the_monolithic_run(base):
    """One car has nothing to couple: one macro step, the monolithic run's steps and end state."""
    m = _model(base, 1)
    s0 = _start(m, 1)
    r = simulate_compiled(m, V, s0, t_end=0.3, rtol=1e-6, atol=1e-9, derived=False, error_norm="car")
    p = ps.simulate_partitioned(m, V, s0, 0.3, rtol=1e-6, atol=1e-9)
    assert p["stats"]["n_macro"] == 1
    assert p["stats"]["accepted_steps"] == r.stats["accepted_steps"]
    assert p["stats"]["breakpoint_crossings"] == r.stats["breakpoint_crossings"] > 0
    end = np.concatenate([r.q[:, -1], r.q_dot[:, -1]])
    assert r.t[-1] == pytest.approx(0.3)
    np.testing.assert_allclose(p["states"][-1][:2 * m.n_dof], end, rtol=0, atol=1e-12)


def test_three_cars_as_accurate_as_the_monolithic_run(base):
    """3 cars, every leading wheelset at 3 mm, 0.5 s: the default macro step's error at most the
    monolithic rtol 1e-5 run's (module docstring), against the monolithic rtol 1e-10 run; one
    waveform-relaxation pass below the rtol 1e-6 run's; a 50 ms macro step fails."""
    m = _model(base, 3)
    s0, t_end, n = _start(m, 3), 0.5, m.n_dof
    ref = _mono(m, s0, t_end, 1e-10)
    e_q, e_v = _errors(ref, *_mono(m, s0, t_end, 1e-5), n)
    e6_q, e6_v = _errors(ref, *_mono(m, s0, t_end, 1e-6), n)
    assert e6_q < e_q and e6_v < e_v
    p = ps.simulate_partitioned(m, V, s0, t_end, rtol=1e-6, atol=1e-9)
    assert p["stats"]["macro_step"] == pytest.approx(0.005)
    assert p["stats"]["breakpoint_crossings"] > 3 * 10  # every car crosses its jumps on its own
    P = p["states"][1:, :2 * n].T
    p_q, p_v = _errors(ref, p["t"][1:], P, n)
    assert p_q <= e_q and p_v <= e_v, (p_q, e_q, p_v, e_v)
    assert p_q <= 2 * e6_q and p_v <= 2 * e6_v, (p_q, e6_q, p_v, e6_v)  # measured 1.35 x and 0.94 x
    # the cars' integrators run past the macro boundaries (eq. P4): no landing steps, each car's
    # evaluations the lone car's (measured 2214 each against 2214; landing on them cost 2456)
    one = _model(base, 1)
    lone = ps.simulate_partitioned(one, V, _start(one, 1), t_end, rtol=1e-6, atol=1e-9)["stats"]["nfev"]
    assert max(p["stats"]["nfev_per_car"]) <= 1.02 * lone, (p["stats"]["nfev_per_car"], lone)
    it = ps.simulate_partitioned(m, V, s0, t_end, rtol=1e-6, atol=1e-9, iterations=1)
    i_q, i_v = _errors(ref, it["t"][1:], it["states"][1:, :2 * n].T, n)
    assert i_q <= e6_q and i_v <= e6_v, (i_q, e6_q, i_v, e6_v)
    coarse = ps.simulate_partitioned(m, V, s0, t_end, rtol=1e-6, atol=1e-9, macro_step=0.05, h_factor=10.0)
    c_q, c_v = _errors(ref, coarse["t"][1:], coarse["states"][1:, :2 * n].T, n)
    assert c_q > e_q, (c_q, e_q)


def test_stiff_couplers_shorten_the_macro_step(base):
    """Couplers 100 x stiffer (k_y, k_psi): omega_c 10 x, the default macro step 0.15 / omega_c, its
    error at most the monolithic rtol 1e-5 run's; a 10 ms macro step is refused."""
    c = trainset_of(base, 3).vehicle.couplers[0]
    m = _model(base, 3, {"coupler.k_y": 100 * c.k_y, "coupler.k_psi": 100 * c.k_psi})
    omega, rate = ps.coupling_rate(m)
    assert omega > rate and omega == pytest.approx(10 * ps.coupling_rate(_model(base, 3))[0], rel=1e-6)
    s0, t_end, n = _start(m, 3), 0.3, m.n_dof
    with pytest.raises(ValueError, match="omega_c"):
        ps.simulate_partitioned(m, V, s0, t_end, macro_step=0.01)
    p = ps.simulate_partitioned(m, V, s0, t_end, rtol=1e-6, atol=1e-9)
    H = p["stats"]["macro_step"]
    assert H <= 0.15 / omega
    ref = _mono(m, s0, t_end, 1e-10, period=H)  # output at the macro steps' ends
    e_q, e_v = _errors(ref, *_mono(m, s0, t_end, 1e-5, period=H), n)
    p_q, p_v = _errors(ref, p["t"][1:], p["states"][1:, :2 * n].T, n)
    assert p_q <= e_q and p_v <= e_v, (p_q, e_q, p_v, e_v)


def test_coupling_is_the_monolithic_element_law(base):
    """The held element's force at the neighbours' exact motion is the monolithic element's (law A1)."""
    m = _model(base, 2)
    cars = ps.car_models(m)
    rng = np.random.default_rng(1)
    s = rng.normal(scale=1e-3, size=2 * m.n_dof)
    k_el = [e for e in m.elements if e.name.startswith("coupler")]
    assert len(k_el) == 3 and sum(len(c.rows) for c in cars) == 6
    from native_model.vehicle.compiled_simulation import compiled
    from railcore.vehicle_assembly import spring_damper_force
    M = compiled(m).arrays
    dc, R, om, cd = ck._vkinematics(s, V, compiled(m).regions(s[:m.n_dof]), M)[:4]
    for car in cars:
        for row, f0, k, c, nc, nb, arm in car.rows:
            e = next(x for x in k_el if np.allclose(x.k, k) and x.name == car.model.elements[row].name)
            nbr = cars[nc]
            out = np.empty(3)
            ck._held_preload(compiled(nbr.model).arrays[0], compiled(nbr.model).arrays[1],
                             np.ascontiguousarray(s[nbr.index]), nb, arm, f0, k, c, out)
            me = car.model.elements[row]
            # the car's own end, by the full trainset's kinematics
            b = m.index(me.lower)
            r, u, v = np.empty(3), np.empty(3), np.empty(3)
            ck._point_motion(dc, R, om, cd, b, np.ascontiguousarray(me.arm_lower), r, u, v)
            held = out - k * u - c * v  # law A1 with the upper end on the frame
            bu = m.index(e.upper)
            ru, uu, vu = np.empty(3), np.empty(3), np.empty(3)
            bl = m.index(e.lower)
            rl, ul, vl = np.empty(3), np.empty(3), np.empty(3)
            ck._point_motion(dc, R, om, cd, bl, np.ascontiguousarray(e.arm_lower), rl, ul, vl)
            ck._point_motion(dc, R, om, cd, bu, np.ascontiguousarray(e.arm_upper), ru, uu, vu)
            f = spring_damper_force(e, ul, uu, vl, vu)
            expected = f if me.lower == e.lower else -f
            np.testing.assert_allclose(held, expected, rtol=1e-12, atol=1e-9)


def test_refuses_yaw_dampers_between_cars(base):
    m = _model(base, 2, {"coupler.c_yd": 1e5})
    assert any(d.upper is not None and d.upper.split(".")[0] != d.lower.split(".")[0] for d in m.dampers)
    with pytest.raises(ValueError, match="joins two cars"):
        ps.car_models(m)


def test_dense_output_rate_is_the_derivative_of_the_dense_output():
    """The rate at a macro boundary (eq. P4) is d/dt of the step's dense output: against central
    differences of the kernel's dense output (step 1e-6 of the step: O(1e-12) truncation)."""
    from native_model.wheelset.compiled_kernels import _dense
    rng = np.random.default_rng(3)
    s_old, Q, h = rng.normal(size=5), rng.normal(size=(5, 4)), 2e-3
    rate, up, down = np.empty(5), np.empty(5), np.empty(5)
    for x in (0.0, 0.3, 1.0):
        ck._dense_rate(Q, x, rate)
        dx = 1e-6
        _dense(s_old, Q, x + dx, h, up)
        _dense(s_old, Q, x - dx, h, down)
        np.testing.assert_allclose(rate, (up - down) / (2 * dx * h), rtol=1e-7, atol=1e-7)
