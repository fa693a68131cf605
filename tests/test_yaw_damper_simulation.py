"""Maxwell yaw dampers in the vehicle time simulations (``docs/vehicle_model.md``, "Yaw dampers in
the time simulations"): state [q; q_dot; s], s the dashpot elongations.

- The compiled kernel's scalar law (A2) against railcore's ``maxwell_force`` / ``maxwell_rate``
  entry by entry, and its right-hand side (q'', loads to 1e-12 of the largest entry; s' and the
  damper forces to 1e-11, the rounding of d - s at 9 m arms) against the reference ``dynamics``
  at random states of the cone car with its four dampers to the carbody (the same equations).
- A compiled run against the reference ``solve_ivp`` run, same state and outputs (1e-10 m, the
  two integrators' tolerance; measured 4e-15 m on the cone bogie at rtol 1e-10, 6e-13 m on the
  cone car).
- A small-motion run against the linearization's ``FirstOrderStates`` system (Y4): started on the
  least-damped eigenvector of the (2n + m) state matrix (its dashpot part included), the run is
  Re(v e^(lambda t)) for w1.y and for the dashpot states, to 1e-3 of the amplitude (the nonlinear
  terms at 10 um are ~1e-5 relative; rtol 1e-8), so both the decay rate and the frequency hold.
- Exudyn (massless junctions integrated by generalized-alpha) against native: the cone car with
  its four yaw dampers to the carbody, 0.3 s from 0.5 mm on w1, NRMS of every wheelset's y, every
  damper force and the carbody floor accelerations within 3 % (the issue's time-response
  tolerance; measured 0.2-0.4 %); the start's accelerations solved without the junctions equal
  Exudyn's own without dampers (1e-9).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from vehicle_cases import CONE_CAR

from native_model.vehicle.compiled_kernels import _maxwell_force, _maxwell_rate
from native_model.vehicle.compiled_simulation import compiled
from native_model.vehicle.dynamics import dynamics
from native_model.vehicle.equations_of_motion import states
from native_model.vehicle.linearization import linearize
from native_model.vehicle.maxwell import damper_elongations
from native_model.vehicle.model import vehicle_model
from native_model.vehicle.simulation import initial_state, simulate, vehicle_simulator
from railcore.case_file import case_from_mapping
from railcore.contact_model import ContactForceModel
from railcore.nonlinear_speed import History
from railcore.vehicle_assembly import maxwell_force, maxwell_rate

SHE = ContactForceModel("shen_hedrick_elkins", 0.3)
#: the high-speed car's damper on the cone vehicles (c_yd, k_yd; docs/vehicle_model.md)
DAMPER = {"c_yd": 2.0e5, "k_yd": 8.82e6, "l_y_yd": 1.35}


def cone_car_with_dampers():
    tables = copy.deepcopy(CONE_CAR)
    tables["yaw_damper"] = dict(DAMPER)
    return case_from_mapping(tables, "cone car with yaw dampers")


def cone_bogie_with_dampers():
    # the Manchester bogie on cones with dampers to the fixed body (tests/test_yaw_damper.py)
    from test_yaw_damper import cone_case

    return cone_case("manchester_bogie")


@pytest.fixture(scope="module")
def car():
    return vehicle_model(cone_car_with_dampers(), forces=SHE)


def test_compiled_maxwell_law_equals_railcore_entry_by_entry(car):
    rng = np.random.default_rng(0)
    for damper in car.dampers:
        for d, s in rng.normal(0.0, 1e-2, (5, 2)):
            assert _maxwell_force(damper.k, d, s) == pytest.approx(float(damper.axis @ maxwell_force(damper, d, s)),
                                                                  rel=1e-15, abs=0.0)
            assert _maxwell_rate(damper.c, damper.k, d, s) == pytest.approx(maxwell_rate(damper, d, s), rel=1e-15)


def test_compiled_rhs_with_dampers_equals_the_reference(car):
    assert len(car.dampers) == 4 and all(d.upper == "c" for d in car.dampers)
    cv = compiled(car)
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, qd = rng.normal(0.0, 1e-3, car.n_dof), rng.normal(0.0, 1e-2, car.n_dof)
        s = rng.normal(0.0, 1e-3, 4)
        ref, got = dynamics(car, q, qd, 60.0, s=s), cv.dynamics(q, qd, 60.0, s=s)
        for a, b in ((ref.q_ddot, got.q_ddot), (ref.normal_loads, got.normal_loads)):
            np.testing.assert_allclose(b, a, rtol=0.0, atol=1e-12 * np.max(np.abs(a)))
        # d - s (~1e-3 m) is a difference of attachment-point displacements formed at arms of up
        # to 9 m, which the two paths round differently (9 m x 2.2e-16 = 2e-15 m): 2e-12 relative
        # in the dampers' force and rate (measured 9e-13)
        for a, b in ((ref.s_dot, got.s_dot), (ref.damper_force, got.damper_force)):
            np.testing.assert_allclose(b, a, rtol=0.0, atol=1e-11 * np.max(np.abs(a)))
        # the dampers do act: without s the accelerations differ by far more than rounding
        assert np.max(np.abs(dynamics(car, q, qd, 60.0).q_ddot - ref.q_ddot)) > 1e-6 * np.max(np.abs(ref.q_ddot))


def test_compiled_run_with_dampers_equals_the_reference_run():
    # 0.005 s from 1 mm on w1 with a yawed frame (the dampers work from the start), both at rtol
    # 1e-10, on the cone bogie with its dampers to the fixed body (the car's coupling through the
    # carbody is held equal at random states above; the reference path costs ~3 times more on
    # the car); linear creep keeps the reference's cost down, and a (q, q_dot) start gets the
    # steady dashpot states
    model = vehicle_model(cone_bogie_with_dampers(), forces=ContactForceModel())
    n = model.n_dof
    x0 = initial_state(model, 1e-3)[:2 * n]
    x0[model.coordinates.index("b1.psi")] = 2e-3
    ref = simulate(model, 60.0, x0, 0.005, rtol=1e-10, atol=1e-13, output_period=1e-3)
    com = simulate(model, 60.0, x0, 0.005, rtol=1e-10, atol=1e-13, output_period=1e-3, engine="compiled")
    assert ref.state.shape == com.state.shape == (2 * n + 2, ref.t.size)
    np.testing.assert_allclose(com.q, ref.q, rtol=0.0, atol=1e-10)
    np.testing.assert_allclose(com.s, ref.s, rtol=0.0, atol=1e-10)
    name = "yaw_damper.b1.left"
    f = ref.series(name)
    np.testing.assert_allclose(com.series(name), f, rtol=0.0, atol=1e-6 * np.max(np.abs(f)))
    assert np.max(np.abs(f)) > 1e3  # N: a yawed frame loads its dampers
    # the start: every dashpot at its steady elongation s = d (no force); b1's yaw stretches them
    d0 = damper_elongations(model, states(model, x0[:n], x0[n:], 60.0))
    assert np.max(np.abs(d0)) > 1e-3
    np.testing.assert_allclose(ref.s[:, 0], d0, rtol=0.0, atol=1e-15)
    assert abs(f[0]) < 1e-6
    assert {f"{d}.s" for d in ref.dampers} <= set(ref.names()) and name in ref.names()


def test_small_motion_follows_the_linear_first_order_system():
    # the cone bogie with its dampers at 1.05 V_cr (186.84 m/s, tests/test_yaw_damper.py): the
    # least-damped mode of the [q; q'; s] state matrix of (Y4), started at 10 um on w1.y
    model = vehicle_model(cone_bogie_with_dampers(), forces=ContactForceModel())
    V = 1.05 * 186.84
    L = linearize(model, V)
    assert L.first_order is not None and L.n_states == 2 * model.n_dof + 2
    lam, vec = L.eigen()
    k = int(np.argmax(np.where(lam.imag > 10.0, lam.real, -np.inf)))
    iy = model.coordinates.index("w1.y")
    v = vec[:, k] / vec[iy, k]
    assert lam[k].real > 0.0  # hunting above V_cr
    x0 = 1e-5 * v.real
    sim = vehicle_simulator(model, rtol=1e-8, atol=1e-14, output_period=1e-3)
    assert sim.engine == "compiled"
    h = sim.simulate(V, History(t=np.zeros(1), y=np.array([x0[iy]]), speed=np.array([V]), final_state=x0), 0.5)
    want = 1e-5 * np.real(np.outer(v, np.exp(lam[k] * h.t)))
    assert np.max(np.abs(h.y - want[iy])) < 1e-3 * np.max(np.abs(want[iy]))
    r = simulate(model, V, x0, 0.5, rtol=1e-8, atol=1e-14, output_period=1e-3, engine="compiled", derived=False)
    n = model.n_dof
    for i in range(2):
        ws = want[2 * n + i]
        assert np.max(np.abs(r.s[i] - ws)) < 1e-3 * np.max(np.abs(ws))
    # the final state carries the dashpots: a continuation starts where the run ended
    assert h.final_state.size == 2 * n + 2


def test_exudyn_car_with_dampers_and_floor_accelerations_equals_native():
    # the Manchester car on cones with its four dampers to the carbody, 150 m/s (0.8 V_cr), 0.3 s
    # from 0.5 mm on w1, one run of each model: every wheelset's y, every damper force and the
    # floor accelerations (railcore.floor_points, one definition for both) within NRMS 3 %
    # (measured over 0.5 s: y 0.17-0.37 %, damper forces 0.35-0.38 %, floor a_y 0.23-0.35 %)
    import exudyn_models.vehicle as ev
    from exudyn_models.wheelset import ContactSettings
    from test_yaw_damper import cone_case
    from validation.compare import nrms, resample

    case = cone_case("manchester_car")
    V, y0, T = 150.0, 5e-4, 0.3
    rn = simulate(vehicle_model(case, forces=ContactForceModel()), V, y0=y0, t_end=T, rtol=1e-8, atol=1e-12,
                  engine="compiled")
    re = ev.simulate(case, V, y0, T, ContactSettings(k_n=4e10), step=1e-3, output_period=2e-3,
                     forces=ContactForceModel())
    for w in ("w1", "w2", "w3", "w4"):
        assert nrms(rn.t, rn.lateral(w), re.t, re.series(f"{w}.y")) < 0.03, w
    assert set(re.damper_force) == set(rn.dampers) and len(rn.dampers) == 4
    for d in rn.dampers:
        assert np.max(np.abs(rn.series(d))) > 10.0  # N: the dampers work in this run
        assert nrms(rn.t, rn.series(d), re.t, re.series(d)) < 0.03, d
    assert [p.name for p in re.floor] == [p.name for p in rn.floor] == ["b1", "mid", "b2"]
    for p in rn.floor:
        # a lateral run: a_x and a_z are second order (1e-7 and 1e-6 m/s^2 against a_y ~ 0.03), so
        # each axis's misfit is measured against the point's whole acceleration (its RMS norm)
        grid = np.arange(0.0, T + 1e-9, 1e-3)
        a = np.stack([resample(rn.t, rn.series(f"floor.{p.name}.a{x}"), grid) for x in "xyz"])
        b = np.stack([resample(re.t, re.series(f"floor.{p.name}.a{x}"), grid) for x in "xyz"])
        scale = np.sqrt(np.mean(np.sum(a ** 2, axis=0)))
        for k, x in enumerate("xyz"):
            assert np.sqrt(np.mean((b[k] - a[k]) ** 2)) < 0.03 * scale, (p.name, x)
        assert nrms(rn.t, rn.series(f"floor.{p.name}.ay"), re.t, re.series(f"floor.{p.name}.ay")) < 0.03, p.name


def test_exudyn_start_accelerations_equal_exudyns_own_without_dampers():
    import exudyn as exu

    import exudyn_models.vehicle as ev
    from exudyn_models.wheelset import run_dynamic

    from test_yaw_damper import cone_case

    case = cone_case("manchester_bogie", damper=None)

    def run(own: bool):
        model = ev.build_vehicle(case, 100.0)
        q, *_ = ev._solve_equilibrium(model)
        q[model.mbs.GetNodeODE2Index(model.wheelsets[0].node) + 1] += 2e-4
        qt = model.spin_rates()
        sensor = model.mbs.AddSensor(exu.itemInterface.SensorNode(
            nodeNumber=model.wheelsets[0].node, storeInternal=True, writeToFile=False,
            outputVariableType=exu.OutputVariableType.Position))
        model.mbs.Assemble()
        model.set_state(q, qt)
        if not own:
            a0 = ev.consistent_accelerations(model, q, qt)
            for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
                model.mbs.systemData.SetODE2Coordinates_tt(a0, cfg)
        run_dynamic(model.mbs, model.case, 100.0, 0.03, 1e-3, 1e-3, initial_accelerations=own)
        return np.asarray(model.mbs.GetSensorStoredData(sensor))[:, 2]

    exudyns, ours = run(True), run(False)
    # zero start accelerations instead would differ by ~2 % NRMS over 1 s (measured 1.8e-2)
    np.testing.assert_allclose(ours, exudyns, rtol=0.0, atol=1e-9 * np.max(np.abs(exudyns)))
