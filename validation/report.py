"""``railhunt validate``: cross-checks of the linear hunting analysis, written as a report.

For each case the report holds, with pass/fail where a tolerance applies:

- the native critical speed in exact and in textbook kinematics and their
  difference (a formulation comparison, reported, not judged);
- for cases that satisfy the textbook assumptions (I_y = 0, f12 = f22 = 0), the
  native textbook critical speed and hunting frequency against the Routh-Hurwitz
  closed form (tolerance 1e-6 relative: the search refines to 1e-6 m/s);
- the eigenvalues of the native exact model at 0.5, 0.8 and 0.95 of its
  critical speed;
- plots: real parts against speed for both kinematics, and root loci.

and, where the Exudyn rigid-body model can represent the case (axisymmetric,
spinning wheelset), the native-vs-Exudyn checks of
:mod:`validation.exudyn_comparison`.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from railcore.case_file import builtin_case_names, load_case, require_model_implementation
from railcore.critical_speed import find_critical_speeds
from railcore.parameters import KMH_PER_M_S, ConicalProfile
from validation.compare import check
from validation.formulation_comparison import compare_kinematics

#: Tolerance on native textbook vs Routh-Hurwitz (relative), see module docstring.
RH_RTOL = 1e-6



def _search(case, kinematics):
    from native_model.wheelset.linearization import speed_family

    family = speed_family(case.with_kinematics(kinematics))
    return family, find_critical_speeds(family, case.speed.V_min, case.speed.V_max, n_scan=case.speed.n_scan)


def _textbook_eligible(case) -> bool:
    c = case.creep.coefficients
    return case.wheelset.I_y_w == 0.0 and c.f12 == 0.0 and c.f22 == 0.0


def _crossing_dict(result):
    c = result.critical_speed
    if c is None:
        return {"status": result.status, "speed_m_s": None}
    return {"status": result.status, "speed_m_s": c.speed, "speed_kmh": c.speed_kmh,
            "frequency_hz": c.frequency_hz, "wavelength_m": c.wavelength_m,
            "amplitude_ratio_psi_y": c.amplitude_ratio, "phase_deg": c.phase_deg,
            "n_evaluations": result.n_evaluations}


def validate_case(case, out: Path, progress=print, full: bool = False, run_progress=None) -> dict:
    """Run the checks on one case; write its plots into ``out``; return its metrics."""
    from validation.plots import plot_real_parts, plot_root_locus
    from validation.routh_hurwitz import textbook_critical_speed

    metrics: dict = {"case": case.name, "origin": case.origin, "kinematics": case.kinematics, "checks": []}
    results, families = {}, {}
    conical = isinstance(case.wheelset.profile, ConicalProfile)
    if not conical:
        metrics["native_textbook"] = {"status": "not applicable (textbook kinematics needs conical treads)",
                                      "speed_m_s": None}
    for kin in ("exact", "textbook") if conical else ("exact",):
        progress(f"  {case.name}: critical-speed search, {kin} kinematics")
        t0 = time.perf_counter()
        family, results[kin] = _search(case, kin)
        families[kin] = family
        metrics[f"native_{kin}"] = _crossing_dict(results[kin]) | {"wall_time_s": time.perf_counter() - t0}
        plot_real_parts(results[kin], out / f"{case.name}_{kin}_real_parts.png",
                        f"{case.name}, native {kin}: Re(lambda) vs V")
        plot_root_locus(results[kin], out / f"{case.name}_{kin}_root_locus.png",
                        f"{case.name}, native {kin}: root locus")
        if kin == "exact" and results[kin].critical_speed is not None:
            Vc = results[kin].critical_speed.speed
            metrics["native_exact_eigenvalues"] = {
                f"{frac:g}": [[z.real, z.imag] for z in np.sort_complex(np.linalg.eigvals(family.state_matrix(frac * Vc)))]
                for frac in (0.5, 0.8, 0.95)}
    ce = results["exact"].critical_speed
    ct = results["textbook"].critical_speed if conical else None
    if ce is not None and ct is not None:
        metrics["exact_minus_textbook_percent"] = 100.0 * (ce.speed / ct.speed - 1.0)
        progress(f"  {case.name}: textbook-vs-exact decomposition")
        comp = compare_kinematics(families["textbook"], families["exact"], case.speed.V_min, case.speed.V_max,
                                  case.speed.n_scan)
        metrics["kinematics_decomposition_percent"] = {e.label: 100.0 * e.speed_change for e in comp.effects}
        metrics["kinematics_decomposition_percent"]["all entries swapped"] = 100.0 * comp.all_swapped_change
    if conical and _textbook_eligible(case):
        w, p, c = case.wheelset, case.primary, case.creep.coefficients
        rh = textbook_critical_speed(m=w.m_w, I_z=w.I_z_w, f11=c.f11, f33=c.f33, a=w.a, r0=w.r_0,
                                     gamma=w.gamma, W=w.W, k_y=2 * p.k_y_p, k_psi=2 * p.k_x_p * p.d_p ** 2)
        metrics["routh_hurwitz"] = asdict(rh)
        if ct is not None and rh.regime == "critical":
            for name, got, want in (("speed", ct.speed, rh.speed), ("frequency", ct.frequency_hz, rh.frequency_hz)):
                err = abs(got / want - 1.0)
                metrics["checks"].append(check(f"textbook {name} vs Routh-Hurwitz", got, want, err, RH_RTOL,
                                               "m/s" if name == "speed" else "Hz"))
        else:
            # no crossing on either side is agreement (error 0); a crossing on one side only fails
            agree = ct is None and rh.regime != "critical"
            metrics["checks"].append(check("textbook critical speed vs Routh-Hurwitz",
                                           None if ct is None else ct.speed, rh.speed, 0.0 if agree else None,
                                           RH_RTOL, "m/s", f"Routh-Hurwitz regime {rh.regime}"))
    metrics["checks"].append(kinematic_tree_check(case))
    from validation.exudyn_comparison import compare_with_exudyn

    metrics["exudyn"] = compare_with_exudyn(case, out, progress, full=full,
                                            native=(families["exact"], results["exact"]))
    metrics["checks"].extend(metrics["exudyn"]["checks"])
    if full and not conical and metrics["exudyn"].get("applicable"):
        from validation.nonlinear_comparison import compare_nonlinear

        V_lin = None if ce is None else ce.speed
        metrics["nonlinear"] = compare_nonlinear(case, out, progress, V_lin, run_progress=run_progress)
        metrics["checks"].extend(metrics["nonlinear"]["checks"])
    return metrics


#: Tolerance on native DeNOC vs Exudyn ObjectKinematicTree (relative): both are exact recursive
#: formulations in double precision, so they agree to rounding (~1e-15); 1e-10 leaves margin.
TREE_RTOL = 1e-10


def kinematic_tree_check(case, n_states: int = 5, seed: int = 1) -> dict:
    """The wheelset chain's I and tau_g - h, native DeNOC vs Exudyn's ObjectKinematicTree.

    Random joint states of the size met in hunting (0.01 m, 0.05 rad, spin V/r_0
    at 50 m/s); the worst relative difference of the mass matrix and of the
    right-hand side over the states.
    """
    from native_model.denoc import (convective_inertia, forward_kinematics, generalized_forces,
                                    generalized_inertia, gravity_wrenches)
    from native_model.wheelset.mechanism import wheelset_chain
    from validation.kinematic_tree import TreeEvaluator

    chain = wheelset_chain(case.wheelset)
    tree = TreeEvaluator(chain, (0.0, 0.0, -9.81))
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(n_states):
        theta = np.concatenate([rng.uniform(-0.01, 0.01, 3), rng.uniform(-0.05, 0.05, 3)])
        theta_dot = np.concatenate([rng.uniform(-0.1, 0.1, 5), [50.0 / case.wheelset.r_0]])
        data = chain.create_data()
        forward_kinematics(chain, data, theta, theta_dot)
        I = generalized_inertia(chain, data)
        f = generalized_forces(chain, data, gravity_wrenches(chain, data, np.array([0.0, 0.0, -9.81])))
        f = f - convective_inertia(chain, data)
        M_t, f_t = tree.evaluate(theta, theta_dot)
        worst = max(worst, np.max(np.abs(I - M_t)) / np.max(np.abs(I)), np.max(np.abs(f - f_t)) / np.max(np.abs(f)))
    return check("DeNOC chain vs Exudyn ObjectKinematicTree (I and tau_g - h)", None, None, float(worst),
                 TREE_RTOL, detail="largest entry difference over the largest entry")


def _error_cell(c: dict, value) -> str:
    """An error or tolerance of the check ``c`` with its kind: "2.4e-06 rel.", "1.1e-05 abs. (rad)"."""
    if value is None:
        return "-"
    if c["error_kind"] == "relative":
        return f"{value:.2e} rel."
    return f"{value:.2e} abs." + (f" ({c['unit']})" if c.get("unit") else "")


def _fmt(x, spec=".4f"):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _provenance_markdown(prov: dict) -> list[str]:
    """The lines under the title: version, commit, date and command of the run."""
    command = " ".join(prov["command"]) or "-"
    return [f"railhunt {prov['railhunt']}, commit {prov['git_commit'] or '- (not a git checkout)'}, "
            f"{prov['date_utc']}; numba {prov['versions'].get('numba', '-')}, exudyn "
            f"{prov['versions'].get('exudyn', '-')}.", "", f"Command: `{command}`", ""]


def _stiffness_line(case: str, sc: dict) -> str:
    """The report's line on the Exudyn critical speed against the contact stiffness."""
    pts = ", ".join(f"k_n = {k:.3g} N/m: {v:.4f} m/s" for k, v in zip(sc["k_n"], sc["critical_speed_m_s"]))
    return (f"- {case}: Exudyn critical speed against contact stiffness: {pts}; native (rigid) "
            f"{sc['native_m_s']:.4f} m/s; 1/k_n extrapolation {_fmt(sc.get('extrapolated_m_s'))} m/s "
            f"({_fmt(100 * sc.get('extrapolated_vs_native', float('nan')), '+.4f')} % from native)")


def _vehicle_markdown(vehicles: list[dict], out: Path) -> list[str]:
    """The bogie and car section: both models' critical speeds, classes, convergence, plots."""
    if not vehicles:
        return []
    from validation.exudyn_comparison import CONTACT_STIFFNESS

    lines = ["## Bogies and cars: native DeNOC forest vs Exudyn", "",
             "Linear critical speed of the first crossing in the case's speed range, its mode's class from the "
             "modal kinetic energy (docs/mode_classification.md) and the energy shares of carbody / frames / "
             "wheelsets; Exudyn with elastic contact k_n = "
             f"{CONTACT_STIFFNESS:.3g} N/m (the native model is the rigid-contact limit).", "",
             "| case | model | coordinates | status | V_cr (m/s) | V_cr (km/h) | f (Hz) | L (m) | mode | shares c / b / w | search (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for m in vehicles:
        for model in ("native", "exudyn"):
            d = m.get(model, {})
            g = d.get("groups", {})
            shares = " / ".join(_fmt(g.get(k), ".3f") for k in ("carbody", "frames", "wheelsets")) if g else "-"
            lines.append(f"| {m['case']} | {model} | {m.get('n_coordinates', {}).get(model, '-')} | "
                         f"{d.get('status', '-')} | {_fmt(d.get('speed_m_s'), '.5f')} | {_fmt(d.get('speed_kmh'), '.2f')} | "
                         f"{_fmt(d.get('frequency_hz'))} | {_fmt(d.get('wavelength_m'), '.2f')} | {d.get('label', '-')} | "
                         f"{shares} | {_fmt(d.get('wall_time_s'), '.2f')} |")
    lines.append("")
    for m in vehicles:
        sc = m.get("stiffness_convergence", {})
        if sc.get("k_n"):
            lines.append(_stiffness_line(m["case"], sc))
    for m in vehicles:
        lines += _vehicle_nonlinear_lines(m["case"], m.get("nonlinear"))
    lines += ["", "Plots:", ""]
    for m in vehicles:
        for name in sorted(p.name for p in out.glob(f"{m['case']}_*.png")):
            lines.append(f"![{name}]({name})")
    return lines + [""]


def _vehicle_nonlinear_lines(case: str, nl: dict | None) -> list[str]:
    """The ``--full`` nonlinear comparison of one vehicle in a few lines (its checks are in the table)."""
    if nl is None:
        return []
    if "not_run" in nl:
        return [f"- {case}: nonlinear comparison not run: {nl['not_run']}."]
    nat = nl.get("native_bisection")
    if nat is None:
        return [f"- {case}: nonlinear comparison: no native nonlinear critical speed."]
    runs = nl.get("exudyn_runs", {})
    exu = "; ".join(f"{k} {_fmt(v['speed'], '.3f')} m/s {v['verdict']}" for k, v in runs.items())
    return [f"- {case} (`--full`, {nl.get('contact_forces', '')}): native nonlinear critical speed "
            f"{_fmt(nat.get('speed_m_s'), '.3f')} m/s ({nat.get('status')}); Exudyn runs: {exu or '-'}."]


def _markdown(all_metrics: list[dict], prov: dict, cases, out: Path) -> str:
    versions = prov["versions"]
    vehicles = [m for m in all_metrics if "vehicle" in m]
    all_checks = all_metrics
    all_metrics = [m for m in all_metrics if "vehicle" not in m]
    lines = ["# railhunt validation report", "", *_provenance_markdown(prov),
             "Native DeNOC linkage model of the suspended wheelset: exact vs textbook kinematics, "
             "and the textbook kinematics against the Routh-Hurwitz closed form.", "",
             "Native vs Exudyn: where the Exudyn rigid-body model can represent the case (I_x = I_z, "
             "I_y > 0), eigenvalues, critical speeds, time responses and the contact-stiffness convergence.", "",
             "## Critical speeds", "",
             "| case | kinematics | status | V_cr (m/s) | V_cr (km/h) | f (Hz) | L (m) | evaluations |",
             "|---|---|---|---|---|---|---|---|"]
    for m in all_metrics:
        for kin in ("exact", "textbook"):
            d = m[f"native_{kin}"]
            lines.append(f"| {m['case']} | {kin} | {d['status']} | {_fmt(d.get('speed_m_s'), '.6f')} | "
                         f"{_fmt(d.get('speed_kmh'), '.3f')} | {_fmt(d.get('frequency_hz'))} | "
                         f"{_fmt(d.get('wavelength_m'), '.3f')} | {d.get('n_evaluations', '-')} |")
    lines += ["", "## Comparing formulations: exact minus textbook kinematics", "",
              "Same parameters, only the contact kinematics differ (roll inertia, creepage and rolling-radius "
              "factors 1/(1 - r0 gamma/a), doubled lateral gravitational stiffness, yaw gravitational "
              "stiffness, contact-angle tilt, gyroscopics and spin creep where the case has them). "
              "See docs/linkage.md.", "", "| case | exact / textbook - 1 |", "|---|---|"]
    for m in all_metrics:
        lines.append(f"| {m['case']} | {_fmt(m.get('exact_minus_textbook_percent'), '+.3f')} % |")
    lines += ["", "Each matrix entry (or symmetric pair) in which the kinematics differ, swapped alone from the "
              "exact into the textbook model: relative change of the textbook critical speed.", ""]
    for m in all_metrics:
        dec = m.get("kinematics_decomposition_percent")
        if dec:
            lines.append(f"- {m['case']}: " + "; ".join(f"{k} {v:+.3f} %" for k, v in dec.items()))
    lines += ["", "## Checks", "", "Errors are relative (rel.) or absolute differences in the unit given (abs.).",
              "", "| case | check | native | reference | error | tolerance | result |",
              "|---|---|---|---|---|---|---|"]
    n_pass = sum(c["pass"] for m in all_checks for c in m["checks"])
    n_all = sum(len(m["checks"]) for m in all_checks)
    for m in all_checks:
        for c in m["checks"]:
            name = c["name"] + (f" ({c['detail']})" if c.get("detail") else "")
            lines.append(f"| {m['case']} | {name} | {_fmt(c['native'], '.9g')} | {_fmt(c['reference'], '.9g')} | "
                         f"{_error_cell(c, c['error'])} | {_error_cell(c, c['tolerance'])} | "
                         f"{'PASS' if c['pass'] else 'FAIL'} |")
    lines += ["", f"{n_pass} of {n_all} checks pass.", ""]
    lines += _vehicle_markdown(vehicles, out)
    from validation.ride_comparison import ride_markdown

    lines += ride_markdown(vehicles)
    lines += ["## Native vs Exudyn: suspended wheelsets", ""]
    for m in all_metrics:
        e = m.get("exudyn", {})
        if not e.get("applicable", False):
            lines.append(f"- {m['case']}: not applicable ({e.get('reason', 'not run')})")
            continue
        sc = e.get("stiffness_convergence", {})
        if sc.get("k_n"):
            lines.append(_stiffness_line(m["case"], sc))
            errs = ", ".join(f"{100 * e:.3f} % at k_n = {k:.3g}" for k, e in
                             zip(sc["k_n"], sc["worst_eigenvalue_error_at_0.8_V_cr"]))
            lines.append(f"- {m['case']}: worst eigenvalue difference at 0.8 V_cr against contact stiffness: {errs} "
                         "(the elastic contact's flexibility; it falls as 1/k_n, and most for the fast "
                         "creep-damped modes near a coalescence of two real eigenvalues)")
        for frac, block in e.get("eigen_pairs", {}).items():
            txt = "; ".join(f"{a:.4g}{b:+.4g}j vs {c:.4g}{d:+.4g}j ({100 * r:.3f} %)" for a, b, c, d, r, _ in block["pairs"])
            lines.append(f"- {m['case']} at {frac} V_cr, native vs Exudyn: {txt}")
        lines.append("")
    lines += _nonlinear_markdown(all_metrics)
    lines += ["", "## Eigenvalues of the native exact model near its critical speed", ""]
    for m in all_metrics:
        eig = m.get("native_exact_eigenvalues")
        if not eig:
            continue
        lines.append(f"{m['case']}:")
        lines.append("")
        for frac, vals in eig.items():
            txt = ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in vals if im >= 0)
            lines.append(f"- {frac} V_cr: {txt}")
        lines.append("")
    lines += ["## Plots", ""]
    for m in all_metrics:
        if m.get("exudyn", {}).get("applicable"):
            for suffix in ("eigen_native_vs_exudyn", "time_native_vs_exudyn", "contact_stiffness"):
                if (out / f"{m['case']}_{suffix}.png").exists():
                    lines.append(f"![{m['case']} {suffix}]({m['case']}_{suffix}.png)")
        for kin in ("exact", "textbook"):
            if not (out / f"{m['case']}_{kin}_real_parts.png").exists():
                continue
            lines.append(f"![{m['case']} {kin}]({m['case']}_{kin}_real_parts.png) "
                         f"![{m['case']} {kin} root locus]({m['case']}_{kin}_root_locus.png)")
    lines += ["", "## Software", "", f"- railhunt: {prov['railhunt']} (commit {prov['git_commit'] or '-'})"]
    lines += [f"- {k}: {v}" for k, v in versions.items()]
    lines += ["", "## Case parameters", ""]
    for case in cases:
        lines += [f"### {case.name}", "", f"source: {case.source}", "", "```",
                  json.dumps(_case_dict(case), indent=1), "```", ""]
    return "\n".join(lines) + "\n"


def _nonlinear_markdown(all_metrics: list[dict]) -> list[str]:
    """The nonlinear section (``--full``, profile cases): searches, cycles, Hopf character, plots."""
    blocks = [m for m in all_metrics if m.get("nonlinear", {}).get("native_bisection")]
    if not blocks:
        return ["", "## Nonlinear hunting", "",
                "Not run: `railhunt validate --full` compares limit cycles and nonlinear critical speeds of "
                "the profile cases (native vs Exudyn; several minutes of Exudyn runs).", ""]
    lines = ["", "## Nonlinear hunting (native vs Exudyn)", ""]
    for m in blocks:
        nl = m["nonlinear"]
        st = nl["settings"]
        lines += [f"### {m['case']}", "",
                  f"Contact forces {nl['contact_forces']}; runs of {st['t_end_s']:g} s from y0 = "
                  f"{st['y0_m'] * 1e3:g} mm, classified on {st['window_s']:g} s windows "
                  f"(docs/nonlinear_critical_speed.md); Exudyn contact k_n = {nl['exudyn_settings']['k_n']:.3g} N/m, "
                  f"generalized-alpha step {nl['exudyn_settings']['step_s'] * 1e3:g} ms. Hopf bifurcation: "
                  f"**{nl.get('hopf', 'undetermined')}**.", "",
                  "| model | status | V_nl (m/s) | V_nl (km/h) | bracket (m/s) | runs |", "|---|---|---|---|---|---|"]
        for who in ("native", "exudyn"):
            b = nl.get(f"{who}_bisection")
            if b:
                v = b["speed_m_s"]
                lines.append(f"| {who} | {b['status']} | {_fmt(v, '.3f')} | "
                             f"{_fmt(None if v is None else v * KMH_PER_M_S, '.1f')} | "
                             f"{_fmt(b['bracket_m_s'][0], '.3f')} .. {_fmt(b['bracket_m_s'][1], '.3f')} | "
                             f"{len(b['verdicts'])} |")
        lines += ["", "| cycle | V (m/s) | native: verdict, max abs(y) (mm), f (Hz) | Exudyn: verdict, max abs(y) (mm), f (Hz) |",
                  "|---|---|---|---|"]
        for c in nl.get("cycles", []):
            n, e = c["native"], c["exudyn"]
            lines.append(f"| {c['label']} | {c['speed_m_s']:.3f} | {n['verdict']}, "
                         f"{_fmt(n['amplitude'] and n['amplitude'] * 1e3, '.4f')}, {_fmt(n['frequency'], '.4f')} | "
                         f"{e['verdict']}, {_fmt(e['amplitude'] and e['amplitude'] * 1e3, '.4f')}, "
                         f"{_fmt(e['frequency'], '.4f')} |")
        lines += ["", f"![{m['case']} bifurcation]({nl['plot']})", ""]
        lines += [f"![{m['case']} {p}]({p})" for p in nl.get("contact_plots", [])] + [""]
    return lines


def _case_dict(case) -> dict:
    d = asdict(case)
    d.pop("document", None)  # the tables as written: the parameters above are what was run
    return json.loads(json.dumps(d, default=str))


def validate(cases_or_files: list | None, report_dir: str | Path, progress=None, full: bool = False,
             run_progress=None) -> int:
    """Validate the given cases (default: all built-in, the trainsets only with ``full``); write
    REPORT.md and metrics.json.

    ``cases_or_files`` holds built-in case names, case-file paths or case objects
    (:class:`~railcore.parameters.SuspendedWheelsetCase`). Both files record the
    :mod:`validation.provenance` of the run. Returns the exit code: 0 when every check
    passes, 1 otherwise.
    """
    from railcore.parameters import SuspendedWheelsetCase
    from railcore.vehicle import VehicleCase
    from validation.provenance import provenance

    if progress is None:  # the command line: finished steps and, throttled, long runs on stderr
        from validation.cli_common import ProgressPrinter

        printer = ProgressPrinter()
        progress, run_progress = printer.line, run_progress or printer
    names = cases_or_files or builtin_case_names(include_profile_cases=True, include_vehicle_cases=True)
    cases = [require_model_implementation(n if isinstance(n, (SuspendedWheelsetCase, VehicleCase)) else load_case(n))
             for n in names]
    if not cases_or_files and not full:
        # the default run stays under two minutes on 2 cores: the built-in trainset (a minute of
        # its own) is validated when named or with --full
        cases = [c for c in cases if getattr(c, "model", None) != "trainset"]
    out = Path(report_dir)
    out.mkdir(parents=True, exist_ok=True)
    prov = provenance().to_dict()  # at the start: the date is when the run began
    all_metrics = []
    for i, case in enumerate(cases, 1):
        progress(f"[{i}/{len(cases)}] {case.name}")
        if isinstance(case, VehicleCase):
            from validation.vehicle_validation import validate_vehicle_case

            all_metrics.append(validate_vehicle_case(case, out, progress, full=full))
        else:
            all_metrics.append(validate_case(case, out, progress, full=full, run_progress=run_progress))
    if full:  # EN 12299 / EN 14363 on irregular track, native vs Exudyn (validation/ride_comparison.py)
        from validation.ride_comparison import validate_ride

        validate_ride(cases, all_metrics, out, progress)
    passed = all(c["pass"] for m in all_metrics for c in m["checks"])
    (out / "metrics.json").write_text(json.dumps({"pass": passed, "provenance": prov, "versions": prov["versions"],
                                                  "cases": all_metrics}, indent=1, default=float))
    (out / "REPORT.md").write_text(_markdown(all_metrics, prov, cases, out))
    progress(f"report written to {out / 'REPORT.md'}; {'all checks pass' if passed else 'SOME CHECKS FAIL'}")
    return 0 if passed else 1


__all__ = ["validate", "validate_case", "RH_RTOL", "KMH_PER_M_S"]
