"""Vehicle forward dynamics with the wheelsets' normal loads, time simulation and the nonlinear-speed
simulator (native_model.vehicle.dynamics, native_model.vehicle.simulation).

References, each independent of what is tested:
- the linear-creep accelerations of native_model.vehicle.equations_of_motion;
- the suspended wheelset's own centred run (native_model.wheelset.static) and its reactions;
- Newton's second law for the whole vehicle in z (weights, rails, fixed-frame elements);
- the linearization's eigenvalue and eigenvector for a run started on that eigenvector;
- finite differences of the floor points' positions.

The Python right-hand side costs ~10-20 ms per evaluation, so the runs are short (< 1 s simulated).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from vehicle_cases import CONE_BOGIE, CONE_CAR

from native_model.vehicle.dynamics import dynamics, rail_forces, static_normal_loads
from native_model.vehicle.equations_of_motion import accelerations, states
from native_model.vehicle.force_elements import element_wrenches
from native_model.vehicle.linearization import linearize
from native_model.vehicle.model import vehicle_model
from native_model.vehicle.simulation import (
    VehicleSimulationError,
    floor_motion,
    floor_points,
    simulate,
    vehicle_simulator,
)
from native_model.wheelset.equations_of_motion import wheelset_model
from native_model.wheelset.static import centred_run
from railcore.case_file import case_from_mapping, load_case
from railcore.contact_model import ContactForceModel
from railcore.flange import FlangeContact
from railcore.nonlinear_speed import History, SimulationFailure, Simulator, classify, flange_climb_limit, run_speed

SHE = ContactForceModel("shen_hedrick_elkins", 0.3)

#: The shared conical car and bogie (tests/vehicle_cases.py).
CAR, BOGIE = CONE_CAR, CONE_BOGIE

#: The cone bogie's linear critical speed, m/s (find_critical_speeds on its speed family: 115.506
#: m/s, 5.34 Hz); the growth test runs at 1.2 and 0.8 times it.
CONE_BOGIE_V_CR = 115.5


def cone(base):
    return case_from_mapping(copy.deepcopy(base), f"{base['case']['name']}.toml")


def random_state(model, seed, scale=1e-3):
    rng = np.random.default_rng(seed)
    return scale * rng.standard_normal(model.n_dof), 10 * scale * rng.standard_normal(model.n_dof)


# --------------------------------------------------------------------------------------------------
# the forward dynamics
# --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("base", ["manchester_bogie", CAR])
def test_linear_creep_dynamics_equal_the_accelerations(base):
    # Same equations (V2), evaluated once per body instead of through the residual: equal to
    # rounding; 1e-12 of the largest acceleration.
    case = load_case(base) if isinstance(base, str) else cone(base)
    model = vehicle_model(case)
    q, qd = random_state(model, 3)
    want = accelerations(model, q, qd, 55.0)
    got = dynamics(model, q, qd, 55.0)
    assert np.max(np.abs(got.q_ddot - want)) <= 1e-12 * np.max(np.abs(want))
    # linear creep does not need the loads: they stay at their start, in one pass
    np.testing.assert_array_equal(got.normal_loads, static_normal_loads(model))
    assert got.iterations.max() == 1


def test_saturating_law_is_linear_for_small_creepages_and_converges():
    # Without spin creep (f12 = f22 = 0, so no centred prestress: on S1002 the spin creep at the
    # centred contact puts Shen-Hedrick-Elkins at a tangent 0.9 of linear) and at tiny creepages
    # (1e-6 rad, 1e-5 m/s: |F_lin| / (mu N) ~ 1e-4), the law deviates from linear by ~u/3:
    # 1e-3 of the largest acceleration is a wide margin.
    base = copy.deepcopy(BOGIE)
    base["creep"] = {**base["creep"], "f12": 0.0, "f22": 0.0}
    lin, sat = vehicle_model(cone(base)), vehicle_model(cone(base), forces=SHE)
    q, qd = random_state(lin, 5, scale=1e-6)
    a_lin = accelerations(lin, q, qd, 60.0)
    d = dynamics(sat, q, qd, 60.0)
    assert d.converged
    assert np.max(np.abs(d.q_ddot - a_lin)) < 1e-3 * np.max(np.abs(a_lin))
    assert np.max(np.abs(d.q_ddot - a_lin)) > 0.0  # the law did act
    # a saturated, strongly yawed state of the Manchester bogie (creepages ~1e-2, 8 mrad): the
    # loads still converge (contraction ~0.1 per pass)
    case = load_case("manchester_bogie")
    model = vehicle_model(case, forces=case.contact_forces)
    q, qd = random_state(model, 6, scale=3e-3)
    d = dynamics(model, q, qd, 60.0)
    assert d.converged and 1 < d.iterations.max() <= 20


@pytest.mark.parametrize("name", ["manchester_car", "cone_bogie"])
def test_centred_normal_loads(name):
    # At the centred reference the rails carry W_j per wheelset, W_j / 2 per wheel by symmetry.
    # The *normal* load is not W_j / 2: the normal is tilted by the contact angle and the centred
    # spin creep has a vertical component, so the test is on the vertical rail force per wheel
    # (normal load along the normal + creep force): W_j / 2 to 1e-9 relative (rounding: measured
    # 1e-16), the two wheels equal to 1e-12, and the vehicle at rest (|q_ddot| < 1e-9).
    case = load_case(name) if name.startswith("manchester") else cone(BOGIE)
    model = vehicle_model(case, forces=SHE)
    z = np.zeros(model.n_dof)
    d = dynamics(model, z, z, 50.0)
    W = model.assembly.vehicle.axle_loads
    assert d.converged and np.max(np.abs(d.q_ddot)) < 1e-9
    assert np.max(d.balance) < 1e-9 * W.max()
    np.testing.assert_allclose(d.normal_loads[:, 0], d.normal_loads[:, 1], rtol=1e-12)
    F = rail_forces(model, z, z, 50.0, d.normal_loads)
    np.testing.assert_allclose(F[:, 2] / 2, W / 2, rtol=1e-9)
    assert np.max(np.abs(F[:, :2])) < 1e-9 * W.max()


def test_one_wheelset_vehicle_loads_equal_the_suspended_wheelset():
    # the vehicle's reactions with its gravity and axlebox preloads are the suspended wheelset's
    # with its dead load W, centred and displaced (lateral, no yaw: the 2-D table is exact there)
    case = load_case("s1002_uic60_wheelset")
    model = vehicle_model(case, forces=SHE)
    wm = wheelset_model(case, SHE)
    z = np.zeros(model.n_dof)
    np.testing.assert_allclose(dynamics(model, z, z, 60.0).normal_loads[0], centred_run(wm, 60.0).normal_loads,
                               rtol=1e-9)
    from native_model.wheelset.equations_of_motion import dynamics as wheelset_dynamics

    q, qd = np.array([0.0, 0.003, 0.0]), np.array([0.01, 0.05, 0.02])
    qdd_w, loads_w, _ = wheelset_dynamics(wm, q, qd, 60.0)
    d = dynamics(model, q, qd, 60.0)
    np.testing.assert_allclose(d.normal_loads[0], loads_w, rtol=1e-8)
    np.testing.assert_allclose(d.q_ddot, qdd_w, rtol=1e-7, atol=1e-9 * np.max(np.abs(qdd_w)))


@pytest.mark.parametrize("name", ["manchester_bogie", "manchester_car"])
def test_vertical_rail_forces_balance_the_weight(name):
    # Displaced (every body laterally and vertically, rolled and pitched; no yaw, where the 2-D
    # tables' linkage is exact) and at rest: Newton in z for the whole vehicle,
    #   sum_j F_z(rails on j) + sum_{e to the fixed frame} f_z - sum_b m_b g = sum_b m_b z''_b,
    # with z''_b the CG's vertical acceleration (a wheelset's from its linkage, S q'' + S' q').
    # 1e-9 of the weight (measured ~1e-12).
    case = load_case(name)
    model = vehicle_model(case, forces=case.contact_forces)
    rng = np.random.default_rng(11)
    q = np.zeros(model.n_dof)
    for i, c in enumerate(model.coordinates):
        if not c.endswith(".psi") and not c.endswith(".x"):
            q[i] = 2e-3 * rng.standard_normal()
    qd = np.zeros(model.n_dof)
    V = 1.0  # nearly static: the creep forces of the displaced wheelsets are still there
    d = dynamics(model, q, qd, V)
    assert d.converged and np.max(d.balance) < 1e-6 * model.assembly.vehicle.axle_loads.max()
    rails = rail_forces(model, q, qd, V, d.normal_loads)[:, 2].sum()
    sts = states(model, q, qd, V)
    fixed = 0.0
    for e in model.elements:
        if e.upper is None:
            lower = model.part(e.lower)
            fixed += element_wrenches(e, (lower, sts[model.index(e.lower)].data), None)[0][5]
    sl = model.slices()
    weight = inertia = 0.0
    for p, st in zip(model.parts, sts):
        weight += p.body.mass * model.g
        s = sl[p.body.name]
        if p.is_wheelset:
            from native_model.wheelset.equations_of_motion import convective_joint_acceleration

            q3, qd3 = np.zeros(3), np.zeros(3)
            q3[list(p.free)], qd3[list(p.free)] = q[s], qd[s]
            z_ddot = (st.S @ d.q_ddot[s] + convective_joint_acceleration(p.wheelset, q3, qd3, V))[2]
        else:
            z_ddot = d.q_ddot[s][list(p.body.coordinates).index("z")]
        inertia += p.body.mass * z_ddot
    assert abs(rails + fixed - weight - inertia) < 1e-9 * weight
    assert abs(inertia) > 1e-3 * weight  # the state is not an equilibrium: the check has teeth


# --------------------------------------------------------------------------------------------------
# time simulation
# --------------------------------------------------------------------------------------------------

def _hunting_mode(model, V):
    L = linearize(model, V)
    n = model.n_dof
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(L.M, L.K), -np.linalg.solve(L.M, L.C)]])
    lam, vec = np.linalg.eig(A)
    k = np.argmax(np.where(lam.imag > 10.0, lam.real, -np.inf))  # the least damped oscillation (> 1.6 Hz)
    v = vec[:, k] / vec[model.coordinates.index("w1.y"), k]
    return lam[k], v


@pytest.mark.parametrize("factor,verdict", [(1.2, "growing"), (0.8, "decaying")])
def test_cone_bogie_run_follows_the_linear_eigenvalue(factor, verdict):
    # Started on the hunting eigenvector (real part, w1.y = 10 um: the creepages ~1e-5 keep it
    # linear), the run is that mode alone: y(t) = Re(v e^(lambda t)) to the nonlinear terms
    # (~1e-5 relative) and the integrator's error. Its envelope ratio over the last ~3 periods
    # is exp(Re lambda dt) to 1 % (measured 1e-4), and the nonlinear-speed classifier calls it
    # growing above and decaying below the critical speed. A start from w1 alone would also
    # excite the slow overdamped mode (-0.7 1/s) and blur the ratio at the % level in 0.5 s.
    # RK45 at rtol 1e-6: ~500 evaluations, measured 1.5e-6 from the linear solution.
    model = vehicle_model(cone(BOGIE))
    V = factor * CONE_BOGIE_V_CR
    lam, v = _hunting_mode(model, V)
    n = model.n_dof
    s0 = 1e-5 * v.real
    sim = vehicle_simulator(model, rtol=1e-6, atol=1e-13, method="RK45", output_period=1e-3)
    assert isinstance(sim, Simulator)
    start = History(t=np.zeros(1), y=np.array([s0[model.coordinates.index("w1.y")]]), speed=np.array([V]),
                    final_state=s0)
    h = sim.simulate(V, start, 0.5)
    want = 1e-5 * (v[model.coordinates.index("w1.y")] * np.exp(lam * h.t)).real
    assert np.max(np.abs(h.y - want)) < 1e-3 * np.max(np.abs(want))
    a = np.abs(h.y)
    peaks = [k for k in range(1, a.size - 1) if a[k] >= a[k - 1] and a[k] > a[k + 1] and h.t[k] > 0.1]
    k0, k1 = peaks[0], peaks[-1]
    ratio = a[k1] / a[k0]
    assert ratio == pytest.approx(np.exp(lam.real * (h.t[k1] - h.t[k0])), rel=1e-2)
    assert classify(h, 0.2, reference=1e-5).verdict == verdict
    assert h.stats["nfev"] > 0 and h.stats["s_per_simulated_s"] > 0


def test_floor_accelerations_are_second_derivatives_of_the_floor_positions():
    # A smooth carbody trajectory q(t) = q0 + v t + a t^2/2 + j t^3/6 through every carbody
    # coordinate; the rigid-body formula at t = 0 against the central difference of the floor
    # points' positions with h = 1e-4 s: the difference's error is h^2/12 p'''' ~ 1e-9 m/s^2
    # against accelerations ~1 m/s^2, so 1e-6 relative.
    model = vehicle_model(cone(CAR))
    pts = floor_points(model)
    assert [p.name for p in pts] == ["b1", "mid", "b2"]
    np.testing.assert_allclose([p.point[2] for p in pts], 1.2)
    rng = np.random.default_rng(2)
    q0, v, a, j = (s * rng.standard_normal(model.n_dof) for s in (0.02, 0.3, 2.0, 10.0))

    def pos(t):
        q = q0 + v * t + a * t ** 2 / 2 + j * t ** 3 / 6
        return floor_motion(model, pts, q, v, a)[0]

    h = 1e-4
    fd = (pos(h) - 2 * pos(0.0) + pos(-h)) / h ** 2
    _, acc = floor_motion(model, pts, q0, v, a)
    assert np.max(np.abs(acc - fd)) < 1e-6 * np.max(np.abs(acc))
    # the floor height parameter moves the points, and a bogie has no floor
    assert floor_points(model, 1.0)[0].point[2] == 1.0
    assert floor_points(vehicle_model(cone(BOGIE))) == ()


def test_car_simulation_outputs_by_name():
    # A short saturating run of the cone car from w1 at 2 mm: every output by name; the floor
    # accelerations against the central differences of the floor positions along the run
    # (1 ms grid, ~4 Hz motion: (omega h)^2 / 12 ~ 1e-5, plus the interpolation error of the
    # dense output; 2e-3 of the largest), loads that sum to the axle loads within the dynamic
    # load transfer (2 %).
    model = vehicle_model(cone(CAR), forces=SHE)
    r = simulate(model, 60.0, y0=2e-3, t_end=0.04, output_period=1e-3, rtol=1e-7, atol=1e-12)
    assert r.lateral("w1")[0] == 2e-3 and r.lateral("w2")[0] == 0.0
    names = r.names()
    for name in ("w1.y", "c.phi_dot", "w4.N_left", "floor.mid.ay", "floor.b2.az", "speed"):
        assert name in names and r.series(name).shape == r.t.shape
    with pytest.raises(KeyError):
        r.series("w9.y")
    W = model.assembly.vehicle.axle_loads
    np.testing.assert_allclose(r.normal_loads.sum(axis=2), W * np.ones((r.t.size, 1)), rtol=2e-2)
    pts = r.floor
    P = np.array([floor_motion(model, pts, r.q[:, k], r.q_dot[:, k], np.zeros(model.n_dof))[0]
                  for k in range(r.t.size)])
    dt = r.t[1] - r.t[0]
    fd = (P[2:] - 2 * P[1:-1] + P[:-2]) / dt ** 2
    acc = r.floor_acceleration[1:-1]
    assert np.max(np.abs(acc)) > 1e-3  # the floor moves
    assert np.max(np.abs(acc - fd)) < 2e-3 * np.max(np.abs(acc))


# --------------------------------------------------------------------------------------------------
# failure kinds
# --------------------------------------------------------------------------------------------------

def test_leaving_the_table_on_the_flange_is_a_flange_climb():
    # w2 started just outside the S1002/UIC60 table (+-10 mm, its edges on the flange): the first
    # evaluation leaves it; the run names the wheelset and calls it a flange climb, and
    # run_speed records a failed verdict of that kind
    case = load_case("manchester_bogie")
    model = vehicle_model(case, forces=case.contact_forces)
    s0 = np.zeros(2 * model.n_dof)
    s0[model.coordinates.index("w2.y")] = 0.0101
    with pytest.raises(VehicleSimulationError) as info:
        simulate(model, 50.0, s0, 0.01, derived=False)
    assert info.value.kind == "flange_climb" and info.value.wheelset == "w2" and info.value.reason == "left_table"
    sim = vehicle_simulator(model)
    assert sim.max_disturbance == pytest.approx(0.01)
    v = run_speed(sim, 50.0, 0.0101, 0.01, 0.004)
    assert v.failed and v.failure_kind == "flange_climb"


def test_cone_flange_spring_climb_limit_stops_the_run_as_a_flange_climb():
    flange = FlangeContact()
    model = vehicle_model(cone(BOGIE), forces=ContactForceModel("shen_hedrick_elkins", 0.3, flange=flange))
    limit = flange_climb_limit(flange)
    s0 = np.zeros(2 * model.n_dof)
    s0[model.coordinates.index("w2.y")] = limit - 1e-4
    # outwards at 0.5 m/s against the flange spring's ~200 m/s^2: it stops 0.6 mm further out, past
    # the limit 0.1 mm away (reached in ~0.2 ms)
    s0[model.n_dof + model.coordinates.index("w2.y")] = 0.5
    r = simulate(model, 50.0, s0, 0.003, derived=False)
    assert r.event == "flange_climb" and r.t[-1] < 0.001
    sim = vehicle_simulator(model)
    with pytest.raises(SimulationFailure) as info:
        sim.simulate(50.0, History(t=np.zeros(1), y=np.zeros(1), speed=np.array([50.0]), final_state=s0), 0.003)
    assert info.value.kind == "flange_climb"
    # the simulators of two contact models never share a store
    assert sim.fingerprint != vehicle_simulator(vehicle_model(cone(BOGIE), forces=SHE)).fingerprint
