"""The nonlinear part of ``validate --full``: plumbing, checks, report section, resume.

The real Exudyn runs take minutes each; here the Exudyn simulator is replaced by the native one
(under another fingerprint), so every native-vs-"Exudyn" difference must vanish and every check
must pass; a deliberately different second model (the native model with 5 % more lateral
primary stiffness) must fail the cycle checks. Runs are shortened (3 s, 1 s windows).
"""

import json
from dataclasses import replace

import pytest

import exudyn_models.nonlinear_simulator as exudyn_nonlinear
import validation.nonlinear_comparison as nc
from native_model.wheelset.equations_of_motion import wheelset_model
from native_model.wheelset.nonlinear_simulator import native_simulator
from railcore.case_file import load_case
from railcore.nonlinear_speed import ResultStore
from validation.report import _nonlinear_markdown

V_LIN = 67.734819  # m/s, native linear critical speed of s1002_uic60_wheelset (validate)


@pytest.fixture
def short_runs(monkeypatch):
    monkeypatch.setattr(nc, "NL_T_END", 3.0)
    monkeypatch.setattr(nc, "NL_WINDOW", 1.0)
    monkeypatch.setattr(nc, "BIFURCATION_FRACTIONS", (0.3, 0.6, 0.9))
    # 3 s runs put the fold near 58 m/s: compare the Hertz-coefficient cycle where it has settled
    monkeypatch.setattr(nc, "HERTZ_CYCLE", ("0.9 V_lin, Hertz creep coefficients", 0.9, "lin"))


def _fake_exudyn(case_transform=lambda c: c):
    def make(case, forces, **_):
        sim = native_simulator(wheelset_model(case_transform(case), forces=forces))
        return replace(sim, fingerprint="fake-exudyn:" + sim.fingerprint)
    return make


def test_contact_tables_match_a_fresh_contact_search():
    """Both models' interpolated contact functions against ProfileContact.solve at the interval
    midpoints over the range validate --full checks for S1002/UIC60 (1.1 x 5 mm): within the
    check's tolerances (seen 1.2e-7 m, 3.8e-6 rad)."""
    errors = nc.contact_table_errors(load_case("s1002_uic60_wheelset"), y_max=5.5e-3)
    worst = nc.worst_table_error(errors)
    assert worst["points"] > 100
    assert worst["lengths"][0] <= nc.TABLE_LENGTH_ATOL, worst
    assert worst["angles"][0] <= nc.TABLE_ANGLE_ATOL, worst
    # and the check sees something: the errors are interpolation errors, not zero
    assert worst["lengths"][0] > 1e-12 and worst["angles"][0] > 1e-12


def test_a_coarse_contact_table_fails_the_table_check():
    """The same profiles tabulated every 1 mm instead of 0.1 mm: cubic interpolation over ten times
    the step (its error grows ~ h^4) must exceed the tolerances the 0.1 mm table meets."""
    case = load_case("s1002_uic60_wheelset")
    coarse = replace(case.wheelset.profile, n_table=21)
    case = replace(case, wheelset=replace(case.wheelset, profile=coarse))
    worst = nc.worst_table_error(nc.contact_table_errors(case, y_max=5.5e-3))
    assert worst["lengths"][0] > nc.TABLE_LENGTH_ATOL or worst["angles"][0] > nc.TABLE_ANGLE_ATOL, worst


def test_same_model_on_both_sides_passes_every_check(short_runs, monkeypatch, tmp_path):
    monkeypatch.setattr(exudyn_nonlinear, "exudyn_simulator", _fake_exudyn())
    case = load_case("s1002_uic60_wheelset")
    reports = []
    res = nc.compare_nonlinear(case, tmp_path, progress=lambda *_: None, V_lin=V_LIN, run_progress=reports.append)
    names = [c["name"] for c in res["checks"]]
    assert len(names) == 9 and all(c["pass"] for c in res["checks"]), res["checks"]
    # the runs report how far they have got (validate --full shows it on stderr)
    assert reports and all(0.0 <= r.t <= r.t_end == nc.NL_T_END for r in reports)
    assert {round(r.speed, 6) for r in reports} >= {round(0.3 * V_LIN, 6)}  # the bisection's first run
    assert names[0].startswith("contact table vs a fresh contact search, lengths")
    assert res["native_bisection"]["status"] == "converged"
    assert res["exudyn_bisection"]["status"] == "converged"
    assert res["hopf"] == "subcritical"  # cycles at 0.6 and 0.9 V_lin < V_lin
    for c in res["cycles"]:
        assert c["native"]["amplitude"] == c["exudyn"]["amplitude"]
    assert (tmp_path / res["plot"]).stat().st_size > 10_000
    assert all((tmp_path / p).exists() for p in res["contact_plots"])
    json.dumps(res)
    text = "\n".join(_nonlinear_markdown([{"case": case.name, "nonlinear": res}]))
    assert "subcritical" in text and "| native | converged |" in text and "| exudyn | converged |" in text
    # resume: a second call runs nothing new
    store = ResultStore(tmp_path / f"{case.name}_nonlinear_store.json")
    n = len(store)
    res2 = nc.compare_nonlinear(case, tmp_path, progress=lambda *_: None, V_lin=V_LIN)
    assert res2["native_bisection"]["n_simulations"] == res2["exudyn_bisection"]["n_simulations"] == 0
    assert len(ResultStore(tmp_path / f"{case.name}_nonlinear_store.json")) == n


def test_a_different_model_fails_the_cycle_checks(short_runs, monkeypatch, tmp_path):
    def stiffer(case):
        return replace(case, primary=replace(case.primary, k_y_p=1.05 * case.primary.k_y_p,
                                             k_x_p=1.3 * case.primary.k_x_p))

    monkeypatch.setattr(exudyn_nonlinear, "exudyn_simulator", _fake_exudyn(stiffer))
    res = nc.compare_nonlinear(load_case("s1002_uic60_wheelset"), tmp_path, progress=lambda *_: None, V_lin=V_LIN)
    failed = {c["name"] for c in res["checks"] if not c["pass"]}
    assert any("amplitude" in n or "frequency" in n or "critical speed" in n for n in failed), res["checks"]


def test_no_linear_critical_speed_is_a_failed_check(tmp_path):
    res = nc.compare_nonlinear(load_case("s1002_uic60_wheelset"), tmp_path, progress=lambda *_: None, V_lin=None)
    assert len(res["checks"]) == 1 and not res["checks"][0]["pass"]
