"""``railhunt contact CASE_OR_FILE [--json] [--plot DIR]``: the contact functions of a case.

For the rigid wheelset (no yaw) displaced laterally by y, the rolling radii r_l, r_r, the
rolling-radius difference Delta r = r_l - r_r, the contact angles delta_l, delta_r (track
frame), the roll angle phi and the centre height z, the two-point flags, the jumps of the
contact point (y, side, before -> after) and the equivalent conicity against amplitude
(EN 15302, :func:`railcore.conicity.equivalent_conicity` on the table's Delta r; amplitudes
beyond the table are reported as such, never extrapolated).

A bogie, car or trainset gets one summary per distinct wheelset (:func:`vehicle_wheelset_groups`:
the wheelsets with the same profile pair, geometry, static load and creep share one), its creep
coefficients at that wheelset's static load from the vehicle's masses. A wheelset with a different
wheel per side (or different creep data per side) is summarized on its asymmetric pair's table
(:mod:`railcore.geometry.sided_contact`: left wheel on the left rail, right on the right, the same
table both models run on): the table is not odd/even in y, so the summary adds the kinematic
centre y_0 (Delta r(y_0) = 0, where the wheelset rolls without yaw) and the equivalent conicity is
that of the oscillation about it (EN 15302's integration needs no symmetry); its creep coefficients
follow the contact per side, each side with its own material and reduction, at the centred
per-contact load N_0 = W / (cos delta_l + cos delta_r) (both contacts at y = 0, vertical
equilibrium; the roll moment of uneven radii is neglected, a relative error of order
(r_l - r_r) / a).

* Profile cases (``profile = "profiles"``): the case's own contact table
  (``WheelRailProfiles.table()``, y in [-y_max, y_max], n_table entries).
* Conical cases: the same 2-D contact search on the analytic cone
  (:func:`railcore.profiles.conical_wheel`, conicity gamma) over a knife-edge rail
  (:func:`railcore.profiles.knife_edge_rail`) at +-a, tape circle at r_0: the exact cone on
  knife-edge geometry (equal to ``railcore.geometry.cone_knife_edge`` to 1e-16, see
  ``tests/test_profile_contact.py``), over y in [-10, 10] mm with 201 entries (the [profiles]
  defaults). There Delta r = 2 gamma y / (1 - r_0 gamma / a) to first order (the roll of the
  wheelset moves the contacts along the cones), not the textbook 2 gamma y.

The equivalent conicity uses r0 = the rolling radius of the centred wheelset and e = a (half the
distance between the centred contact points); gamma_e does not depend on them, only the wavelength
does.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railcore.case_file import SCHEMA, load_case, require_model_implementation
from railcore.errors import ModelError

#: Table range and size for conical cases (the [profiles] defaults).
CONICAL_Y_MAX = SCHEMA["profiles"]["y_max"].default
CONICAL_N_TABLE = SCHEMA["profiles"]["n_table"].default

#: Spacing of the printed rows, m (the nearest multiple of the table step).
PRINT_STEP = 1.0e-3


def case_contact_table(case):
    """(ContactTable, r0 for the conicity, description dict) of a case."""
    w = case.wheelset
    if w.is_conical:
        from railcore.geometry.profile_contact import contact_table
        from railcore.profiles import TrackLayout, conical_wheel, knife_edge_rail

        y = np.linspace(-CONICAL_Y_MAX, CONICAL_Y_MAX, CONICAL_N_TABLE)
        y[CONICAL_N_TABLE // 2] = 0.0
        layout = TrackLayout(r0=w.r_0, rail_origin=w.a, wheel_origin=w.a, rail_inclination=0.0)
        try:
            table = contact_table(conical_wheel(w.gamma), knife_edge_rail(), layout, y)
        except (ValueError, RuntimeError) as exc:
            raise ModelError(f"{case.origin}: the cone on knife-edge contact search failed: {exc}") from None
        info = {"profile": "conical", "wheel": f"cone, gamma = {w.gamma:g}", "rail": "knife edge",
                "gamma": w.gamma, "a_m": w.a}
        return table, w.r_0, info
    prof = w.profile
    sides = _sides(prof)
    lay = sides[0].layout
    info = {"profile": "profiles", "layout": {"gauge_m": lay.gauge, "gauge_depth_m": lay.gauge_depth,
                                              "rail_inclination_rad": lay.rail_inclination,
                                              "flange_back_distance_m": lay.flange_back_distance, "r0_m": lay.r0}}
    if len(sides) == 1:
        info.update(wheel=prof.wheel_name, rail=prof.rail_name, wheel_path=prof.wheel_path, rail_path=prof.rail_path)
        return prof.table(), prof.rolling_radius, info
    L, R = sides
    info.update(wheel=f"{L.wheel_name} (left), {R.wheel_name} (right)",
                rail=L.rail_name if L.rail_name == R.rail_name else f"{L.rail_name} (left), {R.rail_name} (right)",
                wheel_path=L.wheel_path, rail_path=L.rail_path, wheel_path_right=R.wheel_path,
                rail_path_right=R.rail_path, sided=True)
    # r0 of the conicity: the mean of the two wheels' centred radii (EN 15302 takes one r0)
    return prof.table(), 0.5 * (L.rolling_radius + R.rolling_radius), info


def _sides(profile) -> tuple:
    """(pair,) of a symmetric profile pair, (left pair, right pair) of a sided wheelset."""
    from railcore.vehicle import SidedWheelProfiles

    return (profile.left, profile.right) if isinstance(profile, SidedWheelProfiles) else (profile,)


def _row_indices(y: np.ndarray) -> list[int]:
    mid = y.size // 2
    h = (y[-1] - y[0]) / (y.size - 1)
    stride = max(1, int(round(PRINT_STEP / h)))
    return list(range(mid % stride, y.size, stride))


def _side_dict(sc) -> dict:
    return {"u_wheel_m": sc.u_wheel, "contact_angle_rad": sc.delta, "rolling_radius_m": sc.r}


def _finite(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _side_creeps(case) -> tuple:
    """(left, right) Creep of a case or wheelset view (a suspended case's one Creep on both)."""
    right = getattr(case, "creep_right", None)
    return case.creep, case.creep if right is None else right


def _creep_dict(case, table) -> dict | None:
    """Creep coefficients that follow the contact, per side along the table, at the static load
    (docs/creep_coefficients.md); None when the case has no [material] (on either side) or is
    conical."""
    from railcore.contact_loads import case_creep_coefficients
    from railcore.creep.contact_coefficients import contact_creep_table

    left, right = _side_creeps(case)
    if case.wheelset.is_conical or left.material is None or right.material is None:
        return None
    if len(_sides(case.wheelset.profile)) == 1 and left == right:
        res = case_creep_coefficients(case, table)
        N_ref, f, clamped = res.N_ref, res.f, res.clamped
    else:  # per side: that side's material and reduction at the centred per-contact load
        c = table.contacts[_centre_index(table.y)]
        N_ref = case.wheelset.W / (math.cos(c.left.delta) + math.cos(c.right.delta))
        per_side = [contact_creep_table(table, creep.material, N_ref, creep.reduction, c33_beyond_table="clamp")
                    for creep in (left, right)]
        f = np.stack([per_side[0].f[:, 0], per_side[1].f[:, 1]], axis=1)
        clamped = tuple(e for k, res in enumerate(per_side) for e in res.clamped if e[1] == ("left", "right")[k])
    out = {"normal_load_N": N_ref, "c33_clamped": [{"y_m": y, "side": side} for y, side in clamped]}
    for j, side in enumerate(("l", "r")):
        for k, name in enumerate(("f11_N", "f12_Nm", "f22_Nm2", "f33_N")):
            out[f"{name.split('_')[0]}_{side}_{name.split('_')[1]}"] = f[:, j, k].tolist()
    return out


def _centre_index(y: np.ndarray) -> int:
    """The table's entry at y = 0 (its middle on every case grid)."""
    return int(np.argmin(np.abs(np.asarray(y))))


def kinematic_centre(y: np.ndarray, delta_r: np.ndarray) -> float | None:
    """The lateral position y_0 where Delta r = 0 nearest to y = 0 (linear between entries), m:
    0 for a symmetric pair, the offset of the rolling line for an asymmetric one; None if Delta r
    keeps one sign over the table."""
    y, d = np.asarray(y, float), np.asarray(delta_r, float)
    roots = [float(y[i]) for i in range(y.size) if d[i] == 0.0]
    for i in np.flatnonzero(d[:-1] * d[1:] < 0.0):
        roots.append(float(y[i] - d[i] * (y[i + 1] - y[i]) / (d[i + 1] - d[i])))
    return min(roots, key=abs) if roots else None


def contact_summary(case) -> dict:
    """The JSON object of ``railhunt contact --json``."""
    from railcore.conicity import equivalent_conicity

    table, r0, info = case_contact_table(case)
    y = table.y
    centre = table.contacts[_centre_index(y)]
    e = case.wheelset.a
    y_max = float(min(-y[0], y[-1]))
    amplitudes = [1e-3 * k for k in range(1, int(math.floor(y_max * 1e3 + 1e-9)) + 1)]
    results = equivalent_conicity(y, table.delta_r_diff, r0, e, amplitudes) if amplitudes else ()
    return {
        "case": case.name,
        "origin": case.origin,
        **info,
        "r_0_m": case.wheelset.r_0,
        "centred": {"a_m": e, "contact_angle_rad": 0.5 * (centre.left.delta + centre.right.delta),
                    "rolling_radius_m": 0.5 * (centre.left.r + centre.right.r), "height_m": centre.z,
                    "two_point": bool(centre.left.two_point or centre.right.two_point),
                    "kinematic_centre_m": kinematic_centre(y, table.delta_r_diff)},
        "table": {
            "y_m": y.tolist(),
            "r_l_m": table.r_l.tolist(), "r_r_m": table.r_r.tolist(),
            "rolling_radius_difference_m": table.delta_r_diff.tolist(),
            "contact_angle_l_rad": table.delta_l.tolist(), "contact_angle_r_rad": table.delta_r.tolist(),
            "roll_rad": table.phi.tolist(), "height_m": table.z.tolist(),
            "u_wheel_l_m": table.u_l.tolist(), "u_wheel_r_m": table.u_r.tolist(),
            "two_point_l": table.two_point_l.tolist(), "two_point_r": table.two_point_r.tolist(),
        },
        "printed_rows": _row_indices(y),
        "jumps": [{"y_m": j.y, "side": j.side_name, "y_before_m": j.y_before, "y_after_m": j.y_after,
                   "before": _side_dict(j.before), "after": _side_dict(j.after), "hump_m": j.hump}
                  for j in sorted(table.jumps, key=lambda j: (j.y, j.side))],
        "creep_coefficients": _creep_dict(case, table),
        "equivalent_conicity": {
            "method": "EN 15302, integration of the nonlinear kinematic equation on the table's Delta r",
            "r0_m": r0, "e_m": e,
            "results": [{"amplitude_m": r.amplitude,
                         "equivalent_conicity": _finite(r.conicity) if r.status == "ok" else None,
                         "wavelength_m": _finite(r.wavelength) if r.status == "ok" else None,
                         "status": r.status} for r in results],
        },
    }


def _inclination(angle: float) -> str:
    return f"{angle:.6g} rad (1:{1 / math.tan(angle):.4g})" if angle != 0.0 else "0 (upright rails)"


def print_summary(s: dict) -> None:
    t = s["table"]
    y = np.array(t["y_m"])
    print(f"case        {s['case']}  ({s['profile']}: wheel {s['wheel']}, rail {s['rail']})")
    if s["profile"] == "profiles":
        lay = s["layout"]
        print(f"track       gauge {lay['gauge_m'] * 1e3:g} mm at {lay['gauge_depth_m'] * 1e3:g} mm, rail "
              f"inclination {_inclination(lay['rail_inclination_rad'])}, "
              f"flange-back distance {lay['flange_back_distance_m'] * 1e3:g} mm, r_0 {lay['r0_m'] * 1e3:g} mm")
    else:
        print(f"geometry    gamma {s['gamma']:g}, a {s['a_m']:g} m, r_0 {s['r_0_m']:g} m (exact cone on knife edges)")
    c = s["centred"]
    print(f"centred     a = {c['a_m']:.6f} m, delta0 = {math.degrees(c['contact_angle_rad']):.4f} deg, "
          f"r = {c['rolling_radius_m'] * 1e3:.4f} mm, axle {c['height_m'] * 1e3:.4f} mm above the top of rail"
          + (", two-point within 0.1 mm" if c["two_point"] else ""))
    if s.get("sided"):
        y0 = c["kinematic_centre_m"]
        print("            different wheels per side: " + ("Delta r keeps one sign over the table" if y0 is None else
              f"Delta r = 0 at y_0 = {y0 * 1e3:+.4f} mm (the kinematic centre; Delta r at y = 0: "
              f"{np.interp(0.0, y, t['rolling_radius_difference_m']) * 1e3:+.4f} mm)"))
    print(f"table       {y.size} entries, y from {y[0] * 1e3:g} to {y[-1] * 1e3:g} mm (every "
          f"{(y[1] - y[0]) * 1e3:g} mm; rows below about every {PRINT_STEP * 1e3:g} mm)")
    print(f"{'y (mm)':>8s} {'r_l (mm)':>10s} {'r_r (mm)':>10s} {'Dr (mm)':>9s} {'d_l (deg)':>9s} {'d_r (deg)':>9s} "
          f"{'phi (mrad)':>10s} {'z (mm)':>10s}  two-point")
    for i in s["printed_rows"]:
        flags = ("L" if t["two_point_l"][i] else "") + ("R" if t["two_point_r"][i] else "")
        print(f"{y[i] * 1e3:8.3f} {t['r_l_m'][i] * 1e3:10.4f} {t['r_r_m'][i] * 1e3:10.4f} "
              f"{t['rolling_radius_difference_m'][i] * 1e3:9.4f} {math.degrees(t['contact_angle_l_rad'][i]):9.3f} "
              f"{math.degrees(t['contact_angle_r_rad'][i]):9.3f} {t['roll_rad'][i] * 1e3:10.5f} "
              f"{t['height_m'][i] * 1e3:10.4f}  {flags or '-'}")
    print(f"jumps       {len(s['jumps'])}" + ("" if s["jumps"] else " (the contact point moves continuously)"))
    for j in s["jumps"]:
        b, a = j["before"], j["after"]
        print(f"  y = {j['y_m'] * 1e3:+9.4f} mm, {j['side']:5s} wheel: u {b['u_wheel_m'] * 1e3:+7.2f} -> "
              f"{a['u_wheel_m'] * 1e3:+7.2f} mm, delta {math.degrees(b['contact_angle_rad']):6.2f} -> "
              f"{math.degrees(a['contact_angle_rad']):6.2f} deg, r {b['rolling_radius_m'] * 1e3:.3f} -> "
              f"{a['rolling_radius_m'] * 1e3:.3f} mm")
    cc = s.get("creep_coefficients")
    if cc:
        for side, tag in (("left", "l"), ("right", "r")) if s.get("sided") else (("left", "l"),):
            print(f"creep coefficients following the contact (Hertz + Kalker at each entry, {side} wheel, at "
                  f"N0 = {cc['normal_load_N'] / 1e3:.3f} kN; docs/creep_coefficients.md)")
            print(f"{'y (mm)':>8s} {'f11 (MN)':>10s} {'f12 (kN m)':>11s} {'f22 (N m2)':>11s} {'f33 (MN)':>10s}")
            for i in s["printed_rows"]:
                clamped = any(abs(c["y_m"] - y[i]) < 1e-12 and c["side"] == side for c in cc["c33_clamped"])
                print(f"{y[i] * 1e3:8.3f} {cc[f'f11_{tag}_N'][i] / 1e6:10.4f} {cc[f'f12_{tag}_Nm'][i] / 1e3:11.3f} "
                      f"{cc[f'f22_{tag}_Nm2'][i]:11.3f} {cc[f'f33_{tag}_N'][i] / 1e6:10.4f}"
                      + ("  (C33 at the edge of Kalker's table)" if clamped else ""))
    ec = s["equivalent_conicity"]
    print(f"equivalent conicity (EN 15302, r0 = {ec['r0_m']:.6g} m, e = {ec['e_m']:.6g} m)")
    print(f"{'amplitude (mm)':>15s} {'gamma_e (-)':>12s} {'wavelength (m)':>15s}  status")
    for r in ec["results"]:
        if r["status"] == "ok":
            lam = "inf" if r["wavelength_m"] is None else f"{r['wavelength_m']:.3f}"
            print(f"{r['amplitude_m'] * 1e3:15.3f} {r['equivalent_conicity']:12.5f} {lam:>15s}  ok")
        else:
            print(f"{r['amplitude_m'] * 1e3:15.3f} {'-':>12s} {'-':>15s}  {r['status']} (not extrapolated)")


@dataclass(frozen=True)
class WheelsetView:
    """One wheelset of a bogie, car or trainset as :func:`contact_summary` reads a case: its name
    (``<case>.w1``), the case's origin, the wheelset (its profile and static load W from the
    vehicle's masses), its left contact's creep data and, when it differs, its right one's."""

    name: str
    origin: str
    wheelset: object
    creep: object
    creep_right: object = None


def vehicle_wheelset_groups(case) -> list[tuple[tuple[str, ...], WheelsetView]]:
    """The distinct wheelsets of a vehicle case, each with the names of the wheelsets alike
    (same profile pair or pairs, geometry, load and creep): one contact summary serves them all.
    A wheelset whose two contacts differ (profile or creep) is its own group, summarized on its
    asymmetric table (module docstring)."""
    vehicle = case.vehicle
    groups: dict = {}
    for j, w in enumerate(vehicle.wheelsets, start=1):
        creep = vehicle.creep[j - 1]
        key = (repr(w), repr(creep.left), repr(creep.right))
        if key not in groups:
            right = None if creep.right == creep.left else creep.right
            groups[key] = ([], WheelsetView(f"{case.name}.w{j}", case.origin, w, creep.left, right))
        groups[key][0].append(f"w{j}")
    return [(tuple(names), view) for names, view in groups.values()]


def plot_summary(s: dict, out: Path) -> list[Path]:
    """PNGs of Delta r, the contact angles and the roll angle against y, and gamma_e against amplitude."""
    from validation.plots import plot_contact_summary

    return list(plot_contact_summary(s, out))


def run(args) -> int:
    """The ``railhunt contact`` command (``args.case``, ``args.json``, ``args.plot``)."""
    from validation.cli_common import check_output_dir

    out = None if args.plot is None else check_output_dir("--plot", args.plot)  # before the contact search
    case = load_case(args.case)
    if getattr(case, "vehicle", None) is None:
        summaries = [((), contact_summary(require_model_implementation(case, "contact")))]
    else:
        summaries = [(names, contact_summary(view)) for names, view in vehicle_wheelset_groups(case)]
    for _, summary in summaries:
        if out is not None:
            plot_summary(summary, out)
    if args.json:
        if not summaries[0][0]:
            print(json.dumps(summaries[0][1], allow_nan=False))
        else:  # a vehicle: one summary per distinct wheelset, with the wheelsets it stands for
            print(json.dumps({"case": case.name, "origin": case.origin, "model": case.model,
                              "wheelsets": [{"wheelsets": list(n), **s} for n, s in summaries]}, allow_nan=False))
    else:
        for names, summary in summaries:
            if names:
                print(f"== {case.name}: wheelset{'s' if len(names) > 1 else ''} {', '.join(names)}")
            print_summary(summary)
        if args.plot:
            print(f"plots written to {args.plot}")
    return 0
