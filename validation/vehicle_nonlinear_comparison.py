"""Native against Exudyn on the time responses and the nonlinear hunting of a bogie or car on real
profiles (``railhunt validate --full``).

Checks (the vehicle tolerances, those of the suspended wheelset's comparisons:
:mod:`validation.exudyn_comparison`, :mod:`validation.nonlinear_comparison`):

- the time response at 0.9 of the native linear critical speed V_lin, linear creep, from
  0.1 mm on w1 (inside S1002/UIC60's central contact, as the suspended wheelset's profile
  comparison) for 5 s, Exudyn at the 0.25 ms step of the nonlinear runs: NRMS of every
  wheelset's lateral displacement within 3 % on the native output grid;
- the nonlinear critical speed within 1 %, as a bracket: the native one by bisection from 5 mm on
  w1 over [0.3, 0.9] V_lin (10 s runs on 2 s windows, the profile defaults of
  ``railhunt nonlinear-speed``; widened once to [0.09, 0.3] V_lin when the run at 0.3 V_lin
  already hunts, as the high-speed car's tread cycle does); then one Exudyn run at V_nl,native (1 - 1 %) and one at
  V_nl,native (1 + 1 %). The Exudyn fold lies within 1 % of the native one exactly when the
  first decays and the second persists; the check then records the bound, 1 %, as its error (a
  bisection to the 0.5 % width of the native one would cost an hour of Exudyn runs per bogie;
  two runs decide the tolerance);
- the limit cycle at 1.1 V_nl,native: amplitude of w1.y within 3 %, hunting frequency within 1 %.

Both models with the case's contact forces (``railhunt nonlinear-speed``'s
:func:`validation.nonlinear_cli.make_simulator`: the native compiled engine at rtol 1e-8; Exudyn at
k_n = 4e10 N/m, the linear comparison's, and the generalized-alpha step of 0.25 ms for tabulated
profiles). Every run is kept in ``<case>_nonlinear_store.json`` in the report folder: an
interrupted ``validate --full`` resumes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from validation.compare import check, nrms
from validation.exudyn_comparison import CONTACT_STIFFNESS, NRMS_MAX, PROFILE_Y0
from validation.nonlinear_comparison import (NATIVE_BRACKET, NL_SPEED_RTOL, NL_T_END, NL_WINDOW, NL_Y0, cycle_checks,
                                             native_search)

TIME_FRACTION = 0.9      #: x V_lin, the linear-creep time response
TIME_T_END = 5.0         #: s
#: s, Exudyn's step in the linear-creep time response: the nonlinear runs' step on profiles
#: (exudyn_vehicle_simulator). At 1 ms the step's own error reached the tolerance on the
#: high-speed car at 337 m/s (NRMS of w3, w4 3.1-3.2 %; 1.4 % at 0.25 ms; docs/vehicle_model.md)
TIME_STEP = 2.5e-4
CYCLE_FRACTION = 1.1     #: x V_nl,native, the compared limit cycle


def applicable(case) -> str | None:
    """Why the nonlinear vehicle comparison cannot run on ``case`` (None when it can)."""
    from railcore.parameters import WheelRailProfiles

    if getattr(case, "model", None) == "trainset":
        return ("trainsets: an Exudyn trainset run costs about N cars' (hours per comparison on real profiles); "
                "tests/test_nonlinear_trainset.py compares the two simulators on a cone trainset")
    if not all(isinstance(w.profile, WheelRailProfiles) for w in case.vehicle.wheelsets):
        return "cone vehicles: the linear checks and tests/test_vehicle_cross_validation.py cover them"
    return None


def _simulators(case):
    from exudyn_models.nonlinear_simulator import exudyn_vehicle_simulator
    from exudyn_models.wheelset import ContactSettings
    from validation.nonlinear_cli import contact_forces_of, make_simulator

    native = make_simulator(case, "native", 1e-8)
    exudyn = exudyn_vehicle_simulator(case, contact_forces_of(case), contact=ContactSettings(k_n=CONTACT_STIFFNESS))
    return native, exudyn


def time_response_checks(case, V_lin: float, progress=print) -> tuple[list[dict], dict]:
    """NRMS of every wheelset's y, native against Exudyn, at 0.9 V_lin with linear creep."""
    import exudyn_models.vehicle as ev
    from exudyn_models.wheelset import ContactSettings
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.simulation import simulate
    from railcore.contact_model import ContactForceModel

    V = TIME_FRACTION * V_lin
    progress(f"  {case.name}: time responses at {TIME_FRACTION:g} V_lin = {V:.3f} m/s, linear creep (native, Exudyn)")
    linear = ContactForceModel()
    rn = simulate(vehicle_model(case, forces=linear), V, y0=PROFILE_Y0, t_end=TIME_T_END, rtol=1e-8,
                  atol=1e-11 * PROFILE_Y0 / 1e-3, engine="compiled")
    re = ev.simulate(case, V, PROFILE_Y0, TIME_T_END, ContactSettings(k_n=CONTACT_STIFFNESS), step=TIME_STEP,
                     forces=linear)
    errors = {w: nrms(rn.t, rn.q[rn.coordinates.index(f"{w}.y")], re.t, re.y[w]) for w in rn.wheelsets}
    worst = max(errors, key=errors.get)
    checks = [check(f"time response at {TIME_FRACTION:g} V_lin, NRMS of every wheelset's y over {TIME_T_END:g} s",
                    None, None, errors[worst], NRMS_MAX,
                    detail=f"linear creep, y0 = {PROFILE_Y0 * 1e3:g} mm on w1; largest: {worst} "
                           + ", ".join(f"{w} {e:.2%}" for w, e in errors.items()))]
    history = {"speed_m_s": V, "t": rn.t, "native": rn.q[rn.coordinates.index("w1.y")], "exudyn_t": re.t,
               "exudyn": re.y["w1"]}
    return checks, {"speed_m_s": V, "nrms": errors, "history": history}


def compare_vehicle_nonlinear(case, out: Path, V_lin: float | None, progress=print, run_progress=None) -> dict:
    """The time-response and nonlinear checks of a bogie or car on real profiles; plot and store
    in ``out``. Returns ``{"checks": [...], ...}`` (figures in m/s, m, Hz)."""
    from railcore.nonlinear_speed import ResultStore, run_speed
    from validation.nonlinear_cli import contact_forces_summary

    result: dict = {"checks": []}
    checks = result["checks"]
    why = applicable(case)
    if why is not None:
        result["not_run"] = why
        return result
    if V_lin is None:
        checks.append(check("nonlinear critical speed, native vs Exudyn", None, None, None, NL_SPEED_RTOL, "m/s",
                            "no linear critical speed to place the runs"))
        return result
    result["contact_forces"] = contact_forces_summary(case)[0]
    result["settings"] = {"y0_m": NL_Y0, "t_end_s": NL_T_END, "window_s": NL_WINDOW, "k_n": CONTACT_STIFFNESS}
    time_checks, result["time_response"] = time_response_checks(case, V_lin, progress)
    checks.extend(time_checks)

    native, exudyn = _simulators(case)
    store = ResultStore(out / f"{case.name}_nonlinear_store.json")

    nat = native_search(case.name, native, V_lin, store, progress, run_progress)
    if nat.status == "hunting_at_V_min":
        # yaw dampers can keep V_lin far above the fold of a small tread cycle (the high-speed car:
        # 0.19 V_lin): the bracket is widened downward once, by the same ratio, from the runs kept
        progress(f"  {case.name}: hunting at {NATIVE_BRACKET[0]:g} V_lin")
        nat = native_search(case.name, native, V_lin, store, progress, run_progress,
                            bracket=(NATIVE_BRACKET[0] ** 2, NATIVE_BRACKET[0]))
    result["native_bisection"] = nat.to_dict()
    if nat.speed is None:
        checks.append(check("nonlinear critical speed, native vs Exudyn", None, None, None, NL_SPEED_RTOL, "m/s",
                            f"native search: {nat.status}"))
        return result
    runs = _bracket_runs(case.name, exudyn, nat.speed, store, progress, run_progress)
    V = nat.speed * CYCLE_FRACTION
    progress(f"  {case.name}: Exudyn run at {V:.3f} m/s (cycle)")
    runs["cycle"] = run_speed(exudyn, V, NL_Y0, NL_T_END, NL_WINDOW, store=store, run_progress=run_progress)
    lo, hi = runs["lower"], runs["upper"]
    bracketed = _bracketed(runs)
    checks.append(check("nonlinear critical speed, native vs Exudyn (Exudyn runs at V_nl,native -+ 1 %)",
                        nat.speed, None, NL_SPEED_RTOL if bracketed else None, NL_SPEED_RTOL, "m/s",
                        f"native bisection {nat.status}, bracket {nat.bracket[0]:.3f} .. {nat.bracket[1]:.3f} m/s; "
                        f"Exudyn {lo.verdict} at {lo.speed:.3f}, {hi.verdict} at {hi.speed:.3f} m/s"))
    V_cycle = runs["cycle"].speed
    progress(f"  {case.name}: native run at {V_cycle:.3f} m/s (cycle)")
    vn, ve = run_speed(native, V_cycle, NL_Y0, NL_T_END, NL_WINDOW, store=store, run_progress=run_progress), runs["cycle"]
    checks.extend(cycle_checks(f"{CYCLE_FRACTION:g} V_nl (w1.y)", vn, ve,
                               f"{V_cycle:.3f} m/s = {CYCLE_FRACTION:g} V_nl,native"))
    result["exudyn_runs"] = {k: v.to_dict() for k, v in runs.items()}
    result["native_cycle"] = vn.to_dict()
    png = out / f"{case.name}_nonlinear_native_vs_exudyn.png"
    plot_vehicle_nonlinear(case.name, nat, runs, vn, result["time_response"]["history"], png)
    result["plot"] = png.name
    result["time_response"].pop("history")
    return result


def exudyn_bracket(case, V_nl_native: float, store_path: Path, progress=print, run_progress=None) -> dict:
    """The two Exudyn runs of the nonlinear critical-speed check at V_nl,native (1 -+ 1 %) for any
    vehicle case, trainsets included (which ``validate --full`` leaves out for their cost): the
    comparison's Exudyn simulator (k_n 4e10 N/m, 0.25 ms on profiles), from :data:`NL_Y0` on the
    leading wheelset, :data:`NL_T_END` s runs on :data:`NL_WINDOW` s windows, each kept in the
    resume store ``store_path``. Returns the verdicts and whether they bracket the fold (the
    first decays, the second persists: the Exudyn fold lies within 1 % of the native one)."""
    from railcore.nonlinear_speed import ResultStore

    if not V_nl_native > 0:
        raise ValueError(f"V_nl_native: got {V_nl_native!r} m/s, expected > 0")
    _, exudyn = _simulators(case)
    runs = _bracket_runs(case.name, exudyn, V_nl_native, ResultStore(store_path), progress, run_progress)
    for r in runs.values():
        progress(f"    {r.speed:.3f} m/s: {r.verdict}, amplitude {r.amplitude:.4g} m, rms ratio {r.ratio:.4f}")
    return {"V_nl_native": V_nl_native, "runs": {k: v.to_dict() for k, v in runs.items()},
            "bracketed": _bracketed(runs)}


def _bracket_runs(name: str, exudyn, V_nl_native: float, store, progress, run_progress) -> dict:
    """The Exudyn runs at V_nl,native (1 -+ :data:`NL_SPEED_RTOL`), "lower" and "upper", from
    :data:`NL_Y0` over :data:`NL_T_END` s on :data:`NL_WINDOW` s windows, each kept in ``store``."""
    from railcore.nonlinear_speed import run_speed

    runs = {}
    for label, V in (("lower", V_nl_native * (1 - NL_SPEED_RTOL)), ("upper", V_nl_native * (1 + NL_SPEED_RTOL))):
        progress(f"  {name}: Exudyn run at {V:.3f} m/s ({label})")
        runs[label] = run_speed(exudyn, V, NL_Y0, NL_T_END, NL_WINDOW, store=store, run_progress=run_progress)
    return runs


def _bracketed(runs: dict) -> bool:
    """Whether the lower run decays and the upper persists: the Exudyn fold within the bracket."""
    return runs["lower"].verdict == "decaying" and runs["upper"].verdict == "persisting"


def plot_vehicle_nonlinear(name: str, native_search, exudyn_runs: dict, native_cycle, history: dict, path: Path) -> None:
    """Two panels: the linear-creep time response of w1.y (native line, Exudyn dashed), and the
    amplitudes of every run against speed (native bisection and cycle; Exudyn's three runs)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    a1.plot(history["t"], np.asarray(history["native"]) * 1e3, lw=1.2, label="native")
    a1.plot(history["exudyn_t"], np.asarray(history["exudyn"]) * 1e3, "--", lw=1.2, label="Exudyn")
    a1.set(xlabel="t (s)", ylabel="w1 lateral y (mm)",
           title=f"linear creep at {history['speed_m_s']:.2f} m/s")
    a1.legend()
    a1.grid(alpha=0.3)

    def points(verdicts, marker, colour, label):
        for k, v in enumerate(verdicts):
            failed = v.verdict == "failed"
            a2.plot(v.speed, 0.0 if failed else v.amplitude * 1e3, "x" if failed else marker,
                    mfc="none" if v.verdict == "decaying" else colour, color="red" if failed else colour, ms=8,
                    label=label if k == 0 else None)

    points(list(native_search.verdicts) + [native_cycle], "o", "C0", "native (filled: persisting)")
    points(list(exudyn_runs.values()), "s", "C1", "Exudyn (filled: persisting)")
    if native_search.speed is not None:
        a2.axvline(native_search.speed, color="C0", lw=0.8, ls=":", label=f"native V_nl {native_search.speed:.2f} m/s")
    title = "runs from 5 mm on w1"
    if native_search.speed is not None:  # the compared runs sit within 10 % of the fold: zoom there
        lo, hi = 0.85 * native_search.speed, 1.15 * native_search.speed
        outside = sum(not lo <= v.speed <= hi for v in native_search.verdicts)
        a2.set_xlim(lo, hi)
        a2.set_ylim(bottom=-0.05, top=1.3 * max([v.amplitude * 1e3 for v in list(exudyn_runs.values()) + [native_cycle]
                                                 if v.verdict != "failed"] + [0.1]))
        title += f" (near V_nl; {outside} native runs outside)" if outside else ""
    a2.set(xlabel="V (m/s)", ylabel="max |w1.y| over the last window (mm)", title=title)
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    fig.suptitle(f"{name}: native vs Exudyn, time response and nonlinear hunting")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


__all__ = ["applicable", "compare_vehicle_nonlinear", "exudyn_bracket", "plot_vehicle_nonlinear",
           "time_response_checks"]


def main(argv=None) -> int:
    """``python -m validation.vehicle_nonlinear_comparison CASE --native-speed V --store FILE``:
    :func:`exudyn_bracket`, resumable; prints the verdicts and the JSON."""
    import argparse
    import json

    from railcore.case_file import load_case

    ap = argparse.ArgumentParser(description="the two Exudyn runs at V_nl,native (1 -+ 1 %) of a vehicle case")
    ap.add_argument("case", help="built-in case name or TOML file")
    ap.add_argument("--native-speed", type=float, required=True, help="native nonlinear critical speed, m/s")
    ap.add_argument("--store", type=Path, required=True, help="resume store (JSON)")
    a = ap.parse_args(argv)
    result = exudyn_bracket(load_case(a.case), a.native_speed, a.store)
    print(json.dumps(result, indent=1, default=str))
    return 0 if result["bracketed"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
