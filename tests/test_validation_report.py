"""Regression: the validation of the built-in cases passes every stated tolerance.

This runs the README's main job (``railhunt validate``) on all built-in cases, the bogies and
cars included (~1.5 min), and checks the report it writes.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from validation.report import validate

DOCS = Path(__file__).resolve().parents[1] / "docs" / "validation.md"

#: Each report check (by the start of its name) and the row of the tolerance table of
#: docs/validation.md that states its tolerance (by the start of the row's first column), with
#: the position of its figure among the figures of that row's tolerance column.
DOC_ROWS = {
    "textbook speed vs Routh-Hurwitz": ("native textbook critical speed and frequency vs Routh-Hurwitz", 0),
    "textbook frequency vs Routh-Hurwitz": ("native textbook critical speed and frequency vs Routh-Hurwitz", 0),
    "DeNOC chain vs Exudyn ObjectKinematicTree": ("DeNOC chain vs Exudyn `ObjectKinematicTree`", 0),
    "critical speed, native exact vs Exudyn": ("critical speed, native exact vs Exudyn", 0),
    "hunting frequency at V_cr, native vs Exudyn": ("hunting frequency at V_cr, native vs Exudyn", 0),
    "critical speed, native vs Exudyn": ("bogies and cars: critical speed, native forest vs Exudyn", 0),
    "critical mode: class and body-group energy shares": ("bogies and cars: critical mode's class", 0),
    "eigenvalues at 0.": ("eigenvalues at 0.5, 0.8, 0.95 V_cr", 0),
    "damping ratios at 0.": ("eigenvalues at 0.5, 0.8, 0.95 V_cr", 1),
    "time response at 0.9 V_cr": ("time response at 0.9 V_cr", 0),
    "hunting frequency at 1.1 V_cr from the time histories": ("hunting frequency above V_cr", 0),
    "critical speed, native (2-D tables) vs Exudyn (contact from the full 3-D pose)":
        ("profiles: critical speed, native (2-D tables) vs Exudyn", 0),
    "contact shift along the rail at 5 mrad yaw": ("profiles: contact shift along the rail", 0),
}


def documented_tolerances() -> dict[str, list[float]]:
    """First column of the "Checks and tolerances" table -> the numbers of its tolerance column
    (percentages as fractions)."""
    text = DOCS.read_text(encoding="utf-8").split("## Checks and tolerances", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]  # not at "\|"
        if len(cells) < 3 or cells[0] in ("check", "") or set(cells[0]) <= set("-"):
            continue
        rows[cells[0]] = [float(x) * (0.01 if pct else 1.0)
                          for x, pct in re.findall(r"(\d+(?:\.\d+)?(?:e-?\d+)?)\s*(%)?", cells[1])]
    return rows


def test_builtin_cases_validate(tmp_path):
    messages = []
    code = validate(None, tmp_path, progress=messages.append)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    failed = [(m["case"], c["name"], c["error"]) for m in metrics["cases"] for c in m["checks"] if not c["pass"]]
    assert code == 0 and metrics["pass"] and not failed, failed
    assert any("Exudyn critical speed" in msg for msg in messages)  # progress is reported
    exact = {m["case"]: m for m in metrics["cases"]}["suspended_wheelset_exact"]
    # every check applies the tolerance docs/validation.md states for it, and its verdict is that
    # tolerance applied to its error; where the check reports both figures, the error is the
    # relative difference of the reported figures (to 1e-13: a few ulps of a relative difference
    # recomputed from the rounded doubles, far below the smallest tolerance, 1e-10)
    documented = documented_tolerances()
    for m in metrics["cases"]:
        for c in m["checks"]:
            where = f"{m['case']}: {c['name']}"
            keys = [k for k in DOC_ROWS if c["name"].startswith(k)]
            assert len(keys) == 1, f"{where}: no row of docs/validation.md's tolerance table is assigned to it"
            row, position = DOC_ROWS[keys[0]]
            rows = [r for r in documented if r.startswith(row)]
            assert len(rows) == 1 and len(documented[rows[0]]) > position, \
                f"{where}: docs/validation.md has no row {row!r} with a tolerance at position {position}"
            stated = documented[rows[0]][position]
            assert abs(c["tolerance"] - stated) <= 1e-12 * stated, \
                f"{where}: tolerance {c['tolerance']} is not the documented {stated}"
            assert c["pass"] == (c["error"] is not None and c["error"] <= c["tolerance"]), where
            # differences of damping ratios and energy shares (dimensionless) and of contact lengths
            # and angles are absolute, everything else relative; the report says which
            absolute = c["name"].startswith(("damping ratios", "contact table vs a fresh contact search",
                                             "critical mode: class and body-group energy shares"))
            assert c["error_kind"] == ("absolute" if absolute else "relative"), where
            if isinstance(c.get("native"), float) and isinstance(c.get("reference"), float):
                recomputed = abs(c["reference"] - c["native"]) / abs(c["native"])
                assert abs(recomputed - c["error"]) <= 1e-13, where
    report = (tmp_path / "REPORT.md").read_text()
    damping_rows = [r for r in report.splitlines() if "| damping ratios at" in r]
    assert damping_rows and all(" abs. | " in r and " rel. " not in r for r in damping_rows)
    assert all(" rel. | " in r for r in report.splitlines() if "| critical speed, native exact vs Exudyn" in r)
    conv = exact["exudyn"]["stiffness_convergence"]
    # the elastic critical speed approaches the constrained one monotonically as k_n grows
    gaps = [abs(v - conv["native_m_s"]) for v in conv["critical_speed_m_s"]]
    assert gaps == sorted(gaps, reverse=True) and abs(conv["extrapolated_vs_native"]) < 1e-4
    text = (tmp_path / "REPORT.md").read_text()
    n = sum(len(m["checks"]) for m in metrics["cases"])
    assert n >= 20 and f"{n} of {n} checks pass." in text
    by_case = {m["case"]: m for m in metrics["cases"]}
    for name in ("manchester_bogie", "manchester_car", "high_speed_car"):  # the vehicles' comparison ran
        assert by_case[name]["native"]["label"] == by_case[name]["exudyn"]["label"] == "bogie hunting"
        assert {c["name"].split(",")[0] for c in by_case[name]["checks"]} >= {"critical speed", "eigenvalues at 0.95 V_cr"}
    s1002 = {m["case"]: m for m in metrics["cases"]}["s1002_uic60_wheelset"]
    assert s1002["exudyn"]["applicable"]  # the Exudyn model on the same contact tables
    for png in ("suspended_wheelset_exact_eigen_native_vs_exudyn.png",
                "suspended_wheelset_exact_time_native_vs_exudyn.png",
                "suspended_wheelset_exact_contact_stiffness.png",
                "suspended_wheelset_textbook_textbook_real_parts.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"
