"""The compiled vehicle (native_model.vehicle.compiled_*) against the reference DeNOC path.

References, each independent of the compiled code:
- railcore.vehicle_assembly.spring_damper_force (law A1) and the reference path's element wrenches;
- native_model.vehicle.dynamics.dynamics (general DeNOC algorithms over the forest) at random states;
- native_model.vehicle.simulation.simulate (the reference engine, SciPy's integrators);
- the suspended wheelset's own compiled path (native_model.wheelset.compiled_*), for the
  one-wheelset vehicle.

The compiled kernel evaluates the same equations with the products done by hand, so the two
agree to rounding. The bound 1e-12 of the largest acceleration is ~10^3 times what rounding leaves
(the element forces are known to k |a| eps ~ 1e-8 N: k_x 3e7 N/m on 1 m arms) and far below any
modelling difference (a dropped convective or gyroscopic term is ~1e-3).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from vehicle_cases import CONE_BOGIE, CONE_CAR

from native_model.vehicle import compiled_kernels as vk
from native_model.vehicle.compiled_dynamics import compile_vehicle, compiled_path_refusal
from native_model.vehicle.compiled_kernels import _spring_damper_force, _vkinematics, _vloads
from native_model.vehicle.compiled_simulation import simulate_compiled
from native_model.vehicle.dynamics import _non_contact_wrenches, dynamics
from native_model.vehicle.equations_of_motion import states
from native_model.vehicle.model import vehicle_model
from native_model.vehicle.simulation import VehicleSimulationError, simulate, vehicle_simulator
from native_model.wheelset.compiled_dynamics import compile_wheelset
from native_model.wheelset.compiled_simulation import integrate
from native_model.wheelset.equations_of_motion import wheelset_model
from railcore.case_file import case_from_mapping, load_case
from railcore.contact_model import ContactForceModel
from railcore.errors import ModelError
from railcore.flange import FlangeContact
from railcore.nonlinear_speed import History, SimulationFailure, flange_climb_limit
from railcore.vehicle_assembly import spring_damper_force

SHE = ContactForceModel("shen_hedrick_elkins", 0.3)

#: The shared conical car and bogie (tests/vehicle_cases.py).
CAR, BOGIE = CONE_CAR, CONE_BOGIE


def _case(name):
    if name.startswith("manchester") or name.startswith("s1002"):
        return load_case(name)
    return case_from_mapping(copy.deepcopy(CAR if name == "cone_car" else BOGIE), f"{name}.toml")


def _random_state(model, cv, rng):
    q = 1e-3 * rng.standard_normal(model.n_dof)
    qd = 1e-2 * rng.standard_normal(model.n_dof)
    for i in cv.y_index:  # over the table, across the S1002 jumps (+-0.209, +-4.85, +-6.25 mm)
        q[i] = rng.uniform(-7e-3, 7e-3)
    return q, qd


def test_wheelset_kernels_stamp_is_their_source():
    # the vehicle kernels' cache is valid only while the pieces they compile in are unchanged: the
    # wheelset kernels, the rails' evaluator, the widened-gauge pose and the rails' velocity law
    assert vk.WHEELSET_KERNELS_SHA256 == vk.wheelset_kernels_source_hash()
    assert vk.TRACK_INPUT_SHA256 == vk.track_input_source_hash()
    assert vk.GAUGE_POSE_SHA256 == vk.gauge_pose_source_hash()
    assert vk.RAIL_VELOCITY_SHA256 == vk.rail_velocity_source_hash()


def test_force_element_law_entry_by_entry():
    # (A1) compiled against railcore's one implementation, element by element of a car, at random
    # displacements and velocities: equal to rounding; then every body's gravity and element
    # wrenches against the reference path's (V4-V5)
    model = vehicle_model(load_case("manchester_car"))
    rng = np.random.default_rng(2)
    for e in model.elements:
        u_l, u_u, v_l, v_u = (rng.normal(0.0, 1e-2, 3) for _ in range(4))
        want = spring_damper_force(e, u_l, u_u, v_l, v_u)
        got = _spring_damper_force(e.preload, e.k, e.c, u_l, u_u, v_l, v_u)
        np.testing.assert_allclose(got, want, rtol=1e-15, atol=1e-15 * np.max(np.abs(want)))
    cv = compile_vehicle(model)
    for seed in range(3):
        q, qd = _random_state(model, cv, np.random.default_rng(seed))
        ref = _non_contact_wrenches(model, states(model, q, qd, 40.0))
        kin = _vkinematics(np.concatenate([q, qd]), 40.0, cv.regions(q), cv.arrays)
        Mw, Fw = _vloads(cv.arrays, *kin[:4], np.zeros(0), np.empty(0), np.empty(0))  # no yaw dampers
        for b, p in enumerate(model.parts):
            w = ref[b][p.link]
            scale = np.max(np.abs(w))
            assert np.max(np.abs(Mw[b] - w[:3])) <= 1e-12 * scale and np.max(np.abs(Fw[b] - w[3:])) <= 1e-12 * scale


CASES = ["manchester_bogie", "manchester_car", "cone_bogie", "cone_car"]
FORCES = {"linear": None, "she": SHE, "she_flange": ContactForceModel("shen_hedrick_elkins", 0.3, FlangeContact()),
          "hertz": ContactForceModel("shen_hedrick_elkins", 0.3, creep_coefficients="hertz")}


# every case with linear and saturating creep; the flange spring and the load-dependent (Hertz)
# coefficients, which need a contact table, on the bogies
COMBINATIONS = ([(n, f) for n in CASES for f in ("linear", "she")]
                + [("manchester_bogie", "she_flange"), ("cone_bogie", "she_flange"), ("manchester_bogie", "hertz")])


@pytest.mark.parametrize("name,forces", COMBINATIONS)
def test_compiled_rhs_equals_reference_dynamics(name, forces):
    model = vehicle_model(_case(name), forces=FORCES[forces])
    cv = compile_vehicle(model)
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, qd = _random_state(model, cv, rng)
        V = rng.uniform(20.0, 90.0)
        ref = dynamics(model, q, qd, V)
        got = cv.dynamics(q, qd, V)
        scale = np.max(np.abs(ref.q_ddot))
        assert np.max(np.abs(got.q_ddot - ref.q_ddot)) <= 1e-12 * scale, (q, got.q_ddot - ref.q_ddot)
        np.testing.assert_allclose(got.normal_loads, ref.normal_loads, rtol=1e-12)
        np.testing.assert_array_equal(got.iterations, ref.iterations)
        assert got.converged == ref.converged
        # the loads solved once for output with linear creep (solve_loads=True), as the reference
        if forces == "linear":
            a, b = cv.dynamics(q, qd, V, solve_loads=True), dynamics(model, q, qd, V, solve_loads=True)
            np.testing.assert_allclose(a.normal_loads, b.normal_loads, rtol=1e-12)
            assert np.max(np.abs(a.balance - b.balance)) <= 1e-9 * np.max(b.normal_loads)


def test_short_compiled_run_equals_the_reference_run():
    # Manchester bogie, saturating creep, w1 from 4.9 mm: it crosses the 4.85 mm contact jump at
    # once (the reference's solve_ivp steps down to it, the compiled run restarts there). Both at
    # rtol 1e-9: the states agree to ~1e-9 of the offset; loads and outputs follow.
    case = load_case("manchester_bogie")
    model = vehicle_model(case, forces=case.contact_forces)
    kw = dict(y0=4.9e-3, t_end=0.02, rtol=1e-9, atol=1e-12, output_period=1e-3)
    ref = simulate(model, 60.0, **kw)
    got = simulate(model, 60.0, engine="compiled", **kw)
    assert got.stats["engine"] == "compiled" and got.stats["breakpoint_crossings"] >= 1
    np.testing.assert_array_equal(got.t, ref.t)
    assert np.max(np.abs(got.q - ref.q)) < 1e-11
    assert np.max(np.abs(got.q_dot - ref.q_dot)) < 1e-8
    np.testing.assert_allclose(got.normal_loads, ref.normal_loads, rtol=1e-8)
    assert got.names() == ref.names()


def test_cone_car_run_outputs_equal_the_reference():
    # no jumps on cones; the car has floor accelerations; both at rtol 1e-10
    model = vehicle_model(_case("cone_car"), forces=SHE)
    kw = dict(y0=2e-3, offset="all", t_end=0.03, rtol=1e-10, atol=1e-13, output_period=1e-3)
    ref = simulate(model, 50.0, **kw)
    got = simulate(model, 50.0, engine="compiled", **kw)
    assert np.max(np.abs(got.q - ref.q)) < 1e-11
    np.testing.assert_allclose(got.normal_loads, ref.normal_loads, rtol=1e-9)
    np.testing.assert_allclose(got.series("floor.b1.ay"), ref.series("floor.b1.ay"), rtol=1e-6, atol=1e-6)


def test_one_wheelset_vehicle_equals_the_compiled_wheelset():
    # the suspended wheelset as the one-wheelset vehicle (gravity m_w g and the two axlebox
    # preloads for the dead load W, the primary at the axle height): the same equations to
    # rounding, so its dynamics and its runs equal the wheelset's compiled path
    case = load_case("s1002_uic60_wheelset")
    vm = vehicle_model(case, forces=SHE)
    cw = compile_wheelset(wheelset_model(case, SHE))
    cv = compile_vehicle(vm)
    rng = np.random.default_rng(5)
    for _ in range(6):
        # rates small enough for the wheelset's 8 load passes to converge (the vehicle allows 20)
        q = np.array([rng.normal(0.0, 1e-3), rng.uniform(-9e-3, 9e-3), rng.normal(0.0, 1e-3)])
        qd = rng.normal(0.0, [0.01, 0.02, 0.02])
        V = rng.uniform(20.0, 80.0)
        a_w, n_w, _ = cw.dynamics(q, qd, V)
        d = cv.dynamics(q, qd, V)
        assert d.converged and d.iterations[0] < 8
        assert np.max(np.abs(d.q_ddot - a_w)) <= 1e-10 * np.max(np.abs(a_w))
        np.testing.assert_allclose(d.normal_loads[0], n_w, rtol=1e-10)
    kw = dict(rtol=1e-8, atol=1e-11, output_period=1e-3)
    t, s, code, *_ = integrate(cw, [0.0, 3e-3, 0.0, 0.0, 0.0, 0.0], 1.0, V0=40.0, **kw)
    r = simulate_compiled(vm, 40.0, y0=3e-3, t_end=1.0, derived=False, **kw)
    np.testing.assert_array_equal(r.t, t)
    assert np.max(np.abs(r.q - s[:, :3].T)) < 1e-9


def test_chunking_and_progress_do_not_change_the_run():
    case = load_case("manchester_bogie")
    model = vehicle_model(case, forces=case.contact_forces)
    seen = []
    a = simulate_compiled(model, 60.0, y0=3e-3, t_end=0.3, derived=False, rtol=1e-6, atol=1e-9)
    b = simulate_compiled(model, 60.0, y0=3e-3, t_end=0.3, derived=False, rtol=1e-6, atol=1e-9, chunk_steps=7,
                          progress=seen.append)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.stats["nfev"] == b.stats["nfev"]
    assert seen[-1] == 1.0 and np.all(np.diff(seen) > 0.0) and len(seen) <= 102
    assert np.all(np.diff(seen[:-1]) >= 0.01 - 1e-12)


def test_failures_are_flange_climbs_or_numerical():
    case = load_case("manchester_bogie")
    model = vehicle_model(case, forces=case.contact_forces)
    # w2 thrown outwards from 9.9 mm at 0.5 m/s leaves the table (its edges on the flange) within
    # the run: a flange climb naming it
    s0 = np.zeros(2 * model.n_dof)
    s0[model.coordinates.index("w2.y")] = 0.0099
    s0[model.n_dof + model.coordinates.index("w2.y")] = 0.5
    with pytest.raises(VehicleSimulationError) as info:
        simulate_compiled(model, 50.0, s0, 0.01, derived=False)
    assert info.value.kind == "flange_climb" and info.value.wheelset == "w2" and info.value.reason == "left_table"
    assert 0.0 < info.value.time < 0.01
    # a cone's dead-band flange spring: the flange-climb limit stops the run as an event, and the
    # simulator (compiled by default) fails the run with that kind
    flange = FlangeContact()
    cm = vehicle_model(_case("cone_bogie"), forces=ContactForceModel("shen_hedrick_elkins", 0.3, flange=flange))
    s0 = np.zeros(2 * cm.n_dof)
    s0[cm.coordinates.index("w2.y")] = flange_climb_limit(flange) - 1e-4
    s0[cm.n_dof + cm.coordinates.index("w2.y")] = 0.5
    r = simulate_compiled(cm, 50.0, s0, 0.003, derived=False)
    assert r.event == "flange_climb" and r.t[-1] < 0.001
    sim = vehicle_simulator(cm)
    assert sim.engine == "compiled"
    with pytest.raises(SimulationFailure) as info:
        sim.simulate(50.0, History(t=np.zeros(1), y=np.zeros(1), speed=np.array([50.0]), final_state=s0), 0.003)
    assert info.value.kind == "flange_climb"
    # a non-finite right-hand side (at V = 0 the creepages divide by zero: numba's numpy error
    # model gives inf, not an exception) is a numerical failure with V and t
    with pytest.raises(VehicleSimulationError) as info:
        simulate_compiled(model, 0.0, y0=1e-3, t_end=0.01, derived=False)
    assert info.value.kind == "numerical" and info.value.reason == "not_finite" and info.value.speed == 0.0


def test_textbook_is_refused_with_the_reason_and_yaw_dampers_run_compiled():
    # yaw dampers are states of the compiled path (tests/test_yaw_damper_simulation.py holds it to
    # the reference); what it still refuses is the textbook twin, which runs on the reference path
    hs = vehicle_model(load_case("high_speed_car"))
    assert compiled_path_refusal(hs) is None
    assert vehicle_simulator(hs).engine == "compiled"
    tb = vehicle_model(_case("cone_bogie"), kinematics="textbook")
    assert "textbook" in compiled_path_refusal(tb)
    with pytest.raises(ModelError, match="textbook"):
        compile_vehicle(tb)
    with pytest.raises(ModelError, match="textbook"):
        simulate(tb, 50.0, y0=1e-3, t_end=0.01, engine="compiled")
    with pytest.raises(ModelError, match="textbook"):
        vehicle_simulator(tb, engine="compiled")
    assert vehicle_simulator(tb).engine == "reference"  # the default falls back
    m = vehicle_model(load_case("manchester_bogie"))
    sims = vehicle_simulator(m), vehicle_simulator(m, engine="reference")
    assert sims[0].engine == "compiled" and sims[0].fingerprint != sims[1].fingerprint


def test_the_crossing_treatment_keys_the_compiled_simulators(monkeypatch):
    """The resume stores' fingerprints hold the compiled integrators' crossing treatment (a verdict
    near V_nl moves with it at the tolerance's level), so that verdicts stored under the other
    treatment are not reused: the vehicle's and the single wheelset's fingerprints change with
    DEFAULT_CROSSING, the reference engines' do not."""
    import native_model.wheelset.compiled_kernels as wk
    from native_model.wheelset.equations_of_motion import wheelset_model
    from native_model.wheelset.nonlinear_simulator import native_simulator
    from railcore.contact_model import ContactForceModel
    from railcore.flange import FlangeContact

    car = vehicle_model(load_case("manchester_bogie"))
    ws = wheelset_model(load_case("s1002_uic60_wheelset"),
                        forces=ContactForceModel("shen_hedrick_elkins", 0.3, FlangeContact()))

    def prints():
        return (vehicle_simulator(car).fingerprint, vehicle_simulator(car, engine="reference").fingerprint,
                native_simulator(ws).fingerprint, native_simulator(ws, engine="reference").fingerprint)

    dense = prints()
    monkeypatch.setattr(wk, "DEFAULT_CROSSING", "redo")
    redo = prints()
    assert native_simulator(ws).engine == "compiled"
    assert dense[0] != redo[0] and dense[2] != redo[2]
    assert dense[1] == redo[1] and dense[3] == redo[3]


def test_dynamics_rows_are_the_single_calls():
    """_vdynamics_rows (the linearization's evaluations in one call) equals one _vdynamics call per
    row, bit for bit, q'' and the dashpot rates s' (a 2-car trainset with inter-car yaw dampers)."""
    from railcore.case_file import trainset_with_parameters
    from validation.trainset_convergence import trainset_of
    case = trainset_with_parameters(trainset_of(load_case("manchester_trainset_3"), 2), {"coupler.c_yd": 1e5})
    model = vehicle_model(case, forces=case.contact_forces)
    cv = compile_vehicle(model)
    n, m = model.n_dof, len(model.dampers)
    assert m > 0
    rng = np.random.default_rng(5)
    X = np.array([np.concatenate([*_random_state(model, cv, rng), 1e-4 * rng.standard_normal(m)]) for _ in range(4)])
    y = list(cv.y_index)
    X[:, y] = X[0, y]  # every row in the first row's regions
    regions = cv.regions(X[0, :n])
    guess = np.column_stack([0.5 * cv.arrays[3][:, 12]] * 2)
    scratch = (np.empty(n), np.empty((cv.n_wheelsets, 5)), np.empty(m), np.empty(m))
    got = np.empty((4, n + m))
    vk._vdynamics_rows(X, 60.0, regions, cv.arrays, guess.copy(), *scratch, got)
    for i in range(4):
        vk._vdynamics(X[i], 60.0, regions, cv.arrays, guess.copy(), False, *scratch)
        np.testing.assert_array_equal(got[i], np.concatenate([scratch[0], scratch[2]]))
