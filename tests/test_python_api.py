"""The Python API (railhunt / validation.api), parameters by case-file path, provenance.

The worked example of docs/python_api.md runs as a script (~20-40 s); the rest is quick.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

import railhunt as rh
from railcore.case_document import CaseDocument
from railcore.case_file import get_parameter, parameter_paths, with_parameters
from railcore.errors import CaseError, ModelError
from validation.provenance import git_commit, provenance
from validation.routh_hurwitz import textbook_critical_speed

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "docs" / "examples" / "python_api_example.py"


@pytest.fixture(scope="module")
def textbook():
    return rh.load_case("suspended_wheelset_textbook")


def _routh_hurwitz(case):
    w, p, c = case.wheelset, case.primary, case.creep.coefficients
    return textbook_critical_speed(m=w.m_w, I_z=w.I_z_w, f11=c.f11, f33=c.f33, a=w.a, r0=w.r_0, gamma=w.gamma,
                                   W=w.W, k_y=2 * p.k_y_p, k_psi=2 * p.k_x_p * p.d_p ** 2)


# ------------------------------------------------------------------------------------ the example
def test_worked_example_runs(tmp_path):
    run = subprocess.run([sys.executable, str(EXAMPLE), str(tmp_path)], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    out = run.stdout
    assert "V_cr = 89.862 m/s at gamma 0.05" in out
    assert "suspended_wheelset_exact: native 93.5015 m/s, Exudyn 93.503" in out
    assert "s1002_uic60_wheelset: nonlinear critical speed" in out and "all checks pass" in out
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    prov = metrics["provenance"]
    assert metrics["pass"] and prov["railhunt"] == rh.__version__
    assert prov["command"][0].endswith("python_api_example.py")
    assert set(prov["versions"]) >= {"python", "numpy", "numba", "exudyn"}
    report = (tmp_path / "REPORT.md").read_text()
    assert report.splitlines()[2].startswith(f"railhunt {rh.__version__}, commit ")
    # the report holds the changed case
    assert metrics["cases"][0]["origin"].endswith("with_parameters(wheelset.gamma)")


def test_example_numbers_in_the_docs_are_the_example_output():
    doc = (ROOT / "docs" / "python_api.md").read_text()
    assert "docs/examples/python_api_example.py" in doc
    assert "89.862 m/s at gamma 0.05, 62.419 m/s at gamma 0.10" in doc


# ------------------------------------------------------------------------- parameters by path
def test_get_reads_parameters_by_case_file_path(textbook):
    assert get_parameter(textbook, "wheelset.gamma") == 0.05
    assert get_parameter(textbook, "primary.k_x_p") == 0.5e6
    assert get_parameter(textbook, "speed.n_scan") == 40  # the default, not given in the file
    exact = rh.load_case("suspended_wheelset_exact")
    assert get_parameter(exact, "creep.f11") is None  # derived from [material]: read case.creep
    assert get_parameter(exact, "material.E") == 210e9
    with pytest.raises(CaseError, match=r"wheelset\.gama: unknown key; .* did you mean wheelset\.gamma\?"):
        get_parameter(textbook, "wheelset.gama")


def test_higher_conicity_lowers_the_textbook_critical_speed_as_routh_hurwitz(textbook):
    speeds = []
    for gamma in (0.05, 0.1, 0.2):
        case = with_parameters(textbook, {"wheelset.gamma": gamma})
        assert case.wheelset.gamma == gamma and get_parameter(case, "wheelset.gamma") == gamma
        found = rh.critical_speed(case).critical_speed.speed
        assert found == pytest.approx(_routh_hurwitz(case).speed, rel=1e-6)
        speeds.append(found)
    assert speeds[0] > speeds[1] > speeds[2]
    assert textbook.wheelset.gamma == 0.05  # the original is unchanged


def test_stiffer_yaw_suspension_raises_the_critical_speed(textbook):
    stiff = with_parameters(textbook, {"primary.k_x_p": 1e6})
    assert stiff.primary.k_x_p == 1e6 and stiff.wheelset == textbook.wheelset
    v0 = rh.critical_speed(textbook).critical_speed.speed
    v1 = rh.critical_speed(stiff).critical_speed.speed
    assert v1 > v0 and v1 == pytest.approx(_routh_hurwitz(stiff).speed, rel=1e-6)


def test_derived_values_follow_the_change():
    exact = rh.load_case("suspended_wheelset_exact")
    steeper = with_parameters(exact, {"wheelset.gamma": 0.1})
    # the creep coefficients of a [material] case follow the contact geometry
    assert steeper.creep.coefficients.f11 != exact.creep.coefficients.f11
    # None removes a key: W falls back to m_w g
    light = with_parameters(exact, {"wheelset.W": None})
    assert light.wheelset.W == pytest.approx(exact.wheelset.m_w * 9.81) and get_parameter(light, "wheelset.W") is None


def test_bad_value_gives_the_case_file_message(textbook):
    with pytest.raises(CaseError) as err:
        with_parameters(textbook, {"wheelset.gamma": -1})
    assert str(err.value) == ("<built-in suspended_wheelset_textbook>: wheelset.gamma: got -1, expected a finite "
                              "number with 0 < value < 0.5 (-)")
    assert err.value.key == "wheelset.gamma"
    with pytest.raises(CaseError, match=r"primary\.k_x_p: got 'stiff', expected a finite number with 0 <= value"):
        with_parameters(textbook, {"primary.k_x_p": "stiff"})
    # checks across keys apply too
    with pytest.raises(CaseError, match=r"speed\.V_max: got V_max = 4\.0 <= V_min = 5\.0"):
        with_parameters(textbook, {"speed.V_max": 4.0})


def test_unknown_path_lists_the_nearby_valid_keys(textbook):
    cases = {
        "wheelset.gama": r"wheelset\.gama: unknown key; allowed keys in \[wheelset\]: m_w, .*gamma; "
                         r"did you mean wheelset\.gamma\?",
        "wheelset.k_x_p": r"did you mean primary\.k_x_p",
        "wheelsets.gamma": r"unknown table \[wheelsets\]; allowed tables: case, wheelset, .*did you mean wheelset\.gamma",
        "gamma": r"gamma: expected a parameter path TABLE\.KEY .*did you mean wheelset\.gamma",
        "primary": r"\[primary\] is a table, not a key; keys in it: k_x_p",
    }
    for path, message in cases.items():
        with pytest.raises(CaseError, match=message):
            with_parameters(textbook, {path: 1.0})
    assert "wheelset.gamma" in parameter_paths() and "primary.k_x_p" in parameter_paths()


def test_dataclasses_replace_is_caught_not_lost(textbook):
    # gamma is not a field of Wheelset (it is profile.gamma), so replace cannot set it ...
    with pytest.raises(TypeError):
        dataclasses.replace(textbook.wheelset, gamma=0.25)
    # ... and a case changed by replace no longer matches its tables: with_parameters says so
    changed = dataclasses.replace(textbook, primary=dataclasses.replace(textbook.primary, k_x_p=1e6))
    with pytest.raises(CaseError, match="changed with dataclasses.replace"):
        with_parameters(changed, {"wheelset.gamma": 0.1})
    # with_kinematics keeps the tables in step
    assert with_parameters(textbook.with_kinematics("exact"), {}).kinematics == "exact"


def test_case_document_is_a_private_copy(textbook):
    doc = textbook.document
    assert isinstance(doc, CaseDocument) and doc.tables["wheelset"]["gamma"] == 0.05
    tables = doc.to_dict()
    tables["wheelset"]["gamma"] = 0.3
    assert get_parameter(textbook, "wheelset.gamma") == 0.05
    assert "document" not in repr(textbook)  # the resume-store fingerprints hash the repr


# ---------------------------------------------------------------------------------- the facade
def test_facade_exports_and_version():
    assert rh.__version__ == metadata.version("railhunt")
    import railcore
    import validation.api

    assert railcore.__version__ == rh.__version__
    for name in rh.__all__:
        assert getattr(rh, name) is getattr(validation.api, name)
    from validation.cli import native_critical_speed

    assert native_critical_speed is rh.native_critical_speed  # one implementation, the CLI uses it


def test_facade_rejects_what_the_models_cannot_do(textbook):
    with pytest.raises(ValueError, match="model: got 'simpack'"):
        rh.critical_speed(textbook, model="simpack")
    with pytest.raises(ModelError, match="spin inertia I_y_w > 0"):
        rh.critical_speed(textbook, model="exudyn")
    with pytest.raises(ModelError, match="Exudyn simulator runs at constant speed only"):
        rh.nonlinear_critical_speed(textbook, method="ramp", model="exudyn")
    with pytest.raises(ValueError, match="method: got 'newton'"):
        rh.nonlinear_critical_speed(textbook, method="newton")
    with pytest.raises(CaseError, match="no such file and no built-in case"):
        rh.critical_speed("no_such_case")


def test_zeta_min_moves_the_critical_speed_down(textbook):
    v0 = rh.critical_speed(textbook).critical_speed.speed
    v1 = rh.critical_speed(textbook, zeta_min=0.05).critical_speed.speed
    assert v1 < v0


# --------------------------------------------------------------------------------- provenance
def test_provenance_never_fails(tmp_path):
    assert git_commit(tmp_path) is None  # not a git checkout
    assert git_commit(tmp_path / "missing") is None
    p = provenance(["railhunt", "validate"])
    d = p.to_dict()
    assert d["command"] == ["railhunt", "validate"] and d["railhunt"] == rh.__version__
    assert d["date_utc"].endswith("+00:00") and "T" in d["date_utc"]
    commit = d["git_commit"]
    if (ROOT / ".git").exists():
        assert commit is not None and len(commit.split("-")[0]) == 40
    json.dumps(d)
