"""The railhunt command line: outputs, JSON contract and bad-input behaviour."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from validation.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cases_lists_builtins(capsys):
    code, out, _ = run(capsys, "cases")
    assert code == 0
    assert "suspended_wheelset_textbook" in out and "suspended_wheelset_exact" in out


def test_critical_speed_json_contract(capsys):
    code, out, err = run(capsys, "critical-speed", "suspended_wheelset_textbook", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["status"] == "crossings"
    assert data["model"] == "native" and data["kinematics"] == "textbook"
    n = len(data["critical_speeds_m_s"])
    assert n >= 1 and len(data["frequencies_hz"]) == n and len(data["wavelengths_m"]) == n
    V, f, L = data["critical_speeds_m_s"][0], data["frequencies_hz"][0], data["wavelengths_m"][0]
    assert L == pytest.approx(V / f, rel=1e-12)
    assert 5.0 < V < 150.0


def test_critical_speed_table_and_plots(capsys, tmp_path):
    code, out, _ = run(capsys, "critical-speed", "suspended_wheelset_exact", "--plot", str(tmp_path))
    assert code == 0
    assert "destabilizing" in out and "km/h" in out
    for suffix in ("real_parts.png", "root_locus.png"):
        png = tmp_path / f"suspended_wheelset_exact_{suffix}"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_all_modes_plot_reaches_the_creep_modes(capsys, tmp_path, monkeypatch):
    """--all-modes: the Re(lambda) frame holds every mode (default: zoomed on the least damped)."""
    import validation.plots as plots

    seen = {}

    def keep(result, path, title="", **kw):
        fig = original(result, path, title, **kw)
        seen[kw.get("all_modes", False)] = (fig.axes[0].get_ylim(), result)
        return fig

    original = plots.plot_real_parts
    monkeypatch.setattr(plots, "plot_real_parts", keep)
    for extra in ([], ["--all-modes"]):
        code, _, _ = run(capsys, "critical-speed", "suspended_wheelset_textbook", "--plot", str(tmp_path), *extra)
        assert code == 0
    (lo_zoom, _), _ = seen[False]
    (lo_all, _), result = seen[True]
    deepest = float(np.nanmin(result.scan_eigenvalues.real))
    assert lo_all <= deepest < lo_zoom


def test_zeta_min_lowers_the_critical_speed(capsys):
    _, out0, _ = run(capsys, "critical-speed", "suspended_wheelset_textbook", "--json")
    _, out1, _ = run(capsys, "critical-speed", "suspended_wheelset_textbook", "--json", "--zeta-min", "0.05")
    assert json.loads(out1)["critical_speeds_m_s"][0] < json.loads(out0)["critical_speeds_m_s"][0]


@pytest.mark.parametrize("argv,fragment", [
    (["critical-speed", "no_such_case"], "no such file and no built-in case"),
    (["critical-speed", "suspended_wheelset_textbook", "--zeta-min", "1.5"], "--zeta-min: got 1.5"),
])
def test_bad_input_is_one_line_exit_2(capsys, argv, fragment):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err


def test_bad_case_file_through_the_console_script(tmp_path):
    from importlib import resources

    text = (resources.files("railcore.cases") / "suspended_wheelset_textbook.toml").read_text()
    assert "m_w = 1022.0" in text
    bad = tmp_path / "typo.toml"
    bad.write_text(text.replace("m_w = 1022.0", "m_w = -5"))
    proc = subprocess.run([sys.executable, "-m", "validation.cli", "critical-speed", str(bad)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith("wheelset.m_w: got -5, expected a finite number with 0 < value (kg)")
    assert "Traceback" not in proc.stderr


def _write_delta_r(path, gamma=0.1, y_max_mm=8.0):
    import numpy as np

    lines = ["y_mm,delta_r_mm"] + [f"{y:g},{2 * gamma * y:g}" for y in np.arange(-y_max_mm, y_max_mm + 1e-9, 0.5)]
    path.write_text("\n".join(lines) + "\n")


def test_conicity_of_a_linear_delta_r_table(capsys, tmp_path):
    # Delta r = 2 gamma y: the equivalent conicity is gamma at every amplitude inside the table
    table = tmp_path / "dr.csv"
    _write_delta_r(table)
    code, out, _ = run(capsys, "conicity", str(table), "--json", "--amplitude", "0.002", "0.006")
    assert code == 0
    res = json.loads(out)["results"]
    assert [r["status"] for r in res] == ["ok", "ok"]
    assert res[0]["equivalent_conicity"] == pytest.approx(0.1, rel=1e-9)
    # a typed amplitude beyond the table is never extrapolated: a usage error naming the unit
    code, out, err = run(capsys, "conicity", str(table), "--amplitude", "0.002", "0.012")
    assert code == 2 and out == "" and "--amplitude 0.012 m is beyond the table's half-range 0.008 m" in err
    code, out, _ = run(capsys, "conicity", str(table))
    assert code == 0 and "gamma_e" in out


def test_conicity_bad_table_names_the_line(capsys, tmp_path):
    table = tmp_path / "bad.csv"
    table.write_text("y_mm,delta_r_mm\n-1,-0.2\n0,zero\n")
    code, out, err = run(capsys, "conicity", str(table))
    assert code == 2 and out == "" and "bad.csv: line 3: not a number" in err
