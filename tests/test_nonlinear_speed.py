"""Nonlinear critical speed (railcore.nonlinear_speed) on a known-answer system.

The test system is the subcritical Hopf normal form in polar form,

    r' = r (mu(V) + r^2 - r^4),   theta' = omega,   mu(V) = (V - V_H) / V_H,   y = r cos(theta),

integrated with solve_ivp (r only; theta = theta_0 + omega t exactly). Exact answers: the
centred state loses stability at V_H (linear critical speed); the large cycle exists for
mu > -1/4 with r^2 = (1 + sqrt(1 + 4 mu)) / 2 and folds at mu = -1/4, V_fold = 0.75 V_H (the
nonlinear critical speed); both attractors coexist on (V_fold, V_H). A ramp through the fold
lags it by ~ rate^(2/3) (slow passage through a saddle-node), which the ramp test measures.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from railcore.case_file import load_case
from railcore.nonlinear_speed import (
    CallableSimulator,
    Criterion,
    History,
    ResultStore,
    SimulationFailure,
    bifurcation_diagram,
    hopf_character,
    classify,
    collapse_speed,
    nonlinear_critical_speed_bisection,
    nonlinear_critical_speed_ramp,
    run_speed,
)

V_H = 100.0                 # m/s, Hopf (linear critical) speed
V_FOLD = 0.75 * V_H         # m/s, fold of the large cycle (mu = -1/4)
FREQ = 2.0                  # Hz
OMEGA = 2.0 * math.pi * FREQ
DT = 0.02                   # s, output grid (25 samples per period)
T_END, WINDOW = 200.0, 20.0  # s


def mu(V):
    return (V - V_H) / V_H


def large_cycle(V):
    return math.sqrt(0.5 * (1.0 + math.sqrt(1.0 + 4.0 * mu(V))))


class Hopf:
    """Simulator adapter of the normal form; counts its simulations."""

    def __init__(self, fail_above=None, fail_with=SimulationFailure, interrupt_at=None):
        self.calls = 0
        self.fail_above, self.fail_with, self.interrupt_at = fail_above, fail_with, interrupt_at
        self.sim = CallableSimulator(self.constant, self.ramp, fingerprint="hopf-normal-form")

    def _run(self, V_of_t, y0, t_end):
        self.calls += 1
        if self.interrupt_at is not None and self.calls == self.interrupt_at:
            raise KeyboardInterrupt
        if self.fail_above is not None and V_of_t(0.0) > self.fail_above:
            if self.fail_with is SimulationFailure:
                raise SimulationFailure("step size collapsed", V_of_t(0.0), 12.5)
            raise self.fail_with(f"integration failed at t = 12.5 s")
        r0, th0 = y0.final_state if isinstance(y0, History) else (abs(y0), 0.0)
        sol = solve_ivp(lambda t, r: r * (mu(V_of_t(t)) + r ** 2 - r ** 4), (0.0, t_end), [r0],
                        rtol=1e-9, atol=1e-12, dense_output=True)
        t = np.arange(0.0, t_end + 0.5 * DT, DT)
        t = t[t <= t_end]
        r = sol.sol(t)[0]
        th = th0 + OMEGA * t
        return History(t=t, y=r * np.cos(th), speed=np.array([V_of_t(x) for x in t]), final_state=(r[-1], th[-1]))

    def constant(self, V, y0, t_end):
        return self._run(lambda t: V, y0, t_end)

    def ramp(self, V_start, rate, y0, t_end):
        return self._run(lambda t: V_start + rate * t, y0, t_end)


# ------------------------------------------------------------------ classification
def test_classify_the_three_regimes_and_nan():
    h = Hopf()
    assert classify(h.constant(60.0, 0.5, T_END), WINDOW, y0=0.5).verdict == "decaying"
    v = classify(h.constant(90.0, 1.0, T_END), WINDOW, y0=1.0)
    assert v.verdict == "persisting"
    assert v.amplitude == pytest.approx(large_cycle(90.0), rel=1e-3)
    assert v.frequency == pytest.approx(FREQ, rel=1e-6)
    assert v.wavelength == pytest.approx(90.0 / FREQ, rel=1e-6)
    # mu = 0.05 from 1e-4: still on its way up at the end -> growing
    assert classify(h.constant(105.0, 1e-4, 60.0), 10.0, y0=1e-4).verdict == "growing"
    bad = History(t=np.linspace(0, 10, 11), y=np.r_[np.ones(7), np.nan, np.ones(3)], speed=np.full(11, 80.0))
    v = classify(bad, 2.0)
    assert v.verdict == "failed" and v.failure_time == pytest.approx(7.0) and v.speed == 80.0
    with pytest.raises(ValueError, match="shorter than two windows"):
        classify(h.constant(90.0, 1.0, 10.0), 6.0)


# ------------------------------------------------------------------ bisection
def test_bisection_from_a_large_disturbance_finds_the_fold():
    h = Hopf()
    res = nonlinear_critical_speed_bisection(h.sim, 50.0, 120.0, 1.0, T_END, window=WINDOW, tol_rel=2e-3,
                                             max_speeds=14)
    assert res.status == "converged" and res.y0 == 1.0
    lo, hi = res.bracket
    assert hi - lo <= 2e-3 * res.speed
    # the bottleneck near the fold lasts ~ pi / sqrt(delta mu): resolvable to ~ (pi / T_END)^2 V_H
    assert abs(res.speed - V_FOLD) <= 2e-3 * V_FOLD + (math.pi / T_END) ** 2 * V_H
    assert all(v.verdict == "decaying" for v in res.verdicts if v.speed < V_FOLD - 0.1)
    assert len(res.verdicts) == res.n_simulations == h.calls


def test_bisection_from_a_small_disturbance_finds_the_hopf_speed():
    h = Hopf()
    res = nonlinear_critical_speed_bisection(h.sim, 50.0, 120.0, 0.01, T_END, window=WINDOW, tol_rel=2e-3,
                                             max_speeds=14)
    assert res.status == "converged"
    # growth rates below ratio_tol / window (here mu = 1e-3) read as "persisting"
    resolution = Criterion().ratio_tol / WINDOW * V_H
    assert abs(res.speed - V_H) <= 2e-3 * V_H + resolution


def test_bisection_end_checks_and_budget():
    h = Hopf()
    assert nonlinear_critical_speed_bisection(h.sim, 80.0, 120.0, 1.0, T_END, window=WINDOW).status == \
        "hunting_at_V_min"
    assert nonlinear_critical_speed_bisection(h.sim, 50.0, 70.0, 1.0, T_END, window=WINDOW).status == \
        "stable_at_V_max"
    res = nonlinear_critical_speed_bisection(h.sim, 50.0, 120.0, 1.0, T_END, window=WINDOW, tol_rel=1e-6,
                                             max_speeds=5)
    assert res.status == "max_speeds" and len(res.verdicts) == 5 and res.speed is not None


# ------------------------------------------------------------------ ramp
def test_ramp_converges_to_the_fold_within_its_tolerance_and_lag():
    h = Hopf()
    res = nonlinear_critical_speed_ramp(h.sim, 90.0, 1.0, 0.5, V_end=50.0, t_settle=20.0, window=2.0,
                                        max_halvings=12)
    assert res.status == "converged"
    speeds = [r.collapse_speed for r in res.runs]
    assert all(s < V_FOLD for s in speeds)             # collapse lags the fold
    assert np.all(np.diff(speeds) > 0)                  # slower ramps collapse closer to it
    assert abs(speeds[-1] - speeds[-2]) < 2e-3 * speeds[-1]
    lag = (speeds[-1] - speeds[-2]) / (2 ** (2 / 3) - 1)  # lag ~ rate^(2/3)
    assert V_FOLD - res.speed <= 2e-3 * V_FOLD + 1.5 * lag
    assert res.extrapolated == pytest.approx(V_FOLD, rel=5e-4)
    # the lag scaling itself: successive lag ratios near 2^(-2/3) = 0.63
    lags = V_FOLD - np.array(speeds)
    assert np.all(np.abs(lags[1:] / lags[:-1] - 2 ** (-2 / 3)) < 0.06)


def test_ramp_without_a_cycle_at_the_start():
    h = Hopf()
    res = nonlinear_critical_speed_ramp(h.sim, 70.0, 1.0, 0.5, V_end=50.0, t_settle=40.0, window=10.0)
    assert res.status == "no_cycle" and res.settle.verdict == "decaying"


def test_collapse_speed_criterion_on_a_synthetic_envelope():
    t = np.arange(0.0, 100.0, 0.01)
    A = np.where(t < 60.0, 1.0, np.exp(-(t - 60.0)))
    h = History(t=t, y=A * np.sin(2 * np.pi * t), speed=100.0 - 0.5 * t)
    status, V, tc, A_ref = collapse_speed(h, window=5.0, fraction=0.5)
    assert status == "collapsed" and A_ref == pytest.approx(1.0, abs=1e-6)
    assert tc == pytest.approx(60.0 + math.log(2.0), abs=0.3)  # half-period resolution
    assert V == pytest.approx(100.0 - 0.5 * tc)


# ------------------------------------------------------------------ bifurcation diagram
def test_bifurcation_diagram_shows_both_branches_of_the_subcritical_hopf():
    h = Hopf()
    speeds = [60.0, 70.0, 80.0, 90.0, 95.0, 105.0, 110.0]
    d = bifurcation_diagram(h.sim, speeds, [0.01, 1.0], T_END, window=WINDOW)
    small, large = d.branch(0.01), d.branch(1.0)
    for p in small:
        if p.speed < V_H:
            assert p.verdict.verdict == "decaying" and p.amplitude < 1e-3
        else:
            assert p.verdict.verdict == "persisting"
            assert p.amplitude == pytest.approx(large_cycle(p.speed), rel=1e-3)
    for p in large:
        if p.speed < V_FOLD:
            assert p.verdict.verdict == "decaying" and p.amplitude < 1e-3
        else:
            assert p.verdict.verdict == "persisting"
            assert p.amplitude == pytest.approx(large_cycle(p.speed), rel=1e-3)
            assert p.verdict.frequency == pytest.approx(FREQ, rel=1e-6)
            assert p.verdict.wavelength == pytest.approx(p.speed / FREQ, rel=1e-6)
    # coexistence: the diagram itself must show both attractors (the small disturbance decays, the
    # large one persists) at exactly the speeds between the fold and V_H (80, 90, 95 m/s) and
    # nowhere else; the two amplitudes differ there by more than the large cycle at the fold,
    # sqrt(1/2) = 0.707, less the 1e-3 allowed for the decayed one
    coexisting = [a.speed for a, b in zip(small, large, strict=True)
                  if a.verdict.verdict == "decaying" and b.verdict.verdict == "persisting"]
    assert coexisting == [V for V in speeds if V_FOLD < V < V_H] == [80.0, 90.0, 95.0]
    for a, b in zip(small, large, strict=True):
        assert a.speed == b.speed
        if a.speed in coexisting:
            assert b.amplitude - a.amplitude > math.sqrt(0.5) - 1e-3
        else:
            assert a.verdict.verdict == b.verdict.verdict
    assert len(json.loads(json.dumps(d.to_dict()))["points"]) == 2 * len(speeds)
    assert hopf_character(d, V_H) == "subcritical"
    assert hopf_character(d, None) == "undetermined"
    # only the small disturbance, speeds below V_H: no cycle at all
    assert hopf_character(bifurcation_diagram(h.sim, [60.0, 70.0], [0.01], T_END, window=WINDOW), V_H) == "undetermined"


def test_supercritical_normal_form_is_called_supercritical():
    """r' = r (mu - r^2): the cycle sqrt(mu) exists only above V_H, from any disturbance."""
    def run(V, y0, t_end):
        sol = solve_ivp(lambda t, r: r * (mu(V) - r ** 2), (0.0, t_end), [abs(y0)], rtol=1e-9, atol=1e-12,
                        dense_output=True)
        t = np.arange(0.0, t_end + 0.5 * DT, DT)
        return History(t=t, y=sol.sol(t)[0] * np.cos(OMEGA * t), speed=np.full(t.shape, V))

    sim = CallableSimulator(run, fingerprint="supercritical-normal-form")
    d = bifurcation_diagram(sim, [80.0, 95.0, 105.0, 110.0], [0.01, 1.0], T_END, window=WINDOW)
    assert [p.verdict.hunting for p in d.branch(1.0)] == [False, False, True, True]
    assert hopf_character(d, V_H) == "supercritical"


# ------------------------------------------------------------------ store / resume
def test_store_resumes_without_new_simulations(tmp_path):
    path = tmp_path / "store.json"
    h = Hopf()
    first = nonlinear_critical_speed_bisection(h.sim, 50.0, 120.0, 1.0, T_END, window=WINDOW,
                                               store=ResultStore(path))
    n = h.calls
    assert n == first.n_simulations == len(first.verdicts) and len(ResultStore(path)) == n
    lines = []
    again = nonlinear_critical_speed_bisection(h.sim, 50.0, 120.0, 1.0, T_END, window=WINDOW,
                                               store=ResultStore(path), progress=lines.append)
    assert h.calls == n and again.n_simulations == 0
    assert again.speed == first.speed and all(v.cached for v in again.verdicts)
    assert len(lines) == len(again.verdicts) and all("[stored]" in s for s in lines)
    # a different disturbance, window or model fingerprint is a different key
    other = CallableSimulator(h.constant, h.ramp, fingerprint="another model")
    run_speed(other, 90.0, 1.0, T_END, WINDOW, store=ResultStore(path))
    assert h.calls == n + 1


def test_interrupted_run_resumes_from_its_finished_speeds(tmp_path):
    path = tmp_path / "store.json"
    h = Hopf(interrupt_at=4)
    with pytest.raises(KeyboardInterrupt):
        nonlinear_critical_speed_bisection(h.sim, 50.0, 120.0, 1.0, T_END, window=WINDOW, store=ResultStore(path))
    assert len(ResultStore(path)) == 3
    h2 = Hopf()
    res = nonlinear_critical_speed_bisection(h2.sim, 50.0, 120.0, 1.0, T_END, window=WINDOW,
                                             store=ResultStore(path))
    assert h2.calls == len(res.verdicts) - 3 == res.n_simulations
    assert sum(v.cached for v in res.verdicts) == 3


def test_ramp_and_diagram_resume(tmp_path):
    path = tmp_path / "store.json"
    h = Hopf()
    kw = dict(V_end=50.0, t_settle=20.0, window=2.0, rate_tol_rel=2e-2)
    a = nonlinear_critical_speed_ramp(h.sim, 90.0, 1.0, 0.5, store=ResultStore(path), **kw)
    d = bifurcation_diagram(h.sim, [70.0, 90.0], [0.01, 1.0], T_END, window=WINDOW, store=ResultStore(path))
    n = h.calls
    b = nonlinear_critical_speed_ramp(h.sim, 90.0, 1.0, 0.5, store=ResultStore(path), **kw)
    d2 = bifurcation_diagram(h.sim, [70.0, 90.0], [0.01, 1.0], T_END, window=WINDOW, store=ResultStore(path))
    assert h.calls == n and b.n_simulations == 0 and d2.n_simulations == 0
    assert b.speed == a.speed and [p.amplitude for p in d2.points] == [p.amplitude for p in d.points]


def test_store_refuses_a_foreign_file(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="not a readable result store"):
        ResultStore(p)
    p.write_text(json.dumps({"something": 1}))
    with pytest.raises(ValueError, match="railhunt-nonlinear-store"):
        ResultStore(p)


# ------------------------------------------------------------------ failures
@pytest.mark.parametrize("exc", [SimulationFailure, RuntimeError])
def test_a_failing_simulator_is_reported_as_failed_with_speed_and_time(exc, tmp_path):
    h = Hopf(fail_above=100.0, fail_with=exc)
    res = nonlinear_critical_speed_bisection(h.sim, 50.0, 120.0, 1.0, T_END, window=WINDOW,
                                             store=ResultStore(tmp_path / "s.json"))
    assert res.status == "failed" and res.speed is None
    bad = res.verdicts[-1]
    assert bad.verdict == "failed" and not bad.hunting
    assert bad.speed == 120.0 and bad.failure_time == pytest.approx(12.5)
    assert "step size collapsed" in bad.message or "integration failed" in bad.message
    assert len(ResultStore(tmp_path / "s.json")) == 1   # the failure is not stored: a resume retries it
    d = bifurcation_diagram(h.sim, [90.0, 110.0], [1.0], T_END, window=WINDOW)
    assert [p.verdict.verdict for p in d.points] == ["persisting", "failed"]


def test_programming_errors_are_not_swallowed():
    def broken(V, y0, t_end):
        raise TypeError("bug")
    with pytest.raises(TypeError):
        run_speed(CallableSimulator(broken), 80.0, 1.0, 10.0, 2.0)


def test_simulator_without_ramp_says_so():
    sim = CallableSimulator(Hopf().constant)
    with pytest.raises(NotImplementedError):
        sim.simulate(90.0, 1.0, 10.0, ramp=(90.0, 80.0))


# ------------------------------------------------------------------ native wiring (short)
def test_native_adapter_smoke():
    from native_model.wheelset.equations_of_motion import wheelset_model
    from native_model.wheelset.simulation import simulate
    from railcore.case_file import load_case
    from railcore.contact_model import ContactForceModel
    from railcore.flange import FlangeContact
    from native_model.wheelset.nonlinear_simulator import native_simulator

    model = wheelset_model(load_case("suspended_wheelset_exact"),
                           forces=ContactForceModel("shen_hedrick_elkins", 0.3, FlangeContact()))
    sim = native_simulator(model, output_period=1e-3, rtol=1e-7, atol=1e-10)
    assert sim.fingerprint.startswith("native:")
    h = sim.simulate(80.0, 2e-3, 0.06)
    assert h.t[-1] == pytest.approx(0.06) and np.all(np.isfinite(h.y)) and h.y[0] == 2e-3
    ref = simulate(model, 80.0, [0.0, 2e-3, 0.0], t_end=0.06, output_period=1e-3, rtol=1e-7, atol=1e-10)
    assert np.array_equal(h.y, ref.y)
    # a "ramp" from 80 to 80 m/s goes through the V(t) right-hand side: same motion to the tolerance
    r = sim.simulate(80.0, 2e-3, 0.06, ramp=(80.0, 80.0))
    assert np.max(np.abs(r.y - ref.y)) < 1e-6 * 2e-3 * 100
    # continuing from a history starts at its final state
    c = sim.simulate(80.0, h, 0.01)
    assert c.y[0] == h.y[-1]
    v = classify(h, 0.02, y0=2e-3)
    assert v.verdict in ("decaying", "persisting", "growing") and v.speed == 80.0


# ------------------------------------------------------------------ command line (Hopf simulator patched in)
def _parse(add, argv):
    import argparse

    p = argparse.ArgumentParser()
    add(p)
    return p.parse_args(argv)


@pytest.fixture
def hopf_cli(monkeypatch):
    from validation import nonlinear_cli

    h = Hopf()
    monkeypatch.setattr(nonlinear_cli, "make_simulator", lambda case, model, rtol, creep="frozen": h.sim)
    monkeypatch.setattr(nonlinear_cli, "linear_critical_speed", lambda case: V_H)
    return nonlinear_cli, h


def test_cli_nonlinear_speed_json_and_default_store(hopf_cli, tmp_path, monkeypatch, capsys):
    cli, h = hopf_cli
    monkeypatch.chdir(tmp_path)
    argv = ["suspended_wheelset_exact", "--json", "--y0", "1.0", "--t-end", "200", "--window", "20",
            "--tol-rel", "2e-3", "--max-speeds", "14"]
    assert cli.cmd_nonlinear_speed(_parse(cli.add_nonlinear_speed_arguments, argv)) == 0
    out, err = capsys.readouterr()
    s = json.loads(out)
    assert s["method"] == "bisection" and s["status"] == "converged"
    assert s["verdicts"][0]["speed"] == 0.5 * V_H and s["verdicts"][1]["speed"] == 1.1 * V_H  # default range
    assert abs(s["speed_m_s"] - V_FOLD) < 2e-3 * V_FOLD + (math.pi / 200) ** 2 * V_H
    assert s["linear_critical_speed_m_s"] == V_H and s["contact_forces"]["saturation"] == "shen_hedrick_elkins"
    assert err.count("\n") == len(s["verdicts"])           # one progress line per finished speed
    assert (tmp_path / "suspended_wheelset_exact.nonlinear-store.json").exists()
    n = h.calls
    assert cli.cmd_nonlinear_speed(_parse(cli.add_nonlinear_speed_arguments, argv)) == 0
    assert h.calls == n and json.loads(capsys.readouterr()[0])["n_simulations"] == 0


def test_cli_ramp_text(hopf_cli, tmp_path, capsys):
    cli, _ = hopf_cli
    argv = ["suspended_wheelset_exact", "--method", "ramp", "--y0", "1.0", "--v-start", "90", "--v-end", "50",
            "--rate0", "0.5", "--t-settle", "20", "--window", "2", "--store", str(tmp_path / "r.json")]
    assert cli.cmd_nonlinear_speed(_parse(cli.add_nonlinear_speed_arguments, argv)) == 0
    out = capsys.readouterr()[0]
    assert "collapse speed" in out and "extrapolated to rate 0" in out


def test_cli_bifurcation_writes_png_and_json(hopf_cli, tmp_path, capsys):
    cli, _ = hopf_cli
    argv = ["suspended_wheelset_exact", "--report", str(tmp_path / "rep"), "--speeds", "70", "80", "95", "105",
            "--y0", "0.01", "1.0", "--t-end", "200", "--window", "20"]
    assert cli.cmd_bifurcation(_parse(cli.add_bifurcation_arguments, argv)) == 0
    png = tmp_path / "rep" / "suspended_wheelset_exact_bifurcation.png"
    assert png.stat().st_size > 10_000
    d = json.loads((tmp_path / "rep" / "suspended_wheelset_exact_bifurcation.json").read_text())
    assert len(d["points"]) == 8 and d["linear_critical_speed_m_s"] == V_H and d["hopf"] == "subcritical"
    assert (tmp_path / "rep" / "suspended_wheelset_exact_bifurcation_store.json").exists()


def test_cli_refuses_exudyn_ramp_and_bad_options(tmp_path):
    from validation.cli import UsageError
    from validation import nonlinear_cli as cli

    # the Exudyn simulator runs at constant speed only: the ramp method must say so, not run
    with pytest.raises(UsageError, match="constant speed"):
        cli.cmd_nonlinear_speed(_parse(cli.add_nonlinear_speed_arguments,
                                       ["suspended_wheelset_exact", "--model", "exudyn", "--method", "ramp",
                                        "--store", str(tmp_path / "s.json")]))
    with pytest.raises(UsageError, match="--t-end"):
        cli.cmd_bifurcation(_parse(cli.add_bifurcation_arguments,
                                   ["suspended_wheelset_exact", "--report", str(tmp_path), "--t-end", "-1"]))


def test_cli_profile_defaults_and_creep_coefficient_option(tmp_path):
    from validation import nonlinear_cli as cli
    from validation.cli import UsageError

    assert cli.defaults_for(load_case("s1002_uic60_wheelset")) is cli.PROFILE_DEFAULTS
    assert cli.defaults_for(load_case("suspended_wheelset_exact")) is cli.CONE_DEFAULTS
    # Hertz coefficients need a contact table: a cone case is a usage error, not a traceback
    with pytest.raises(UsageError, match="creep-coefficients hertz: .*real profiles"):
        cli.cmd_nonlinear_speed(_parse(cli.add_nonlinear_speed_arguments,
                                       ["suspended_wheelset_exact", "--creep-coefficients", "hertz",
                                        "--store", str(tmp_path / "s.json")]))
    with pytest.raises(UsageError, match="--collapse-fraction"):
        cli.cmd_nonlinear_speed(_parse(cli.add_nonlinear_speed_arguments,
                                       ["s1002_uic60_wheelset", "--method", "ramp", "--collapse-fraction", "1.5",
                                        "--store", str(tmp_path / "s.json")]))


def test_profile_simulators_accept_disturbances_within_their_contact_table_only():
    from validation import nonlinear_cli as cli

    case = load_case("s1002_uic60_wheelset")
    assert cli.make_simulator(case, "native", 1e-8).max_disturbance == pytest.approx(0.01)
    assert cli.make_simulator(case, "exudyn", 1e-8).max_disturbance == pytest.approx(0.01)
    # a cone with the flange spring: up to where the wheel would have climbed its flange (19.3 mm)
    assert cli.make_simulator(load_case("suspended_wheelset_exact"), "native", 1e-8).max_disturbance == \
        pytest.approx(9.1e-3 + 0.028 / math.tan(math.radians(70.0)))
