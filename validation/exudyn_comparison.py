"""Native DeNOC model against the Exudyn rigid-body model, for one case.

Checks (the acceptance tolerances of the native-vs-Exudyn cross-validation, each reported with
pass/fail; why each is what it is: docs/validation.md):

- eigenvalues at 0.5, 0.8 and 0.95 of the native critical speed, paired mode by
  mode (every native mode): |lambda_N - lambda_E| / |lambda_N| <= 1 % and
  |zeta_N - zeta_E| <= 0.002;
- the critical speed from both with the same search code: within 0.1 %;
- time responses from the same initial lateral displacement, both on the contact
  manifold, at 0.9 of the critical speed over 5 s: NRMS(y_N - y_E) <= 3 % on a
  1 ms grid;
- above the critical speed (1.1 V_cr) until |y| reaches 3 mm: hunting
  frequency within 1 %;
- the convergence of the Exudyn critical speed with the contact stiffness,
  extrapolated as 1/k_n to the constrained (native) value (reported);
- profile cases, the secondary contact model: the Exudyn critical speed with the contact found
  from the body's full 3-D pose (yaw included, :mod:`exudyn_models.pose_contact`) against the
  native one on the 2-D tables: within 0.5 %. The 2-D tables leave out the yaw's second-order
  geometry (the yaw gravitational stiffness, ~0.6 % of the primary suspension's yaw stiffness for
  S1002/UIC60, and the O(psi^2) changes of radii and angles) and use the first-order contact
  shift along the rail; seen: -0.061 %. And the models' first-order shift (eq. P2) against the
  trace line at 5 mrad of yaw over |y| <= 5 mm: within 0.1 % (seen 0.02 %).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from railcore.critical_speed import find_critical_speeds
from railcore.errors import ModelError
from railcore.parameters import ConicalProfile
from validation.compare import (check, dominant_frequency, eigenvalue_checks, extrapolate_inverse_stiffness, nrms,
                                pair_eigenvalues)

EIG_RTOL = 0.01
ZETA_ATOL = 0.002
SPEED_RTOL = 0.001
NRMS_MAX = 0.03
FREQ_RTOL = 0.01
POSE_RTOL = 0.005
SHIFT_RTOL = 0.001
Y0 = 1e-3        # initial lateral displacement for the time responses, m
#: Contact used for the comparison: k_n = 4e10 N/m. The elastic model's eigenvalues differ from
#: the constrained ones as 1/k_n (measured in the report); at Exudyn's default 1e10 N/m the pair
#: of fast creep-damped modes that coalesces near 0.8 V_cr differs by 1.7 %, at 4e10 by 0.55 %.
CONTACT_STIFFNESS = 4e10
Y_STOP = 3e-3    # growth window above the critical speed ends at |y| = 3 mm
PROFILE_Y0, PROFILE_Y_STOP = 1e-4, 2e-4  # the same for real profiles, inside the central contact


def compare_with_exudyn(case, out: Path, progress=print, full: bool = False, native=None) -> dict:
    """Run the native-vs-Exudyn checks on ``case``; plots go to ``out``.

    Returns a dict with ``checks`` (list) and the raw figures; ``applicable`` is
    False (with the reason) when the Exudyn model cannot represent the case.
    """
    import exudyn_models as ex
    from native_model.wheelset.equations_of_motion import wheelset_model
    from native_model.wheelset.linearization import speed_family
    from native_model.wheelset.simulation import simulate
    from validation.plots import plot_eigen_comparison, plot_stiffness_convergence, plot_time_histories

    case = case.with_kinematics("exact")
    try:
        ex.check_case(case, allow_profiles=True)
    except ModelError as exc:
        return {"applicable": False, "reason": str(exc), "checks": []}
    result: dict = {"applicable": True, "checks": []}
    checks = result["checks"]

    if native is None:  # (family, search result) of the native exact model, if the caller has them
        progress(f"  {case.name}: native exact critical speed")
        family_n = speed_family(case)
        crit_n = find_critical_speeds(family_n, case.speed.V_min, case.speed.V_max, n_scan=case.speed.n_scan)
    else:
        family_n, crit_n = native
    progress(f"  {case.name}: Exudyn critical speed")
    t0 = time.perf_counter()
    contact = ex.ContactSettings(k_n=CONTACT_STIFFNESS)
    result["contact"] = {"k_n": contact.k_n, "d_n": contact.d_n, "law": contact.law}
    family_e = ex.ExudynSpeedFamily(case, contact)
    crit_e = find_critical_speeds(family_e, case.speed.V_min, case.speed.V_max, n_scan=case.speed.n_scan)
    result["exudyn_search_wall_time_s"] = time.perf_counter() - t0
    cn, ce = crit_n.critical_speed, crit_e.critical_speed
    if cn is None or ce is None:
        checks.append(check("critical speed, native exact vs Exudyn", None if cn is None else cn.speed,
                             None if ce is None else ce.speed, None, SPEED_RTOL, "m/s"))
        return result
    Vc = cn.speed
    checks.append(check("critical speed, native exact vs Exudyn", cn.speed, ce.speed,
                         abs(ce.speed / cn.speed - 1.0), SPEED_RTOL, "m/s"))
    checks.append(check("hunting frequency at V_cr, native vs Exudyn (linear)", cn.frequency_hz, ce.frequency_hz,
                         abs(ce.frequency_hz / cn.frequency_hz - 1.0), FREQ_RTOL, "Hz"))

    if not isinstance(case.wheelset.profile, ConicalProfile):
        checks.extend(_pose_contact_checks(case, contact, cn, ce, result, progress))

    # eigenvalues, mode by mode
    eig_checks, result["eigen_pairs"] = eigenvalue_checks(family_n, family_e, Vc, EIG_RTOL, ZETA_ATOL)
    checks.extend(eig_checks)
    plot_eigen_comparison(crit_n, crit_e, out / f"{case.name}_eigen_native_vs_exudyn.png", case.name)

    # time responses below and above the critical speed
    model = wheelset_model(case)
    histories = {}
    # Conical treads: y0 = 1 mm, growth window to 3 mm (the cone is linear up to the flange). Real
    # profiles: the contact jumps at +-0.21 mm (S1002) and the equivalent conicity triples by 1 mm,
    # so the linear-regime comparison starts at 0.1 mm and stops at 0.2 mm; the nonlinear (limit
    # cycle) comparison is separate.
    conical = isinstance(case.wheelset.profile, ConicalProfile)
    y0, y_stop = (Y0, Y_STOP) if conical else (PROFILE_Y0, PROFILE_Y_STOP)
    result["time_y0_m"], result["time_y_stop_m"] = y0, y_stop
    runs = (("below", 0.9, None, 5.0), ("above", 1.1, y_stop, 20.0))
    if not conical and not full:
        # the Exudyn model on contact tables runs ~10x slower than real time (Python user
        # functions): behind --full, with the nonlinear-hunting checks
        runs = ()
        result["time_responses"] = "run with --full for profile cases"
    for label, frac, stop, t_end in runs:
        V = frac * Vc
        progress(f"  {case.name}: time responses at {frac:g} V_cr (native, Exudyn)")
        rn = simulate(model, V, [0.0, y0, 0.0], t_end=t_end, y_stop=stop, rtol=1e-8, atol=1e-11 * y0 / Y0)
        re = ex.simulate(case, V, y0, float(rn.t[-1]), contact)
        histories[label] = (rn, re)
        if label == "below":
            err = nrms(rn.t, rn.y, re.t, re.y)
            checks.append(check("time response at 0.9 V_cr, NRMS of y over 5 s", None, None, err, NRMS_MAX,
                                 detail=f"y0 = {y0 * 1e3:g} mm"))
        else:
            fn = dominant_frequency(rn.t, rn.y)
            fe = dominant_frequency(re.t, re.y)
            checks.append(check("hunting frequency at 1.1 V_cr from the time histories", fn, fe,
                                 abs(fe / fn - 1.0), FREQ_RTOL, "Hz",
                                 detail=f"{y0 * 1e3:g} to {y_stop * 1e3:g} mm"))
        result[f"time_{label}"] = {"speed_m_s": V, "t_end_s": float(rn.t[-1]),
                                   "native_wall_s": rn.stats.get("wall_time_s"),
                                   "exudyn_wall_s": getattr(re, "stats", {}).get("wall_time_s")}
    if histories:
        plot_time_histories(histories, out / f"{case.name}_time_native_vs_exudyn.png", case.name)

    # contact-stiffness convergence of the Exudyn critical speed
    base = contact
    factors = (1 / 64, 1 / 16, 1 / 4, 1.0, 4.0) if full else (1 / 16, 1 / 4, 1.0)
    ks, speeds, eig_err = [], [], []
    lam_n = np.linalg.eigvals(family_n.state_matrix(0.8 * Vc))
    for f in factors:
        contact = ex.ContactSettings(k_n=base.k_n * f, d_n=base.d_n, law=base.law)
        progress(f"  {case.name}: Exudyn critical speed with k_n = {contact.k_n:.3g} N/m")
        fam = ex.ExudynSpeedFamily(case, contact)
        r = find_critical_speeds(fam, 0.9 * Vc, 1.1 * Vc, n_scan=8)
        if r.critical_speed is not None:
            ks.append(contact.k_n)
            speeds.append(r.critical_speed.speed)
            # the eigenvalue difference that remains is the contact elasticity: it falls as 1/k_n
            pairs, _ = pair_eigenvalues(lam_n, np.linalg.eigvals(fam.state_matrix(0.8 * Vc)))
            eig_err.append(max(p.relative_error for p in pairs))
    result["stiffness_convergence"] = {"k_n": ks, "critical_speed_m_s": speeds, "native_m_s": Vc,
                                       "worst_eigenvalue_error_at_0.8_V_cr": eig_err}
    if len(ks) >= 2:
        v_inf, c = extrapolate_inverse_stiffness(ks, speeds)
        result["stiffness_convergence"] |= {"extrapolated_m_s": v_inf, "slope_m_s_N_per_m": c,
                                            "extrapolated_vs_native": v_inf / Vc - 1.0}
        plot_stiffness_convergence(ks, speeds, Vc, v_inf, c, out / f"{case.name}_contact_stiffness.png", case.name)
    return result


def _pose_contact_checks(case, contact, cn, ce, result, progress) -> list[dict]:
    """The secondary contact model (full 3-D pose) and the first-order yaw shift (module doc)."""
    import exudyn_models as ex
    from railcore.geometry.profile_contact import ProfileContact
    from railcore.geometry.yawed_contact import first_order_shift, yawed_contact

    progress(f"  {case.name}: Exudyn critical speed with the contact from the full 3-D pose")
    t0 = time.perf_counter()
    fam = ex.ExudynSpeedFamily(case, contact, table="pose")
    cp = find_critical_speeds(fam, 0.9 * cn.speed, 1.1 * cn.speed, n_scan=4).critical_speed
    result["pose_contact"] = {"critical_speed_m_s": None if cp is None else cp.speed,
                              "frequency_hz": None if cp is None else cp.frequency_hz,
                              "vs_exudyn_table": None if cp is None else cp.speed / ce.speed - 1.0,
                              "wall_time_s": time.perf_counter() - t0}
    out = [check("critical speed, native (2-D tables) vs Exudyn (contact from the full 3-D pose)", cn.speed,
                  None if cp is None else cp.speed, None if cp is None else abs(cp.speed / cn.speed - 1.0),
                  POSE_RTOL, "m/s", "secondary contact model")]
    p = case.wheelset.profile
    base = ProfileContact(p.wheel, p.rail, p.layout)
    psi, worst, where = 5e-3, 0.0, ""
    for y in (-5e-3, -2e-3, 0.0, 2e-3, 5e-3):
        c0 = base.solve(y)
        yc = yawed_contact(p.wheel, p.rail, p.layout, y, psi)
        for s in (1, -1):
            p2 = first_order_shift(c0, s, psi)
            err = abs(yc.x(s) / p2 - 1.0)
            if err > worst:
                worst, where = err, f"{'left' if s > 0 else 'right'} wheel at y = {y * 1e3:g} mm"
    out.append(check("contact shift along the rail at 5 mrad yaw, first order (P2) vs trace line", None, None,
                      worst, SHIFT_RTOL, detail=where))
    return out
