"""Study design proposals against a brute-force recomputation, and the nonlinear critical speed per
sample, on the conical bogie of vehicle_cases (about 0.15 s a linear critical speed, 0.3 s a 2 s run).
"""

import copy
import math
import textwrap

import numpy as np
import pytest

from railcore.case_file import with_parameters
from test_study import write_toml
from validation.study.engine import run_plain
from validation.study.evaluate import critical_speed_row
from validation.study.nonlinear import NonlinearSettings, nonlinear_row
from validation.study.proposals import CHECK_RTOL, design_proposals
from validation.study.report import write_report
from validation.study.spec import StudyError, base_case, read_study, with_nonlinear
from vehicle_cases import CONE_BOGIE

# (path, range): the favourable direction of secondary.b1.k_x_s is up (dV_cr/dp > 0 on this bogie), which
# its range [-30 %, 0 %] does not allow: it must be skipped with that reason
PARAMETERS = (("primary.w1.k_y_p", '["-30%", "+10%"]'), ("bogie.b1.m_b", '["-5%", "+5%"]'),
              ("wheelset.w1.gamma", '["-30%", "+10%"]'), ("secondary.b1.k_x_s", '["-30%", "0%"]'))


def cone_study(folder, name="cone", extra="", parameters=PARAMETERS, design='design = "oat"\nlevels = 2'):
    write_toml(folder / "cone_bogie.toml", copy.deepcopy(CONE_BOGIE))
    body = "\n".join(f'"{p}" = {{ range = {r} }}' for p, r in parameters)
    path = folder / f"{name}.toml"
    path.write_text(textwrap.dedent(f'''
        [study]
        name = "{name}"
        case = "cone_bogie.toml"
        {design}
        {extra}
        [parameters]
        ''') + body + "\n")
    return read_study(path)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return cone_study(tmp_path_factory.mktemp("proposals"))


def v_cr(case):
    row = critical_speed_row(case)
    assert row["status"] == "crossings"
    return row["V_cr_m_s"]


def test_proposals_against_brute_force_recomputation(study):
    dp = design_proposals(study, n_apply=2)
    case = base_case(study)
    v0 = v_cr(case)
    assert dp.base_V_cr_m_s == pytest.approx(v0, abs=1e-9)
    assert [p for p, _ in dp.skipped] == ["secondary.b1.k_x_s"] and "does not allow" in dp.skipped[0][1]
    assert {q.path for q in dp.proposals} == {p for p, _ in PARAMETERS[:3]}
    params = {p.path: p for p in study.parameters}
    for q in dp.proposals:
        # dV_cr/dp by central differences of complete recomputations, step 1e-3 p: truncation ~1e-6
        # relative; the search's xtol 1e-6 m/s over 2 h dV/dp >= 0.02 m/s here is below 1e-4 relative
        h = 1e-3 * q.base
        fd = (v_cr(with_parameters(case, {q.path: q.base + h}))
              - v_cr(with_parameters(case, {q.path: q.base - h}))) / (2 * h)
        assert q.dV_dp == pytest.approx(fd, rel=1e-3), q.path
        assert q.elasticity == pytest.approx(q.base / v0 * fd, rel=1e-3)
        assert q.direction == int(np.sign(fd))
        p = params[q.path]
        assert q.target == (p.upper if q.direction > 0 else p.lower)
        # the stated check: the recomputed change after the step equals V_cr(p + h) - V_cr(p)
        assert q.check_recomputed_m_s == pytest.approx(v_cr(with_parameters(case, {q.path: q.base + q.check_step}))
                                                       - v0, abs=1e-9)
        assert q.check_opposite_m_s == pytest.approx(v_cr(with_parameters(case, {q.path: q.base - q.check_step}))
                                                     - v0, abs=1e-9)
        assert q.confirmed and q.check_rel_error <= CHECK_RTOL and q.check_opposite_m_s * q.check_recomputed_m_s < 0
        assert q.recomputed_gain_m_s > 0.0
    assert [abs(q.elasticity) for q in dp.proposals] == sorted((abs(q.elasticity) for q in dp.proposals), reverse=True)
    top = dp.proposals[:2]
    assert dp.applied == {q.path: q.target for q in top}
    after = critical_speed_row(with_parameters(case, dp.applied))
    assert dp.combined["V_cr_m_s"] == pytest.approx(after["V_cr_m_s"], abs=1e-9)
    assert dp.combined["mode_class"] == after["mode_class"] == "bogie hunting"
    assert dp.combined["gain_m_s"] > max(q.recomputed_gain_m_s for q in top)


def test_nonlinear_per_sample_and_its_report(tmp_path):
    extra = '''compute = "nonlinear"
        [nonlinear]
        t_end = 2.0
        window = 0.5
        tol_rel = 0.2
        max_speeds = 2
        rtol = 1e-5
        bracket = [0.6, 1.05]'''
    # two samples, two runs each (the bracket's ends: decaying at 0.6 V_cr, persisting at 1.05 V_cr)
    study = cone_study(tmp_path, "nl", extra, parameters=PARAMETERS[:1], design='design = "lhs"\nsamples = 2')
    frame = run_plain(study)
    assert len(frame) == 2
    for r in frame.to_dict("records"):
        lo, hi = r["nl_bracket_m_s"]
        assert r["nl_status"] == "max_speeds" and r["nl_runs"] == 2 and r["nl_error"] is None
        assert 0.6 * r["V_cr_m_s"] <= lo < r["V_nl_m_s"] < hi <= 1.05 * r["V_cr_m_s"]
        assert r["V_nl_m_s"] == pytest.approx(0.5 * (lo + hi), rel=1e-12)
    # the same search outside the study, on sample 1's case with its bracket: the same V_nl
    from validation.api import nonlinear_critical_speed

    r1 = frame.set_index("sample").loc[1]
    case1 = with_parameters(base_case(study), {"primary.w1.k_y_p": r1["primary.w1.k_y_p"]})
    direct = nonlinear_critical_speed(case1, V_min=0.6 * r1["V_cr_m_s"], V_max=1.05 * r1["V_cr_m_s"], t_end=2.0,
                                      window=0.5, tol_rel=0.2, max_speeds=2, rtol=1e-5)
    assert direct.speed == pytest.approx(r1["V_nl_m_s"], rel=1e-12)
    # no linear V_cr: skipped, said so; a search that raises: "error" with its reason
    skipped = nonlinear_row(case1, {"status": "stable", "V_cr_m_s": math.nan}, NonlinearSettings())
    assert skipped["nl_status"] == "skipped" and "no linear critical speed" in skipped["nl_error"]
    bad = nonlinear_row(case1, {"status": "crossings", "V_cr_m_s": r1["V_cr_m_s"]},
                        NonlinearSettings(t_end=1.0, window=2.0))
    assert bad["nl_status"] == "error" and bad["nl_error"]
    s = write_report(study, frame, tmp_path / "report", proposals=False)
    assert s["nonlinear"]["statuses"] == {"max_speeds": 2}
    assert s["nonlinear"]["V_nl_m_s"]["min"] == pytest.approx(frame["V_nl_m_s"].min())
    assert "nl_vnl_vs_parameters.png" in s["figures"] and (tmp_path / "report" / "study.html").is_file()
    assert "## Nonlinear critical speed" in (tmp_path / "report" / "SUMMARY.md").read_text()


def test_nonlinear_settings_are_checked_and_change_the_digest(tmp_path):
    study = cone_study(tmp_path, "lin", parameters=PARAMETERS[:1])
    nl = with_nonlinear(study)
    assert nl.compute == "nonlinear" and nl.digest != study.digest and with_nonlinear(nl) is nl
    for extra, key, words in (('[nonlinear]\nt_end = -1.0', "nonlinear.t_end", "0 < value <= 600"),
                              ('[nonlinear]\nwindw = 1.0', "nonlinear.windw", "unknown key"),
                              ('[nonlinear]\nbracket = [0.9, 0.5]', "nonlinear.bracket", "lo < hi"),
                              ('[nonlinear]\nmax_speeds = 1.5', "nonlinear.max_speeds", "an integer"),
                              ('[nonlinear]\nt_end = 2.0\nwindow = 1.5', "nonlinear.window", "t_end / 2"),
                              ('compute = "nonlinear"\nmodel = "exudyn"', "study.model", "native model")):
        with pytest.raises(StudyError) as err:
            cone_study(tmp_path, "bad", extra, parameters=PARAMETERS[:1])
        assert err.value.key == key and words in str(err.value), str(err.value)
