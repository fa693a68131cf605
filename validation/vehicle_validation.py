"""``railhunt validate`` for bogies and cars: the native DeNOC forest against the Exudyn model.

Checks, with the tolerances of the suspended wheelset's cross-validation
(:mod:`validation.exudyn_comparison`, ``docs/validation.md``):

- the linear critical speed of the first crossing, both models with the same search: within
  0.1 % (:data:`SPEED_RTOL`), and its frequency within 1 %;
- the eigenvalues at 0.5, 0.8 and 0.95 of the native critical speed, every native mode paired
  with an Exudyn one: |lambda_N - lambda_E| / |lambda_N| <= 1 %, |zeta_N - zeta_E| <= 0.002;
- the class of the critical mode (bogie or carbody hunting, :mod:`railcore.modal_energy`) the
  same in both, and its body energy shares within 0.02;
- the convergence of the Exudyn critical speed with the contact stiffness, extrapolated as 1/k_n
  to the rigid-contact limit (reported, with its plot): the native model is that limit;
- with ``--full``, on real profiles: the time response, the nonlinear critical speed and a limit
  cycle (:mod:`validation.vehicle_nonlinear_comparison`).
"""

from __future__ import annotations

import time
from pathlib import Path

from validation.compare import check, eigenvalue_checks, extrapolate_inverse_stiffness
from validation.exudyn_comparison import CONTACT_STIFFNESS, EIG_RTOL, FREQ_RTOL, SPEED_RTOL, ZETA_ATOL

#: Largest difference of a body group's kinetic-energy share between the models' critical modes.
#: The shares are quadratic in the mode shape, which the 1 % eigen tolerance leaves free to about
#: 1 %; 0.02 of the total is a clear margin that still tells bogie from carbody hunting.
SHARE_ATOL = 0.02


def _crossing(analysis) -> dict:
    c = analysis.result.critical_speed
    if c is None:
        return {"status": analysis.result.status, "speed_m_s": None}
    mode = analysis.modes[analysis.result.crossings.index(c)]
    return {"status": analysis.result.status, "speed_m_s": c.speed, "speed_kmh": c.speed_kmh,
            "frequency_hz": c.frequency_hz, "wavelength_m": c.wavelength_m, "label": mode.label,
            "groups": dict(mode.groups), "all_speeds_m_s": [x.speed for x in analysis.result.crossings],
            "all_labels": [m.label for m in analysis.modes]}


def validate_vehicle_case(case, out: Path, progress=print, full: bool = False) -> dict:
    """The checks of a bogie or car case; plots into ``out``; its metrics (``checks`` inside)."""
    from exudyn_models.vehicle import ExudynVehicleSpeedFamily
    from exudyn_models.wheelset import ContactSettings
    from railcore.critical_speed import find_critical_speeds
    from validation.plots import plot_eigen_comparison, plot_stiffness_convergence
    from validation.vehicle_analysis import COORDINATE_PAIR, plot_vehicle_analysis, vehicle_critical_speed

    metrics: dict = {"case": case.name, "origin": case.origin, "kinematics": case.kinematics, "vehicle": case.model,
                     "checks": []}
    checks = metrics["checks"]
    analyses = {}
    for model in ("native", "exudyn"):
        progress(f"  {case.name}: linear critical speed, {model} model")
        t0 = time.perf_counter()
        analyses[model] = vehicle_critical_speed(case, model)
        metrics[model] = _crossing(analyses[model]) | {"wall_time_s": time.perf_counter() - t0}
        plot_vehicle_analysis(case, analyses[model], out)
    an, ae = analyses["native"], analyses["exudyn"]
    metrics["n_coordinates"] = {"native": len(an.result.coordinates), "exudyn": len(ae.result.coordinates)}
    cn, ce = an.result.critical_speed, ae.result.critical_speed
    if cn is None or ce is None:
        checks.append(check("critical speed, native vs Exudyn", None if cn is None else cn.speed,
                            None if ce is None else ce.speed, None, SPEED_RTOL, "m/s",
                            f"statuses {an.result.status} / {ae.result.status}"))
        return metrics
    checks.append(check("critical speed, native vs Exudyn", cn.speed, ce.speed, abs(ce.speed / cn.speed - 1.0),
                        SPEED_RTOL, "m/s"))
    checks.append(check("hunting frequency at V_cr, native vs Exudyn", cn.frequency_hz, ce.frequency_hz,
                        abs(ce.frequency_hz / cn.frequency_hz - 1.0), FREQ_RTOL, "Hz"))
    mn = an.modes[an.result.crossings.index(cn)]
    me = ae.modes[ae.result.crossings.index(ce)]
    share_err = max(abs(mn.group_share(g) - me.group_share(g)) for g in ("carbody", "frames", "wheelsets"))
    checks.append(check("critical mode: class and body-group energy shares, native vs Exudyn", None, None,
                        share_err if mn.label == me.label else None, SHARE_ATOL, kind="absolute",
                        detail=f"{mn.label} / {me.label}; carbody {mn.group_share('carbody'):.3f} / "
                               f"{me.group_share('carbody'):.3f}, frames {mn.group_share('frames'):.3f} / "
                               f"{me.group_share('frames'):.3f}"))

    Vc = cn.speed
    eig_checks, metrics["eigen_pairs"] = eigenvalue_checks(an.family, ae.family, Vc, EIG_RTOL, ZETA_ATOL)
    checks.extend(eig_checks)
    plot_eigen_comparison(an.result, ae.result, out / f"{case.name}_eigen_native_vs_exudyn.png", case.name)

    # the native model is the rigid-contact limit of the Exudyn one: show the approach
    factors = (1 / 16, 1 / 4, 1.0, 4.0) if full else (1 / 4, 1.0, 4.0)
    ks, speeds = [], []
    for f in factors:
        k_n = CONTACT_STIFFNESS * f
        progress(f"  {case.name}: Exudyn critical speed with k_n = {k_n:.3g} N/m")
        family = ExudynVehicleSpeedFamily(case, ContactSettings(k_n=k_n))
        r = find_critical_speeds(family, 0.95 * Vc, 1.05 * Vc, n_scan=6, coordinate_pair=COORDINATE_PAIR)
        if r.critical_speed is not None:
            ks.append(k_n)
            speeds.append(r.critical_speed.speed)
    conv: dict = {"k_n": ks, "critical_speed_m_s": speeds, "native_m_s": Vc}
    if len(ks) >= 2:
        v_inf, c = extrapolate_inverse_stiffness(ks, speeds)
        conv |= {"extrapolated_m_s": v_inf, "slope_m_s_N_per_m": c, "extrapolated_vs_native": v_inf / Vc - 1.0}
        plot_stiffness_convergence(ks, speeds, Vc, v_inf, c, out / f"{case.name}_contact_stiffness.png", case.name)
    metrics["stiffness_convergence"] = conv
    if full:
        from validation.vehicle_nonlinear_comparison import compare_vehicle_nonlinear

        metrics["nonlinear"] = compare_vehicle_nonlinear(case, out, Vc, progress)
        checks.extend(metrics["nonlinear"]["checks"])
        if "not_run" in metrics["nonlinear"]:
            progress(f"  {case.name}: nonlinear checks NOT RUN: {metrics['nonlinear']['not_run']}")
    return metrics


__all__ = ["SHARE_ATOL", "validate_vehicle_case"]
