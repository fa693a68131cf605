"""Native against Exudyn on nonlinear hunting of a profile case (``railhunt validate --full``).

Checks (the acceptance tolerances of the nonlinear-hunting comparison):

- the contact functions both models evaluate (the native linkage's and the Exudyn contact's
  interpolation of the same railcore table, cubic splines between the jumps) against a fresh 2-D
  contact search (:meth:`railcore.geometry.profile_contact.ProfileContact.solve`) at the midpoint
  of every table interval, over the lateral range the compared runs start from and settle in (the
  larger of the 5 mm disturbance and the largest compared cycle): lengths (z, Y, Z, r) within 1e-6 m,
  angles (phi, delta, delta_wheel) within 1e-5 rad. 1 um is a hundredth of the 0.1 mm table step
  and of the elastic approach of a loaded wheel-rail contact (the scale of ProfileContact's
  two-point tolerance); 1e-5 rad of contact angle turns N sin(delta) by 0.7 N at 66.7 kN, 0.03 % of
  the primary suspension's lateral force at 1 mm (2 x 1 MN/m), far below the 3 % / 1 % of the cycle
  checks. (Comparing the two models' interpolations with each other, as before, compared the same
  splines with themselves.) The worst error over the whole table is reported too: S1002/UIC60's
  flange root, where the contact sweeps up the flank before the 6.25 mm jump, is under-resolved
  by the 0.1 mm table (contact angle 2.4e-2 rad off at 6.23 mm), outside the compared range;
- the nonlinear critical speed, native against Exudyn: within 1 %. Both by bisection from
  y0 = 5 mm with 10 s runs classified on 2 s windows (:mod:`railcore.nonlinear_speed`). The native
  search spans [0.3, 0.9] x V_lin (V_lin the linear critical speed); the Exudyn search, whose runs
  cost ~100 times more, spans V_nl,native x (1 -+ 3 %): if the Exudyn fold lay outside, its
  search would report hunting at its lower end or stability at its upper end, and the check fails;
- limit cycles at 1.1 V_nl,native and at 0.9 V_lin (the latter reaches the flange-root contact of
  S1002, beyond the +-4.85 mm jump): amplitude (max |y| over the last window) within 3 %,
  hunting frequency within 1 %; and the same at 0.6 V_lin with the creep coefficients that
  follow the contact (Hertz at each contact's curvatures and load, docs/creep_coefficients.md).

Exudyn settings: contact stiffness 4e10 N/m (as the linear comparison) and a generalized-alpha
step of 0.25 ms. The fixed step crosses the contact jumps without locating them (an O(h) error
per crossing), and the small cycles near the fold are sensitive: at 35 m/s (0.51 mm cycle) the
amplitude was 0.5358 / 0.5246 / 0.5040 mm at (k_n, h) = (1e10, 0.5 ms) / (4e10, 0.5 ms) /
(4e10, 0.25 ms) and 0.5152 mm at (1.6e11, 0.5 ms), against the native 0.5087 mm; the frequency
7.143 / 7.194 / 7.299 / 7.246 Hz against 7.277 Hz. At 40 m/s (0.90 mm) the default settings
already agree to 0.01 % (amplitude) and 0.04 % (frequency).

The native bifurcation diagram from a small and a large disturbance on [0.3, 1.0] V_lin, with the
Exudyn runs overlaid and the linear critical speed marked, and whether the Hopf bifurcation is
sub- or supercritical (:func:`railcore.nonlinear_speed.hopf_character`), go into the report. Every
run is kept in ``<case>_nonlinear_store.json`` in the report folder: an interrupted
``validate --full`` resumes from its finished runs.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from validation.compare import check
from validation.nonlinear_cli import DEFAULT_T_END, DEFAULT_WINDOW, PROFILE_DEFAULTS

NL_Y0 = PROFILE_DEFAULTS.y0                         #: m, disturbance of the searches and cycles
NL_Y0_SMALL = PROFILE_DEFAULTS.bifurcation_y0s[0]   #: m, small disturbance of the bifurcation diagram
NL_T_END = DEFAULT_T_END                            #: s
NL_WINDOW = DEFAULT_WINDOW                          #: s
NATIVE_BRACKET = PROFILE_DEFAULTS.bisection         #: x V_lin
EXUDYN_HALF_WIDTH = 0.03     #: the Exudyn search spans V_nl,native (1 -+ 3 %)
CYCLE_SPEEDS = (("1.1 V_nl", 1.1, "nl"), ("0.9 V_lin", 0.9, "lin"))
#: the limit cycle compared with creep coefficients that follow the contact (docs/creep_coefficients.md)
HERTZ_CYCLE = ("0.6 V_lin, Hertz creep coefficients", 0.6, "lin")
BIFURCATION_FRACTIONS = PROFILE_DEFAULTS.bifurcation_speeds  #: x V_lin
TABLE_LENGTH_ATOL = 1e-6    #: m, interpolated contact lengths against a fresh contact search
TABLE_ANGLE_ATOL = 1e-5     #: rad, the same for the contact angles
_LENGTHS = ("z", "Y_l", "Z_l", "r_l", "Y_r", "Z_r", "r_r")
_ANGLES = ("phi", "delta_l", "delta_wheel_l", "delta_r", "delta_wheel_r")
NL_SPEED_RTOL = 0.01
AMPLITUDE_RTOL = 0.03
FREQUENCY_RTOL = 0.01
EXUDYN_STEP = 2.5e-4   #: s (see the module docstring)


def native_search(name: str, native, V_lin: float, store, progress=print, run_progress=None,
                  bracket=NATIVE_BRACKET):
    """The native nonlinear critical speed of the comparisons: bisection from :data:`NL_Y0` on
    ``bracket`` x V_lin (default :data:`NATIVE_BRACKET`), :data:`NL_T_END` s runs on
    :data:`NL_WINDOW` s windows."""
    from railcore.nonlinear_speed import nonlinear_critical_speed_bisection

    progress(f"  {name}: nonlinear critical speed, native (bisection on [{bracket[0]:g}, {bracket[1]:g}] V_lin)")
    return nonlinear_critical_speed_bisection(native, bracket[0] * V_lin, bracket[1] * V_lin, NL_Y0,
                                              NL_T_END, window=NL_WINDOW, store=store,
                                              progress=lambda line: progress("    " + line), run_progress=run_progress)


def cycle_checks(label: str, native, exudyn, where: str) -> list[dict]:
    """The amplitude (3 %) and frequency (1 %) checks of one limit cycle, native against Exudyn
    (two :class:`railcore.nonlinear_speed.Verdict`); not made unless both persist."""
    both = native.verdict == exudyn.verdict == "persisting"
    detail = f"{where}; verdicts {native.verdict} / {exudyn.verdict}"
    fn, fe = native.frequency, exudyn.frequency
    return [check(f"limit-cycle amplitude at {label}", native.amplitude, exudyn.amplitude,
                  abs(exudyn.amplitude / native.amplitude - 1.0) if both else None, AMPLITUDE_RTOL, "m", detail),
            check(f"hunting frequency of the limit cycle at {label}", fn, fe,
                  abs(fe / fn - 1.0) if both and fn and fe else None, FREQUENCY_RTOL, "Hz", detail)]


def contact_table_errors(case, y_max: float | None = None) -> list[tuple[float, dict]]:
    """The contact functions both models interpolate against a fresh 2-D contact search.

    At the midpoint of every interval of the case's refined contact table with |y| <= ``y_max``
    (all when None; intervals that straddle a jump, where the contact is two-point, are left out),
    the native linkage's and the Exudyn contact's interpolated z, phi and per side Y, Z, r, delta,
    delta_wheel against :meth:`ProfileContact.solve` there. Returns, per midpoint y, the largest
    error of either model among the lengths and among the angles: ``(y, {"lengths": (m, name),
    "angles": (rad, name)})``.
    """
    from exudyn_models.profile_contact import TableContact
    from native_model.wheelset.equations_of_motion import wheelset_model
    from railcore.geometry.profile_contact import ProfileContact

    kin = wheelset_model(case).kinematics
    table = kin.table
    exudyn = TableContact(table)
    p = case.wheelset.profile
    solver = ProfileContact(p.wheel, p.rail, p.layout)
    y = np.asarray(table.y, float)
    jumps = [(min(j.y_before, j.y_after), max(j.y_before, j.y_after)) for j in table.jumps]
    out = []
    for a, b in zip(y[:-1], y[1:]):
        mid = 0.5 * (a + b)
        if (y_max is not None and abs(mid) > y_max) or any(lo <= a and b <= hi for lo, hi in jumps):
            continue
        c = solver.solve(mid)
        fresh = {"z": c.z, "phi": c.phi}
        for suffix, side in (("l", c.left), ("r", c.right)):
            fresh.update({f"Y_{suffix}": side.wheel_point[0], f"Z_{suffix}": side.wheel_point[1],
                          f"r_{suffix}": side.r, f"delta_{suffix}": side.delta,
                          f"delta_wheel_{suffix}": side.delta_wheel})
        errors = {}
        for group, names in (("lengths", _LENGTHS), ("angles", _ANGLES)):
            errors[group] = max((max(abs(float(kin._at(mid, k)) - fresh[k]), abs(exudyn.value(mid, k) - fresh[k])), k)
                                for k in names)
        out.append((float(mid), errors))
    return out


def worst_table_error(errors, y_max: float | None = None) -> dict:
    """The largest errors of :func:`contact_table_errors` with |y| <= ``y_max`` (all when None):
    ``{"lengths": (m, where), "angles": (rad, where), "points": n}``."""
    kept = [(y, e) for y, e in errors if y_max is None or abs(y) <= y_max]
    worst = {"points": len(kept)}
    for group in ("lengths", "angles"):
        d, name, y = max(((e[group][0], e[group][1], y) for y, e in kept), default=(0.0, "", 0.0))
        worst[group] = (float(d), f"{name} at y = {y * 1e3:.4f} mm" if name else "")
    return worst


def compare_nonlinear(case, out: Path, progress=print, V_lin: float | None = None, run_progress=None) -> dict:
    """Run the nonlinear native-vs-Exudyn checks on a profile case; plots and store go to ``out``.

    ``progress`` receives one line per step and finished run, ``run_progress`` (optional) the
    :class:`railcore.nonlinear_speed.RunProgress` of each run while it lasts.
    """
    from exudyn_models.nonlinear_simulator import exudyn_simulator
    from native_model.wheelset.equations_of_motion import wheelset_model
    from native_model.wheelset.nonlinear_simulator import native_simulator
    from railcore.nonlinear_speed import (ResultStore, bifurcation_diagram, hopf_character,
                                          nonlinear_critical_speed_bisection, run_speed)
    from validation.contact_cli import contact_summary, plot_summary
    from validation.nonlinear_cli import contact_forces_of, contact_forces_summary
    from validation.plots import plot_nonlinear_comparison

    result: dict = {"checks": []}
    checks = result["checks"]
    if V_lin is None:
        checks.append(check("nonlinear critical speed, native vs Exudyn", None, None, None, NL_SPEED_RTOL,
                             "m/s", "no linear critical speed to scale the search"))
        return result
    forces = contact_forces_of(case)
    result["contact_forces"], result["contact_forces_model"] = contact_forces_summary(case)
    result["settings"] = {"y0_m": NL_Y0, "t_end_s": NL_T_END, "window_s": NL_WINDOW}

    def table_checks(y_max: float) -> None:
        """The contact-table checks over |y| <= y_max, first in the list."""
        progress(f"  {case.name}: contact tables against a fresh contact search, |y| <= {y_max * 1e3:.2f} mm")
        errors = contact_table_errors(case)
        err, whole = worst_table_error(errors, y_max), worst_table_error(errors)
        result["contact_table_error"] = {
            "checked_range_m": y_max, "points": err["points"],
            "lengths_m": err["lengths"][0], "angles_rad": err["angles"][0],
            "whole_table": {"points": whole["points"], "lengths_m": whole["lengths"][0],
                            "lengths_where": whole["lengths"][1], "angles_rad": whole["angles"][0],
                            "angles_where": whole["angles"][1]}}
        for k, (group, tol, unit) in enumerate((("lengths", TABLE_LENGTH_ATOL, "m"),
                                                ("angles", TABLE_ANGLE_ATOL, "rad"))):
            checks.insert(k, check(f"contact table vs a fresh contact search, {group} (|y| <= "
                                   f"{y_max * 1e3:.2f} mm)", None, None, err[group][0], tol, unit,
                                   f"{err['points']} interval midpoints, native and Exudyn interpolation; "
                                   f"largest: {err[group][1]}; whole table: {whole[group][0]:.3g} {unit} "
                                   f"({whole[group][1]})", kind="absolute"))

    result["contact_plots"] = [p.name for p in plot_summary(contact_summary(case), out)]

    from exudyn_models.wheelset import ContactSettings
    from validation.exudyn_comparison import CONTACT_STIFFNESS

    native = native_simulator(wheelset_model(case, forces=forces))
    exudyn = exudyn_simulator(case, forces, contact=ContactSettings(k_n=CONTACT_STIFFNESS), step=EXUDYN_STEP)
    result["exudyn_settings"] = {"k_n": CONTACT_STIFFNESS, "step_s": EXUDYN_STEP}
    store = ResultStore(out / f"{case.name}_nonlinear_store.json")

    def report(line):
        progress("    " + line)

    nat = native_search(case.name, native, V_lin, store, progress, run_progress)
    result["native_bisection"] = nat.to_dict()
    if nat.speed is None:
        checks.append(check("nonlinear critical speed, native vs Exudyn", None, None, None, NL_SPEED_RTOL, "m/s",
                             f"native search: {nat.status}"))
        table_checks(NL_Y0)
        return result
    progress(f"  {case.name}: nonlinear critical speed, Exudyn (bisection on {nat.speed:.3f} m/s "
             f"-+ {100 * EXUDYN_HALF_WIDTH:g} %)")
    exu = nonlinear_critical_speed_bisection(exudyn, nat.speed * (1 - EXUDYN_HALF_WIDTH),
                                             nat.speed * (1 + EXUDYN_HALF_WIDTH), NL_Y0, NL_T_END,
                                             window=NL_WINDOW, store=store, progress=report,
                                             run_progress=run_progress)
    result["exudyn_bisection"] = exu.to_dict()
    err = None if exu.speed is None else abs(exu.speed / nat.speed - 1.0)
    checks.append(check("nonlinear critical speed, native vs Exudyn", nat.speed, exu.speed, err, NL_SPEED_RTOL,
                         "m/s", f"bisection from y0 = {NL_Y0 * 1e3:g} mm, {NL_T_END:g} s runs; Exudyn: {exu.status}"))

    runs = [(label, frac * (nat.speed if base == "nl" else V_lin), native, exudyn)
            for label, frac, base in CYCLE_SPEEDS]
    if case.creep.material is not None:  # given f11 .. f33 have no curvatures to follow
        label, frac, base = HERTZ_CYCLE
        hertz = replace(forces, creep_coefficients="hertz")
        runs.append((label, frac * (nat.speed if base == "nl" else V_lin),
                     native_simulator(wheelset_model(case, forces=hertz)),
                     exudyn_simulator(case, hertz, contact=ContactSettings(k_n=CONTACT_STIFFNESS), step=EXUDYN_STEP)))
    cycles = []
    for label, V, sim_n, sim_e in runs:
        progress(f"  {case.name}: limit cycle at {label} = {V:.3f} m/s (native, Exudyn)")
        vn = run_speed(sim_n, V, NL_Y0, NL_T_END, NL_WINDOW, store=store, run_progress=run_progress)
        ve = run_speed(sim_e, V, NL_Y0, NL_T_END, NL_WINDOW, store=store, run_progress=run_progress)
        cycles.append({"label": label, "speed_m_s": V, "native": vn.to_dict(), "exudyn": ve.to_dict()})
        checks.extend(cycle_checks(label, vn, ve, f"{V:.3f} m/s"))
    result["cycles"] = cycles
    table_checks(max([NL_Y0] + [c[m]["amplitude"] for c in cycles for m in ("native", "exudyn")
                                if c[m]["amplitude"] is not None]))

    progress(f"  {case.name}: native bifurcation diagram")
    diagram = bifurcation_diagram(native, [f * V_lin for f in BIFURCATION_FRACTIONS], [NL_Y0_SMALL, NL_Y0],
                                  NL_T_END, window=NL_WINDOW, store=store, progress=report,
                                  run_progress=run_progress)
    result["native_bifurcation"] = diagram.to_dict()
    result["hopf"] = hopf_character(diagram, V_lin)
    runs = result["exudyn_bisection"]["verdicts"] + [c["exudyn"] for c in cycles]
    exudyn_points = [(v["speed"], v["amplitude"], v["verdict"], v.get("failure_kind") or "numerical") for v in runs]
    png = out / f"{case.name}_bifurcation_native_vs_exudyn.png"
    plot_nonlinear_comparison(diagram, exudyn_points, V_lin, nat.speed, exu.speed, png,
                              f"{case.name}: limit cycles ({result['hopf']} Hopf bifurcation)")
    result["plot"] = png.name
    return result


__all__ = ["compare_nonlinear", "contact_table_errors", "cycle_checks", "native_search", "worst_table_error"]
