"""The --full vehicle comparison's logic (validation/vehicle_nonlinear_comparison.py) on a
known-answer system, in place of the two vehicle models (whose runs cost minutes).

Both "models" are the subcritical Hopf normal form r' = k r (mu + r^2 - r^4), mu = (V - V_H) / V_H,
y = A r cos(2 pi f t), whose large cycle folds at mu = -1/4 (V_fold = 0.75 V_H): the nonlinear
critical speed. The "Exudyn" one has its fold moved by a given fraction; the check must pass for
a move of 0.5 % and fail for 2 % (the tolerance is 1 %), and the limit cycles of two equal models
must agree."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import validation.nonlinear_cli as nonlinear_cli
import validation.vehicle_nonlinear_comparison as vnc
from railcore.nonlinear_speed import CallableSimulator, History

V_H, K, A, FREQ = 100.0, 5.0, 1e-3, 7.0   # m/s, 1/s, m, Hz


def normal_form(fold_shift: float, name: str) -> CallableSimulator:
    V_fold = 0.75 * V_H * (1.0 + fold_shift)

    def constant(V, y0, t_end):
        m = (V - V_fold) / V_H - 0.25    # mu, with the fold at V_fold
        sol = solve_ivp(lambda t, r: K * r * (m + r ** 2 - r ** 4), (0.0, t_end), [abs(y0) / A], rtol=1e-9,
                        atol=1e-12, dense_output=True)
        t = np.arange(0.0, t_end + 1e-9, 2e-3)
        return History(t=t, y=A * sol.sol(t)[0] * np.cos(2 * math.pi * FREQ * t), speed=np.full(t.size, V))

    return CallableSimulator(constant, fingerprint=f"{name}:{fold_shift}")


def run(monkeypatch, tmp_path, shift, V_lin=V_H):
    native, exudyn = normal_form(0.0, "native"), normal_form(shift, "exudyn")
    monkeypatch.setattr(vnc, "applicable", lambda case: None)
    monkeypatch.setattr(vnc, "_simulators", lambda case: (native, exudyn))
    t = np.linspace(0.0, 1.0, 11)
    monkeypatch.setattr(vnc, "time_response_checks", lambda case, V_lin, progress: (
        [], {"history": {"speed_m_s": 0.9 * V_lin, "t": t, "native": 0 * t, "exudyn_t": t, "exudyn": 0 * t}}))
    monkeypatch.setattr(nonlinear_cli, "contact_forces_summary", lambda case: ("normal form", {}))
    return vnc.compare_vehicle_nonlinear(SimpleNamespace(name="normal_form"), tmp_path, V_lin, progress=lambda s: None)


@pytest.mark.parametrize("shift, passes", [(0.005, True), (-0.005, True), (0.02, False), (-0.02, False)])
def test_the_fold_bracket_check(monkeypatch, tmp_path, shift, passes):
    r = run(monkeypatch, tmp_path, shift)
    speed = next(c for c in r["checks"] if c["name"].startswith("nonlinear critical speed"))
    # the native bisection finds the fold to its 0.5 % bracket
    assert speed["native"] == pytest.approx(0.75 * V_H, rel=5e-3)
    assert speed["pass"] is passes, speed["detail"]
    assert (tmp_path / "normal_form_nonlinear_native_vs_exudyn.png").exists()


def test_equal_models_give_equal_limit_cycles(monkeypatch, tmp_path):
    r = run(monkeypatch, tmp_path, 0.0)
    cycle = [c for c in r["checks"] if "limit cycle" in c["name"] or "limit-cycle" in c["name"]]
    assert len(cycle) == 2 and all(c["pass"] and c["error"] < 1e-9 for c in cycle), cycle


def test_a_fold_far_below_the_linear_critical_speed_widens_the_bracket(monkeypatch, tmp_path):
    # V_lin 4 V_fold (as yaw dampers make it): the run at 0.3 V_lin already hunts; the search is
    # widened once to [0.09, 0.3] V_lin and finds the fold there
    r = run(monkeypatch, tmp_path, 0.005, V_lin=4 * 0.75 * V_H)
    assert r["native_bisection"]["status"] == "converged"
    assert r["native_bisection"]["speed_m_s"] == pytest.approx(0.75 * V_H, rel=5e-3)
    assert all(c["pass"] for c in r["checks"]), r["checks"]


def test_what_the_comparison_does_not_run(tmp_path):
    # a trainset (its Exudyn runs too dear for validate --full) and a cone vehicle are named as not
    # run, with no check
    from railcore.case_file import load_case
    from tests.uneven_cases import cone_bogie_case

    for case, why in ((load_case("manchester_trainset_3"), "an Exudyn trainset run costs"),
                      (cone_bogie_case(), "cone vehicles")):
        r = vnc.compare_vehicle_nonlinear(case, tmp_path, 100.0, progress=lambda s: None)
        assert why in r["not_run"] and r["checks"] == []
