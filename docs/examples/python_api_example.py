"""The worked example of docs/python_api.md: the railhunt Python API in one script.

    python docs/examples/python_api_example.py [REPORT_DIR]

Loads the textbook wheelset, reads and changes its conicity by its case-file path, computes
linear critical speeds on the native and the Exudyn model, a short nonlinear critical-speed
bisection on the S1002/UIC60 wheelset, and writes a validation report of the changed case
into REPORT_DIR (default: a temporary folder). About 20 s (the first run after installing
also compiles the native engine's kernels, ~30 s more). tests/test_python_api.py runs it.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import railhunt as rh


def main(report_dir: str | Path) -> dict:
    """Run the example, print what it finds, and return the figures (m/s unless noted)."""
    # 1. A case: a built-in name or the path of a TOML case file. Parameters by their
    #    case-file path (TOML table and key), in SI units.
    case = rh.load_case("suspended_wheelset_textbook")
    gamma, k_x_p = rh.get_parameter(case, "wheelset.gamma"), rh.get_parameter(case, "primary.k_x_p")
    print(f"{case.name}: gamma = {gamma}, k_x_p = {k_x_p:g} N/m")

    # 2. A changed case, validated exactly as a case file (a bad value raises rh.CaseError).
    steeper = rh.with_parameters(case, {"wheelset.gamma": 0.10})

    # 3. Linear critical speeds (CriticalSpeedResult; .critical_speed is None when stable).
    v_textbook = rh.critical_speed(case).critical_speed.speed
    hunting = rh.critical_speed(steeper).critical_speed
    print(f"native, textbook kinematics: V_cr = {v_textbook:.3f} m/s at gamma 0.05, "
          f"{hunting.speed:.3f} m/s at gamma 0.10 (f = {hunting.frequency_hz:.3f} Hz, "
          f"wavelength {hunting.wavelength_m:.2f} m)")
    exact = rh.load_case("suspended_wheelset_exact")
    v_native = rh.critical_speed(exact, model="native").critical_speed.speed
    v_exudyn = rh.critical_speed(exact, model="exudyn").critical_speed.speed
    print(f"{exact.name}: native {v_native:.4f} m/s, Exudyn {v_exudyn:.4f} m/s "
          f"({100 * (v_exudyn / v_native - 1):+.4f} %)")

    # 4. Nonlinear critical speed by bisection on runs of 10 s from y0 = 5 mm (native model,
    #    compiled engine, ~1 s per run). The defaults bracket 0.3 .. 0.9 V_lin with 12 runs;
    #    here a narrow bracket and 4 runs keep the example short.
    s1002 = rh.load_case("s1002_uic60_wheelset")
    nl = rh.nonlinear_critical_speed(s1002, method="bisection", V_min=28.0, V_max=34.0, max_speeds=4)
    print(f"{s1002.name}: nonlinear critical speed {nl.speed:.2f} m/s, bracket "
          f"{nl.bracket[0]:.2f} .. {nl.bracket[1]:.2f} m/s ({nl.status}, {len(nl.verdicts)} runs)")

    # 5. The validation report of the changed case (REPORT.md, metrics.json, plots).
    report = rh.validation_report([steeper], report_dir, progress=lambda line: None)
    print(f"report {report.report}: {'all checks pass' if report.passed else 'SOME CHECKS FAIL'}")
    return {"textbook": v_textbook, "textbook_gamma_0.1": hunting.speed, "exact_native": v_native,
            "exact_exudyn": v_exudyn, "s1002_nonlinear": nl.speed, "s1002_bracket": nl.bracket,
            "report_passed": report.passed, "report": str(report.report)}


if __name__ == "__main__":
    if len(sys.argv) > 1:
        main(sys.argv[1])
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(tmp)
