"""The command line when things go wrong: failed runs, searches that do not converge, Ctrl-C,
unusable output paths, repeated list options, amplitudes in the wrong unit.

Exit codes: 0 success, 1 a failed run or a search that did not converge, 2 bad input, 130
interrupted. The SIGINT tests send a real signal to a ``python -m validation.cli`` subprocess
in the middle of a run: on the reference DeNOC path (pure Python) and inside Exudyn's C++
solver (which reports a Ctrl-C in its user function as its own error).
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from railcore.nonlinear_speed import CallableSimulator, History, SimulationFailure
from validation import nonlinear_cli
from validation.cli import build_parser, main
from validation.cli_common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK

V_H = 100.0   # m/s, Hopf speed of the normal form below
FREQ = 2.0    # Hz


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------ a cheap simulator in the CLI
def _normal_form(V_of_t, y0, t_end, dt=0.02):
    """Subcritical Hopf normal form r' = r (mu + r^2 - r^4), y = r cos(2 pi f t), integrated by
    forward Euler on the output grid (accurate enough for verdicts; a test system, not a model)."""
    r = abs(y0) if not isinstance(y0, History) else y0.final_state
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    rs = np.empty_like(t)
    for k, tk in enumerate(t):
        rs[k] = r
        mu = (V_of_t(tk) - V_H) / V_H
        r = r + dt * r * (mu + r * r - r ** 4)
    return History(t=t, y=rs * np.cos(2 * math.pi * FREQ * t), speed=np.array([V_of_t(x) for x in t]),
                   final_state=rs[-1])


class FakeModel:
    """The normal form as a simulator, failing above ``fail_above`` (m/s) with ``kind``, or raising
    KeyboardInterrupt at its ``interrupt_at``-th run."""

    def __init__(self, fail_above=None, kind="numerical", interrupt_at=None):
        self.calls = 0
        self.fail_above, self.kind, self.interrupt_at = fail_above, kind, interrupt_at
        self.sim = CallableSimulator(self.constant, self.ramp, fingerprint=f"fake-{fail_above}-{kind}")

    def _check(self, V):
        self.calls += 1
        if self.interrupt_at is not None and self.calls >= self.interrupt_at:
            raise KeyboardInterrupt
        if self.fail_above is not None and V > self.fail_above:
            raise SimulationFailure(f"fake simulation failed at V = {V:g} m/s, t = 1.25 s: |y| = 10.1 mm left "
                                    "the contact table", V, 1.25, kind=self.kind)

    def constant(self, V, y0, t_end):
        self._check(V)
        return _normal_form(lambda t: V, y0, t_end)

    def ramp(self, V_start, rate, y0, t_end):
        self._check(V_start)
        return _normal_form(lambda t: V_start + rate * t, y0, t_end)


@pytest.fixture
def fake(monkeypatch):
    def install(model):
        monkeypatch.setattr(nonlinear_cli, "make_simulator", lambda case, name, rtol, creep="frozen": model.sim)
        monkeypatch.setattr(nonlinear_cli, "linear_critical_speed", lambda case: V_H)
        return model
    return install


BIF = ["bifurcation", "suspended_wheelset_exact", "--speeds", "70", "90", "110", "--y0", "1.0",
       "--t-end", "100", "--window", "20"]


@pytest.mark.parametrize("kind, words", [("flange_climb", "flange climb at V = 110.0000 m/s from y0 = 1000 mm"),
                                         ("numerical", "numerical failure at V = 110.0000 m/s from y0 = 1000 mm")])
def test_a_failed_bifurcation_run_is_named_and_exits_1(fake, capsys, tmp_path, kind, words):
    fake(FakeModel(fail_above=100.0, kind=kind))
    code, out, err = run(capsys, *BIF, "--report", tmp_path)
    assert code == EXIT_FAILED
    assert "3 runs (3 new, 1 FAILED" in out
    failed = [line for line in out.splitlines() if line.startswith("FAILED: ")]
    assert failed == [f"FAILED: {words} (t = 1.25 s: |y| = 10.1 mm left the contact table)"]
    d = json.loads((tmp_path / "suspended_wheelset_exact_bifurcation.json").read_text())
    assert d["n_failed"] == 1 and d["failure_kinds"] == [kind]
    assert [p["failure_kind"] for p in d["points"]] == ["", "", kind]
    assert d["contact_forces"]["saturation"] == "shen_hedrick_elkins"      # structured in JSON
    assert d["contact_forces_description"].startswith("creep saturation Shen-Hedrick-Elkins, mu 0.3")
    assert d["provenance"]["railhunt"] and d["provenance"]["command"]               # what produced it


def test_a_bifurcation_without_failures_exits_0(fake, capsys, tmp_path):
    fake(FakeModel())
    code, out, _ = run(capsys, *BIF, "--report", tmp_path)
    assert code == EXIT_OK and "FAILED" not in out


def test_a_bisection_that_did_not_converge_says_so_and_exits_1(fake, capsys, tmp_path):
    fake(FakeModel())
    code, out, _ = run(capsys, "nonlinear-speed", "suspended_wheelset_exact", "--y0", "1.0", "--t-end", "100",
                       "--window", "20", "--max-speeds", "4", "--store", tmp_path / "s.json")
    assert code == EXIT_FAILED
    last = out.splitlines()[-1]
    assert last.startswith("NOT CONVERGED: the budget of 4 runs (--max-speeds) ended with the bracket ")
    assert "no nonlinear critical speed" in last and "nonlinear critical speed 7" not in out
    code, out, _ = run(capsys, "nonlinear-speed", "suspended_wheelset_exact", "--y0", "1.0", "--t-end", "100",
                       "--window", "20", "--max-speeds", "4", "--store", tmp_path / "s.json", "--json")
    s = json.loads(out)
    assert code == EXIT_FAILED and s["status"] == "max_speeds" and s["converged"] is False
    assert set(s["provenance"]) >= {"railhunt", "git_commit", "date_utc", "command", "versions"}


BISECT = ["nonlinear-speed", "suspended_wheelset_exact", "--y0", "1.0", "--t-end", "100", "--window", "20"]


def run_json(capsys, *argv):
    code, out, _ = run(capsys, *argv, "--json")
    return code, json.loads(out)


def test_a_flange_climb_in_a_bisection_counts_as_not_decaying(fake, capsys, tmp_path):
    """The run at V_max = 110 m/s climbs the flange: a physical outcome above V_nl, so the search
    goes on and converges on the fold of the normal form's large cycle (mu = -1/4: V = 75 m/s)."""
    fake(FakeModel(fail_above=100.0, kind="flange_climb"))
    argv = [*BISECT, "--store", tmp_path / "s.json"]
    code, s = run_json(capsys, *argv)
    assert code == EXIT_OK and s["status"] == "converged" and s["failure_kind"] == ""
    # the fold at 75 m/s, to the bracket's 0.5 % plus the Euler integration's offset (seen 75.3)
    assert s["speed_m_s"] == pytest.approx(75.0, rel=0.01)
    kinds = {round(v["speed"], 3): v["failure_kind"] for v in s["verdicts"]}
    assert kinds[110.0] == "flange_climb" and kinds[50.0] == ""
    code, out, _ = run(capsys, *argv)
    assert code == EXIT_OK
    assert "flange climb at V = 110.0000 m/s from y0 = 1000 mm (t = 1.25 s" in out
    assert "(counted as not decaying)" in out and "FAILED" not in out
    assert "0 new simulations" in out  # the stored flange climb was reused


def test_a_numerical_failure_stops_the_bisection(fake, capsys, tmp_path):
    fake(FakeModel(fail_above=100.0, kind="numerical"))
    argv = [*BISECT, "--store", tmp_path / "s.json"]
    code, s = run_json(capsys, *argv)
    assert code == EXIT_FAILED and s["status"] == "failed" and s["failure_kind"] == "numerical"
    assert s["speed_m_s"] is None and s["verdicts"][-1]["failure_kind"] == "numerical"
    code, out, _ = run(capsys, *argv)
    assert "FAILED: numerical failure at V = 110.0000 m/s from y0 = 1000 mm (t = 1.25 s" in out
    assert out.splitlines()[-1] == "no nonlinear critical speed (a run failed; see above)"


def test_a_ramp_that_did_not_converge_says_so_and_exits_1(fake, capsys, tmp_path, monkeypatch):
    from railcore import nonlinear_speed

    fake(FakeModel())
    real = nonlinear_speed.nonlinear_critical_speed_ramp
    # one halving cannot bring the two collapse speeds within 0.2 % here: status max_halvings
    monkeypatch.setattr(nonlinear_speed, "nonlinear_critical_speed_ramp",
                        lambda *a, **k: real(*a, **{**k, "max_halvings": 1}))
    code, out, _ = run(capsys, "nonlinear-speed", "suspended_wheelset_exact", "--method", "ramp", "--y0", "1.0",
                       "--v-start", "90", "--v-end", "50", "--rate0", "2", "--t-settle", "20", "--window", "2",
                       "--store", tmp_path / "r.json")
    assert "status max_halvings" in out
    assert code == EXIT_FAILED
    assert out.splitlines()[-1].startswith("NOT CONVERGED: the last two ramps collapsed at ")
    assert not any(line.startswith("collapse speed ") for line in out.splitlines())  # no result line


# ------------------------------------------------------------------ Ctrl-C
def test_ctrl_c_in_a_command_is_one_line_and_130(fake, capsys, tmp_path):
    fake(FakeModel(interrupt_at=3))
    code, out, err = run(capsys, *BIF, "--report", tmp_path)
    assert code == EXIT_INTERRUPTED and "Traceback" not in err
    store = tmp_path / "suspended_wheelset_exact_bifurcation_store.json"
    assert err.splitlines()[-1] == (f"railhunt: bifurcation interrupted; 2 finished runs kept in {store} "
                                    "(re-run the same command to resume)")
    assert len(json.loads(store.read_text())["entries"]) == 2


def test_ctrl_c_in_a_linear_command_is_one_line(monkeypatch, capsys):
    import validation.cli as cli

    def interrupted(case, zeta_min=0.0):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "native_critical_speed", interrupted)
    code, out, err = run(capsys, "critical-speed", "suspended_wheelset_textbook")
    assert code == EXIT_INTERRUPTED and out == ""
    assert err == "railhunt: critical-speed interrupted; nothing kept\n"


def _interrupt_when(argv, ready, timeout=300.0):
    """Start ``python -m validation.cli argv``, send SIGINT once a stderr line satisfies ``ready``;
    returns (exit code, stderr lines, seconds from the signal to the exit)."""
    proc = subprocess.Popen([sys.executable, "-m", "validation.cli", *map(str, argv)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            # a test runner started in the background may ignore SIGINT: give the child
                            # the default, which Python turns into KeyboardInterrupt
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines = []
    start = time.monotonic()
    try:
        while True:
            line = proc.stderr.readline()
            assert line, f"the command ended before it was interrupted: {lines}"
            lines.append(line.rstrip("\n"))
            if ready(line):
                break
            assert time.monotonic() - start < timeout, lines
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
        return proc.returncode, lines + err.splitlines(), time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()


def test_sigint_on_the_reference_denoc_path(tmp_path):
    store = tmp_path / "s.json"
    # cone runs take the pure-Python reference path: 20 ms of simulated time is a few seconds
    code, lines, lag = _interrupt_when(["nonlinear-speed", "suspended_wheelset_exact", "--t-end", "0.02",
                                        "--window", "0.005", "--store", store],
                                       lambda line: line.startswith("bisection [1/"))
    assert code == EXIT_INTERRUPTED
    assert not any("Traceback" in line for line in lines)
    assert lines[-1] == (f"railhunt: nonlinear-speed interrupted; 1 finished run kept in {store} "
                         "(re-run the same command to resume)")
    assert lag < 10.0
    assert len(json.loads(store.read_text())["entries"]) == 1


def test_sigint_inside_the_exudyn_solver(tmp_path):
    store = tmp_path / "e.json"
    # the progress line shows once the run has lasted 3 s: the solver is running then
    code, lines, lag = _interrupt_when(["nonlinear-speed", "suspended_wheelset_exact", "--model", "exudyn",
                                        "--t-end", "5", "--window", "1", "--store", store],
                                       lambda line: line.startswith("  run at V = "))
    assert code == EXIT_INTERRUPTED, lines
    assert not any("Traceback" in line or "FAILED" in line for line in lines)
    assert lines[-1] == (f"railhunt: nonlinear-speed interrupted; 0 finished runs kept in {store} "
                         "(re-run the same command to resume)")
    assert lag < 10.0


# ------------------------------------------------------------------ unusable output paths
@pytest.fixture
def a_file(tmp_path):
    f = tmp_path / "a_file"
    f.write_text("not a folder")
    return f


@pytest.mark.parametrize("argv, option, fragment", [
    (["critical-speed", "suspended_wheelset_textbook", "--plot", "{file}"], "--plot {file}", "exists and is not a folder"),
    (["critical-speed", "suspended_wheelset_textbook", "--plot", "{file}/sub"], "--plot {file}/sub",
     "a part of the path is a file"),
    (["critical-speed", "suspended_wheelset_textbook", "--plot", "/proc/railhunt"], "--plot /proc/railhunt",
     "cannot create or write to this folder"),
    (["contact", "suspended_wheelset_exact", "--plot", "{file}"], "--plot {file}", "exists and is not a folder"),
    (["validate", "--report", "{file}"], "--report {file}", "exists and is not a folder"),
    (["bifurcation", "suspended_wheelset_exact", "--report", "/proc/railhunt"], "--report /proc/railhunt",
     "cannot create or write"),
    (["bifurcation", "suspended_wheelset_exact", "--report", "{dir}", "--store", "{file}/s.json"],
     "--store {file}/s.json", "is a file, not a folder"),
    (["nonlinear-speed", "suspended_wheelset_exact", "--store", "{dir}"], "--store {dir}",
     "exists and is not a regular file"),
    (["nonlinear-speed", "suspended_wheelset_exact", "--store", "/proc/railhunt/s.json"],
     "--store /proc/railhunt/s.json", "cannot create or write to its folder /proc/railhunt"),
])
def test_an_unusable_output_path_is_one_line_exit_2(capsys, tmp_path, a_file, argv, option, fragment):
    fill = {"file": a_file, "dir": tmp_path}
    code, out, err = run(capsys, *[a.format(**fill) for a in argv])
    assert code == EXIT_BAD_INPUT and out == ""
    assert err.startswith(f"railhunt: error: {option.format(**fill)}: ") and fragment in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_a_foreign_store_file_names_the_option(capsys, tmp_path):
    (tmp_path / "s.json").write_text("{not json")
    code, _, err = run(capsys, "nonlinear-speed", "suspended_wheelset_exact", "--store", tmp_path / "s.json")
    assert code == EXIT_BAD_INPUT and err.startswith("railhunt: error: --store: ") and err.count("\n") == 1


# ------------------------------------------------------------------ repeated list options accumulate
@pytest.mark.parametrize("argv, dest, expected", [
    (["conicity", "t.csv", "--amplitude", "0.001", "--amplitude", "0.002", "0.003"], "amplitude",
     [0.001, 0.002, 0.003]),
    (["conicity", "t.csv"], "amplitude", None),
    (["bifurcation", "c", "--report", "r", "--speeds", "30", "--speeds", "40", "50"], "speeds", [30.0, 40.0, 50.0]),
    (["bifurcation", "c", "--report", "r", "--y0", "1e-3", "--y0", "5e-3"], "y0", [1e-3, 5e-3]),
])
def test_a_repeated_list_option_accumulates(argv, dest, expected):
    assert getattr(build_parser().parse_args(argv), dest) == expected


def test_validate_cases_accumulate_around_an_option(capsys):
    from validation.cli import parse_args

    parser = build_parser()
    args = parse_args(parser, ["validate", "a", "--report", "r", "b", "c.toml"])
    assert args.cases == ["a", "b", "c.toml"] and args.report == "r"
    with pytest.raises(SystemExit) as e:  # anything else left over is still an error
        parse_args(parser, ["validate", "a", "--report", "r", "--fast"])
    assert e.value.code == 2 and "unrecognized arguments: --fast" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parse_args(parser, ["cases", "extra"])


def test_accumulation_replaces_a_default_and_never_extends_it():
    import argparse

    from validation.cli_common import ExtendAction

    p = argparse.ArgumentParser()
    default = [1.0, 2.0]
    p.add_argument("--x", type=float, nargs="+", action=ExtendAction, default=default)
    assert p.parse_args([]).x is default
    assert p.parse_args(["--x", "5"]).x == [5.0]
    assert p.parse_args(["--x", "5", "--x", "6"]).x == [5.0, 6.0]
    assert default == [1.0, 2.0]                              # never mutated


# ------------------------------------------------------------------ amplitudes in the wrong unit
def _delta_r_table(path, y_max_mm=8.0):
    lines = ["y_mm,delta_r_mm"] + [f"{y:g},{0.2 * y:g}" for y in np.arange(-y_max_mm, y_max_mm + 1e-9, 0.5)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_an_amplitude_beyond_the_table_is_a_usage_error_naming_the_unit(capsys, tmp_path):
    table = _delta_r_table(tmp_path / "dr.csv")
    code, out, err = run(capsys, "conicity", table, "--amplitude", "3")
    assert code == EXIT_BAD_INPUT and out == ""
    assert err == ("railhunt: error: --amplitude 3 m is beyond the table's half-range 0.008 m (y from -8 to 8 mm; "
                   "amplitudes are in metres)\n")


def test_default_amplitudes_beyond_a_narrow_table_are_marked_not_refused(capsys, tmp_path):
    table = _delta_r_table(tmp_path / "dr.csv", y_max_mm=4.5)
    code, out, _ = run(capsys, "conicity", table, "--json")
    res = json.loads(out)["results"]
    assert code == EXIT_OK
    assert [r["status"] for r in res] == ["ok"] * 4 + ["beyond_table"] * 2


# ------------------------------------------------------------------ what railhunt is, its version
def test_help_says_what_railhunt_is_and_version_prints_it(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    out = capsys.readouterr().out
    assert e.value.code == 0
    assert "hunting (lateral) stability of rail vehicles" in out and "DeNOC" in out and "Exudyn" in out
    assert "The railhunt command line." not in out
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    from importlib import metadata

    assert e.value.code == 0 and capsys.readouterr().out == f"railhunt {metadata.version('railhunt')}\n"


@pytest.mark.parametrize("command", ["nonlinear-speed", "bifurcation"])
def test_nonlinear_help_says_what_a_run_costs(capsys, command):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "~5 min for a cone case" in out and "311 s at 1.1 V_lin" in out and "117 s at the 0.25 ms step" in out


def test_validate_help_says_what_full_adds(capsys):
    with pytest.raises(SystemExit):
        main(["validate", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "more contact stiffnesses" not in out
    assert "time responses and nonlinear checks" in out and "native against Exudyn" in out and "15-25 min" in out
    assert "the bogies and the cars" in out
