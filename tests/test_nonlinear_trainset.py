"""Trainsets in the time simulations: both vehicle simulators take a trainset (its leading
wheelset c1.w1 carries the disturbance and the history), so nonlinear-speed and bifurcation run
on them like on a car (docs/trainsets.md, "Time simulations")."""

from __future__ import annotations

import numpy as np
import pytest

from test_trainset import SOFT, trainset

#: the two-car cone trainset's linear critical speed, m/s (vehicle_critical_speed, native, adaptive)
V_CR = 108.2617


@pytest.fixture(scope="module")
def case():
    return trainset(2, **SOFT)


def test_native_trainset_run_decays_below_the_linear_critical_speed(case):
    # 0.8 V_cr with the saturating law: a 3 mm disturbance of c1.w1 decays below the 5 % floor in
    # 3 s (measured 6e-6 m; 1.15 V_cr hunts on the flange, 14.5 mm, not run here for its 13 s)
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.simulation import vehicle_simulator
    from railcore.nonlinear_speed import run_speed

    sim = vehicle_simulator(vehicle_model(case, forces=case.contact_forces))
    assert sim.lead == "c1.w1" and sim.offset == "c1.w1" and sim.steady is None
    v = run_speed(sim, 0.8 * V_CR, 3e-3, 3.0, 1.0)
    assert v.verdict == "decaying" and v.amplitude < 0.05 * 3e-3 and v.frequency == pytest.approx(4.33, rel=0.02)


def test_exudyn_and_native_trainset_runs_agree(case):
    # Both simulators from the same 3 mm disturbance at 1.15 V_cr: the leading wheelset's history
    # over the first 50 ms (it swings by ~3 mm) agrees to 1e-5 m (the elastic contact's 1/k_n
    # offset and the fixed-step integrator; measured 2e-6 m at 0.1 s)
    from exudyn_models.nonlinear_simulator import exudyn_vehicle_simulator
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.simulation import vehicle_simulator

    V = 1.15 * V_CR
    ex = exudyn_vehicle_simulator(case, case.contact_forces).simulate(V, 3e-3, 0.05)
    nat = vehicle_simulator(vehicle_model(case, forces=case.contact_forces)).simulate(V, 3e-3, 0.05)
    assert ex.y[0] == nat.y[0] == pytest.approx(3e-3)
    assert np.max(np.abs(np.interp(ex.t, nat.t, nat.y) - ex.y)) < 1e-5
    assert np.ptp(ex.y) > 1e-3
