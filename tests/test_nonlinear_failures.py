"""Failed runs by kind (flange climb or numerical) and run progress, from the simulators up.

* :mod:`railcore.nonlinear_speed`: ``Verdict.failure_kind``, its ResultStore round trip (flange
  climbs stored, numerical failures not, records written before the field still load), the
  bisection and ramp results and their JSON.
* The simulators: the native model on S1002/UIC60 leaves its contact table on the flange at V_lin
  from 5 mm (a flange climb); a cone pushed past the flange-climb limit stops there; a table exit
  on a tread edge is numerical.
* Progress: :class:`RunProgress` from the reference DeNOC path, the compiled path and Exudyn;
  :class:`validation.cli_common.ProgressPrinter` throttles it.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

from railcore.case_file import load_case
from railcore.nonlinear_speed import (
    FLANGE_ANGLE,
    FLANGE_HEIGHT,
    CallableSimulator,
    History,
    ResultStore,
    RunProgress,
    SimulationFailure,
    bifurcation_diagram,
    flange_climb_limit,
    fraction_progress,
    nonlinear_critical_speed_bisection,
    nonlinear_critical_speed_ramp,
    run_speed,
    table_flange_edges,
)


def _decaying(V, y0, t_end):
    t = np.linspace(0.0, t_end, 501)
    return History(t=t, y=abs(y0) * np.exp(-t) * np.cos(12.0 * t), speed=np.full(t.shape, V), final_state=0.0)


def _sim(kind, fail_above=50.0, fingerprint="fk"):
    def constant(V, y0, t_end):
        if V > fail_above:
            raise SimulationFailure(f"x failed at V = {V:g} m/s, t = 0.5 s: left the table", V, 0.5, kind=kind)
        return _decaying(V, y0, t_end)
    return CallableSimulator(constant, fingerprint=fingerprint)


# ------------------------------------------------------------------ Verdict.failure_kind and the store
def test_failure_kind_of_verdicts_and_its_store_round_trip(tmp_path):
    store = ResultStore(tmp_path / "s.json")
    ok = run_speed(_sim("flange_climb"), 40.0, 1e-3, 10.0, 2.0, store=store)
    climb = run_speed(_sim("flange_climb"), 60.0, 1e-3, 10.0, 2.0, store=store)
    numeric = run_speed(_sim("numerical", fingerprint="fn"), 60.0, 1e-3, 10.0, 2.0, store=store)
    assert (ok.failure_kind, climb.failure_kind, numeric.failure_kind) == ("", "flange_climb", "numerical")
    assert climb.failed and climb.failure_time == 0.5 and not climb.hunting
    # the flange climb is a result of the model and is kept; the numerical failure is retried
    reopened = ResultStore(tmp_path / "s.json")
    assert len(reopened) == 2

    def refuse(V, y0, t_end):
        raise AssertionError("a stored run was simulated again")
    again = run_speed(CallableSimulator(refuse, fingerprint="fk"), 60.0, 1e-3, 10.0, 2.0, store=reopened)
    assert again.cached and again.failure_kind == "flange_climb" and again.message == climb.message
    assert again.to_dict()["failure_kind"] == "flange_climb"
    assert run_speed(CallableSimulator(refuse, fingerprint="fk"), 40.0, 1e-3, 10.0, 2.0,
                     store=reopened).failure_kind == ""


def test_records_written_before_failure_kind_still_load(tmp_path):
    # a store of the previous version: metrics records only, and ramp records without failure_kind
    key = ResultStore.key("constant", 40.0, 1e-3, 10.0, 2.0, "old")
    ramp_key = ResultStore.key("ramp", (90.0, 50.0), 1.0, 20.0, 2.0, "old", extra="t_settle=20.0|fraction=0.5")
    old = {"format": "railhunt-nonlinear-store", "version": 1, "entries": {
        key: {"rms_1": 1e-4, "rms_2": 5e-5, "amplitude": 1e-4, "reference": 1e-3, "frequency": 1.9,
              "t_final": 10.0, "stopped": False, "speed": 40.0},
        ramp_key: {"rate": 2.0, "V_start": 90.0, "V_end": 50.0, "status": "collapsed", "collapse_speed": 76.0,
                   "collapse_time": 7.0, "reference_amplitude": 1.0, "cached": False, "message": ""}}}
    (tmp_path / "old.json").write_text(json.dumps(old))
    store = ResultStore(tmp_path / "old.json")
    v = run_speed(CallableSimulator(_decaying, fingerprint="old"), 40.0, 1e-3, 10.0, 2.0, store=store)
    assert v.cached and v.verdict == "decaying" and v.failure_kind == ""

    def settle(V, y0, t_end):  # a large cycle at V_start, so that the ramp's stored record is used
        t = np.linspace(0.0, t_end, 2001)
        return History(t=t, y=np.cos(12.0 * t), speed=np.full(t.shape, V), final_state=1.0)
    res = nonlinear_critical_speed_ramp(CallableSimulator(settle, fingerprint="old"), 90.0, 1.0, 2.0, V_end=50.0,
                                        t_settle=20.0, window=2.0, store=store, max_halvings=1)
    assert res.runs[0].cached and res.runs[0].failure_kind == ""


def test_bisection_and_ramp_results_carry_the_failure_kind():
    res = nonlinear_critical_speed_bisection(_sim("numerical"), 30.0, 70.0, 1e-3, 10.0, window=2.0)
    assert res.status == "failed" and res.failure_kind == "numerical" and not res.converged
    d = json.loads(json.dumps(res.to_dict()))
    assert d["failure_kind"] == "numerical" and d["converged"] is False
    assert [v["failure_kind"] for v in d["verdicts"]] == ["", "numerical"]
    # a flange climb is on the unstable side: the search converges on where the climbs begin
    # (every run above 50 m/s climbs, every run below decays), within its 0.5 % bracket
    climbs = nonlinear_critical_speed_bisection(_sim("flange_climb"), 30.0, 70.0, 1e-3, 10.0, window=2.0)
    assert climbs.converged and climbs.failure_kind == ""
    assert climbs.bracket[0] <= 50.0 <= climbs.bracket[1] and climbs.speed == pytest.approx(50.0, rel=5e-3)
    assert {v.failure_kind for v in climbs.verdicts if v.speed > 50.0} == {"flange_climb"}
    ok = nonlinear_critical_speed_bisection(_sim("flange_climb", fail_above=1e9), 30.0, 70.0, 1e-3, 10.0, window=2.0)
    assert ok.status == "stable_at_V_max" and ok.failure_kind == ""

    def settle(V, y0, t_end):
        t = np.linspace(0.0, t_end, 2001)
        return History(t=t, y=np.cos(12.0 * t), speed=np.full(t.shape, V), final_state=1.0)

    def ramp(V_start, rate, y0, t_end):
        raise SimulationFailure("ramp left the table at t = 3 s", V_start + 3 * rate, 3.0, kind="flange_climb")
    r = nonlinear_critical_speed_ramp(CallableSimulator(settle, ramp), 90.0, 1.0, 2.0, V_end=50.0, t_settle=20.0,
                                      window=2.0)
    assert r.status == "failed" and r.failure_kind == "flange_climb" and r.runs[-1].failure_kind == "flange_climb"
    assert r.to_dict()["failure_kind"] == "flange_climb" and r.to_dict()["runs"][-1]["failure_kind"] == "flange_climb"


def test_a_failure_kind_must_be_known():
    with pytest.raises(ValueError, match="kind"):
        SimulationFailure("x", kind="derailed")
    d = bifurcation_diagram(_sim("numerical"), [40.0, 60.0], [1e-3], 10.0, window=2.0)
    assert [p.verdict.failure_kind for p in d.failures] == ["numerical"]


# ------------------------------------------------------------------ the flange-climb rules
def test_flange_climb_limit_of_the_cone_and_flange_edges_of_s1002():
    from railcore.flange import FlangeContact

    extent = FLANGE_HEIGHT / math.tan(FLANGE_ANGLE)
    assert extent == pytest.approx(0.0102, abs=1e-4)
    assert flange_climb_limit(FlangeContact()) == pytest.approx(9.1e-3 + extent)
    assert flange_climb_limit(FlangeContact(clearance=5e-3)) == pytest.approx(5e-3 + extent)
    table = load_case("s1002_uic60_wheelset").wheelset.profile.table()
    assert table_flange_edges(table) == (True, True)      # the table ends on both flanges

    class Narrow:  # a table that ends on the treads (contact angles of a few degrees)
        delta_l = np.radians([1.0, 1.4, 6.0])
        delta_r = np.radians([6.0, 1.4, 1.0])
    assert table_flange_edges(Narrow) == (False, False)


def test_s1002_at_the_linear_critical_speed_from_5_mm_climbs_the_flange():
    # the default bifurcation grid's last run: |y| leaves the 10 mm table at 0.25 s, the left wheel
    # on its flange (45.9 deg there)
    from validation.nonlinear_cli import linear_critical_speed, make_simulator

    case = load_case("s1002_uic60_wheelset")
    sim = make_simulator(case, "native", 1e-8)
    v = run_speed(sim, linear_critical_speed(case), 5e-3, 1.0, 0.2)
    assert v.failed and v.failure_kind == "flange_climb"
    assert 0.2 < v.failure_time < 0.3 and "left the contact table" in v.message and "left wheel on its flange" in v.message


def test_a_table_exit_on_a_tread_edge_is_numerical():
    from dataclasses import replace

    from railcore.errors import SimulationError
    from validation.nonlinear_cli import make_simulator

    sim = make_simulator(load_case("s1002_uic60_wheelset"), "native", 1e-8)
    exit_high = SimulationError("native simulation failed at V = 60 m/s, t = 1.5 s: left", reason="left_table",
                                y=0.0101)
    assert sim._failure(exit_high, 60.0).kind == "flange_climb"
    assert replace(sim, flange_edges=(True, False))._failure(exit_high, 60.0).kind == "numerical"
    exit_low = SimulationError("failed at V = 60 m/s, t = 1.5 s", reason="left_table", y=-0.0101)
    assert replace(sim, flange_edges=(True, False))._failure(exit_low, 60.0).kind == "flange_climb"
    collapse = SimulationError("failed at V = 60 m/s, t = 1.5 s", reason="step_collapse", y=0.009)
    f = sim._failure(collapse, 60.0)
    assert f.kind == "numerical" and f.time == 1.5


def test_a_cone_pushed_past_its_flange_stops_there_as_a_flange_climb():
    from validation.nonlinear_cli import make_simulator

    sim = make_simulator(load_case("suspended_wheelset_exact"), "native", 1e-7)
    assert sim.climb_limit == pytest.approx(flange_climb_limit(sim.model.forces.flange))
    # 0.5 mm below the limit, moving outwards at 0.5 m/s: past it within about a millisecond
    y = sim.climb_limit - 5e-4
    start = History(t=np.zeros(1), y=np.array([y]), speed=np.zeros(1),
                    final_state=np.array([0.0, y, 0.0, 0.0, 0.5, 0.0]))
    with pytest.raises(SimulationFailure) as e:
        sim.simulate(60.0, start, 0.05)
    assert e.value.kind == "flange_climb" and e.value.time < 0.01 and "past the flange" in str(e.value)


# ------------------------------------------------------------------ progress
def test_fraction_progress_reports_speed_time_and_elapsed():
    clock = iter([10.0, 12.5, 15.0])
    seen = []
    report = fraction_progress(seen.append, 10.0, lambda t: 40.0 - t, 5e-3, clock=lambda: next(clock))
    report(0.25)
    report(0.5)
    assert seen == [RunProgress(37.5, 5e-3, 2.5, 10.0, 2.5), RunProgress(35.0, 5e-3, 5.0, 10.0, 5.0)]
    assert fraction_progress(None, 10.0, lambda t: 1.0) is None
    assert fraction_progress(seen.append, 1.0, lambda t: 1.0, History(np.zeros(1), np.zeros(1), np.zeros(1))) is not None


def test_the_reference_denoc_path_reports_progress():
    from validation.nonlinear_cli import make_simulator

    sim = make_simulator(load_case("suspended_wheelset_exact"), "native", 1e-7)
    seen = []
    sim.simulate(80.0, 2e-3, 0.03, progress=seen.append)
    t = [p.t for p in seen]
    assert len(seen) >= 20 and t == sorted(t) and t[-1] == pytest.approx(0.03)
    assert all(p.speed == 80.0 and p.y0 == 2e-3 and p.t_end == 0.03 for p in seen)
    assert all(b.elapsed >= a.elapsed for a, b in zip(seen, seen[1:]))
    ramp = []
    sim.simulate(80.0, 2e-3, 0.01, ramp=(80.0, 79.0), progress=ramp.append)
    assert ramp and 79.0 <= ramp[-1].speed < 80.0


def test_the_compiled_path_and_exudyn_report_progress():
    from validation.nonlinear_cli import make_simulator

    case = load_case("s1002_uic60_wheelset")
    seen = []
    make_simulator(case, "native", 1e-8).simulate(40.0, 3e-3, 2.0, progress=seen.append)
    assert seen and seen[-1].t == pytest.approx(2.0) and seen[-1].speed == 40.0
    seen = []
    make_simulator(load_case("suspended_wheelset_exact"), "exudyn", 1e-8).simulate(60.0, 2e-3, 0.02,
                                                                                 progress=seen.append)
    # each 0.5 ms step is 2.5 % of the run, more than the 1 % between reports: one per step
    assert 30 <= len(seen) <= 40 and seen[-1].t == pytest.approx(0.02) and all(p.speed == 60.0 for p in seen)


def test_the_printer_throttles_and_rewrites_one_line_on_a_terminal():
    from validation.cli_common import ProgressPrinter, format_run_progress

    now = [0.0]
    out = io.StringIO()
    printer = ProgressPrinter(out, tty=False, first_after=3.0, period=10.0, clock=lambda: now[0])
    for k in range(61):  # a minute of a run reporting every second
        now[0] = float(k)
        printer(RunProgress(45.0, 8e-3, k / 60.0 * 10.0, 10.0, float(k)))
    lines = out.getvalue().splitlines()
    assert len(lines) == 6                                   # 3 s, then every 10 s: 3, 13, ..., 53
    assert lines[0] == "  run at V = 45.000 m/s from y0 = 8 mm: t = 0.50 of 10 s simulated, 3 s elapsed, about 57 s left"
    assert format_run_progress(RunProgress(45.0, None, 2.0, 10.0, 100.0)).endswith(
        "t = 2.00 of 10 s simulated, 1 min 40 s elapsed, about 6 min 40 s left")
    tty = io.StringIO()
    printer = ProgressPrinter(tty, tty=True, clock=lambda: now[0])
    now[0] = 100.0
    printer(RunProgress(45.0, 8e-3, 5.0, 10.0, 4.0))
    printer.line("bisection [1/12] ...")
    assert tty.getvalue() == "\r\033[K" + format_run_progress(RunProgress(45.0, 8e-3, 5.0, 10.0, 4.0)) + \
        "\r\033[K" + "bisection [1/12] ...\n"
