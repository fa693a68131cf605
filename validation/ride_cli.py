"""``railhunt ride``: ride comfort (EN 12299) and running stability (EN 14363) of a bogie or car on
irregular track, per speed, on the native or the Exudyn model (``docs/ride_quality.md``, "The
ride command").

    railhunt ride CASE --speed V [--speeds V1 V2 ...] --track SPEC [--length L] [--seed S]
                  [--band LMIN LMAX] [--model native|exudyn] [--report DIR] [--json]

Speeds in m/s as in the other commands, or with a ``km/h`` suffix (``--speeds 160km/h 200km/h``).
SPEC is a spectrum of :data:`railcore.track_irregularity.SPECTRA` (a realization of ``--length``
m, default :data:`DEFAULT_LENGTH`, over the wavelengths ``--band``, default 3-70 m, with the phases
of ``--seed``) or a measured CSV file (:func:`railcore.track_irregularity.read_irregularity_csv`).
Each run is a constant-speed run of the leading wheelset over the length (``length / V`` s) from a
centred start on perfect track, the irregularities faded in over ``--fade-in`` m
(:func:`railcore.track_input.track_input`); the assessment (:func:`validation.ride.assess_run`)
leaves out the time until the last wheelset is past the fade-in.

Progress on stderr: a line per finished speed and, during a run that lasts more than 3 s, its
simulated time and estimated remaining time. Every finished speed (assessment, curves, or the
failure) is kept in the store (``--store FILE``; with ``--report DIR`` by default
``DIR/<case>_ride_<model>_store.json``; without either, nothing is kept) under a
fingerprint of the case, contact forces, model settings, the track's samples and the assessment
settings, and re-used when the same command runs again (a sweep resumes after Ctrl-C). With
``--report`` the plots
(:mod:`validation.ride_plots`), ``<case>_ride_<model>.json`` and ``<case>_ride_<model>.md`` go
there too, with the native linear and nonlinear critical speeds of the vehicle
(:func:`validation.api.critical_speed`, :func:`validation.api.nonlinear_critical_speed`; cached in
the store) unless ``--no-critical-speeds``.

Exit codes: 0 every speed ran and was assessed; 1 a run failed (each named: flange climb or
numerical failure, with speed and time) or could not be assessed; 2 bad input; 130 interrupted.
A criterion that fails is a result, not a failure of the command (exit 0).
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

from railcore.errors import ModelError
from railcore.parameters import KMH_PER_M_S
from validation.ride import CRITERIA, criterion_ratio, failing_speed  # noqa: F401 - re-exported
from validation.ride_runs import (DEFAULT_FADE_IN, DEFAULT_LENGTH, DEFAULT_RTOL, RideRunner,  # noqa: F401
                                  RideStore, RunFailure, SpeedResult, TrackSpec, _Failed, build_track, run_sweep)
from validation.cli_common import (EXIT_FAILED, EXIT_OK, ExtendAction, Interrupted, ProgressPrinter, UsageError,
                                   check_output_dir, check_output_file)



# ----------------------------------------------------------------------------- options
def speed_value(text: str) -> float:
    """A speed option: m/s (``55.6``) or km/h with its unit (``200km/h``, ``200kmh``), > 0."""
    import argparse

    raw = text.strip().lower().replace(" ", "")
    scale = 1.0
    for suffix in ("km/h", "kmh", "m/s"):
        if raw.endswith(suffix):
            raw, scale = raw[: -len(suffix)], (1.0 / KMH_PER_M_S if suffix != "m/s" else 1.0)
            break
    try:
        v = float(raw) * scale
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a speed in m/s (55.6) or km/h (200km/h)") from None
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a speed > 0")
    return v


def add_ride_arguments(p) -> None:
    """Options of ``railhunt ride`` on the argparse sub-parser ``p``."""
    from railcore.track_irregularity import SPECTRA

    p.add_argument("case", help="built-in case name or TOML file (a bogie or a car)")
    p.add_argument("--speed", type=speed_value, nargs="+", action=ExtendAction, default=None,
                   help="speed(s), m/s or with a km/h suffix (200km/h); repeated: accumulate")
    p.add_argument("--speeds", type=speed_value, nargs="+", action=ExtendAction, default=None, dest="speeds",
                   help="more speeds (as --speed)")
    p.add_argument("--track", required=True, metavar="SPEC",
                   help=f"a spectrum ({', '.join(SPECTRA)}) or a measured CSV file (distance_m, then "
                        "alignment_mm, level_mm, cross_level_mrad, gauge_mm: any of them)")
    p.add_argument("--length", type=float, help=f"track length run, m (default {DEFAULT_LENGTH:g} for a spectrum, "
                                                "the file's length for a file)")
    p.add_argument("--seed", type=int, help="seed of the realization's phases (spectrum only; default 0)")
    p.add_argument("--band", type=float, nargs=2, metavar=("LMIN", "LMAX"),
                   help="wavelength band of the realization, m (spectrum only; default 3 70)")
    p.add_argument("--fade-in", type=float, default=DEFAULT_FADE_IN,
                   help=f"ramp from perfect to irregular track at the start, m (default {DEFAULT_FADE_IN:g})")
    p.add_argument("--model", choices=("native", "exudyn"), default="native",
                   help="native DeNOC model (default; compiled on profile cases) or the Exudyn model")
    p.add_argument("--vertical-weighting", choices=("Wb", "Wb_env12299"), default="Wb",
                   help="EN 12299's vertical weighting: ISO 2631-4 / ISO 8041 Wb (default) or the ENV 12299 "
                        "variant of the open implementations (docs/ride_quality.md)")
    p.add_argument("--f0", type=float, help="hunting frequency of the EN 14363 band-pass, Hz (default: the "
                                            "spectrum peak of each signal in 2.5-15 Hz)")
    p.add_argument("--y0", type=float, default=0.0, help="initial lateral offset of w1, m (default 0)")
    p.add_argument("--rtol", type=float, default=DEFAULT_RTOL,
                   help=f"native integrator relative tolerance, atol = rtol x 1e-3 (default {DEFAULT_RTOL:g}: N_MV "
                        "within 1.2e-5 and the EN 14363 ratios within 6e-4 of rtol 1e-8 on the built-in cars on "
                        "german_high, docs/ride_quality.md)")
    p.add_argument("--report", metavar="DIR", help="folder for the store (resume), plots, JSON and Markdown")
    p.add_argument("--store", metavar="FILE", help="resume store (default DIR/<case>_ride_<model>_store.json with "
                                                   "--report, none without)")
    p.add_argument("--no-critical-speeds", action="store_true",
                   help="with --report: leave out the linear and nonlinear critical speeds (native; 10-30 s)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--debug", action="store_true", help="show tracebacks")


# ----------------------------------------------------------------------------- summary
def critical_speeds(case, store: RideStore | None, progress=None) -> dict:
    """The native linear critical speed (first crossing, its frequency) and the nonlinear one
    (bisection with the ``nonlinear-speed`` defaults), m/s; cached in the store by the case."""
    from validation.api import critical_speed, nonlinear_critical_speed

    key = hashlib.sha256(repr((case.name, case.vehicle, case.contact_forces)).encode()).hexdigest()[:16]
    if store is not None and key in store.data["critical_speeds"]:
        return store.data["critical_speeds"][key]
    if progress:
        progress("critical speeds of the vehicle (native): linear, then nonlinear by bisection")
    lin = critical_speed(case)
    c = lin.critical_speed
    out = {"linear_m_s": None if c is None else c.speed, "linear_frequency_hz": None if c is None else c.frequency_hz,
           "nonlinear_m_s": None, "nonlinear_status": "not run"}
    if c is not None:
        nl = nonlinear_critical_speed(case)
        out |= {"nonlinear_m_s": nl.speed, "nonlinear_status": nl.status}
    if store is not None:
        store.data["critical_speeds"][key] = out
        store._write()
    return out


def summary(case, runner: RideRunner, results, crit: dict | None) -> dict:
    from validation.provenance import provenance
    from validation.ride import UNVERIFIED

    fails = {}
    for key, label in CRITERIA:
        first, crossing = failing_speed(results, key)
        fails[key] = {"label": label, "first_failing_m_s": first, "limit_crossing_m_s": crossing}
    return {"case": case.name, "model": runner.model_name, "track": runner.track.to_json(),
            "contact_forces": runner.forces.to_dict(), "model_settings": list(map(str, runner.settings)),
            "speeds": [r.to_json() for r in results], "criteria": fails, "critical_speeds": crit,
            "n_failed": sum(r.failure is not None for r in results), "unverified": list(UNVERIFIED),
            "provenance": provenance().to_dict()}


def format_table(case, runner: RideRunner, results, crit: dict | None) -> list[str]:
    """The text table of the command (and the Markdown report's body)."""
    from validation.ride import UNVERIFIED

    lines = [f"case        {case.name}  (model {runner.model_name}; track {runner.track.irregularity.source}, "
             f"{runner.track.length:g} m, fade-in {runner.track.track.fade_in:g} m)",
             *_floor_line(results), "",
             f"{'V (m/s)':>8s} {'km/h':>6s} {'N_MV':>6s} {'scale':>17s} {'Wz y':>5s} {'Wz z':>5s} "
             f"{'aY95 (m/s2)':>11s} {'aZ95':>6s} {'SumY/lim':>8s} {'f0 (Hz)':>7s} {'frame/lim':>9s}  verdicts (N_MV, Wz, normal, simplified)"]
    for r in results:
        head = f"{r.speed:8.3f} {r.speed * KMH_PER_M_S:6.1f}"
        if r.failure is not None:
            lines.append(f"{head}  FAILED: {r.failure.describe()}")
            continue
        a = r.assessment
        worst = max(a.comfort, key=lambda p: p.N_MV) if a.comfort else None
        nmv = "-" if worst is None else f"{worst.N_MV:6.3f} {worst.scale + ' (' + worst.point + ')':>17s}"
        wz = "-" if worst is None else (f"{max(p.wz_lateral[1] for p in a.comfort):5.2f} "
                                        f"{max(p.wz_vertical[1] for p in a.comfort):5.2f}")
        a95 = "-" if worst is None else f"{max(p.a95[1] for p in a.comfort):11.4f} {max(p.a95[2] for p in a.comfort):6.4f}"
        n = max(a.normal, key=lambda c: c.ratio) if a.normal else None
        s = max(a.simplified, key=lambda c: c.ratio) if a.simplified else None
        nt = "-" if n is None else f"{n.ratio:8.3f} {n.f0:7.2f}"
        st = "-" if s is None else f"{s.ratio:9.3f}"
        v = a.verdicts()
        lines.append(f"{head} {nmv} {wz} {a95} {nt} {st}  {', '.join(v[k] for k, _ in CRITERIA)}")
    lines.append("")
    if crit:
        fr = crit.get("linear_frequency_hz")
        lines.append(f"native linear critical speed {_speed(crit.get('linear_m_s'))}"
                     f"{'' if fr is None else f' (f {fr:.2f} Hz)'}; nonlinear {_speed(crit.get('nonlinear_m_s'))} "
                     f"({crit.get('nonlinear_status')})")
    for key, label in CRITERIA:
        first, crossing = failing_speed(results, key)
        if first is None:
            lines.append(f"{label}: passes at every speed run")
        else:
            x = "" if crossing is None else f", limit crossed at about {_speed(crossing)} (interpolated)"
            lines.append(f"{label}: fails from {_speed(first)}{x}")
    failed = [r.failure.kind for r in results if r.failure is not None]
    if failed:
        kinds = ", ".join(f"{k.replace('_', ' ')} {failed.count(k)}" for k in sorted(set(failed)))
        lines.append(f"{len(failed)} of {len(results)} speeds FAILED ({kinds}): exit code 1")
    lines += ["", "Unverified (docs/ride_quality.md): " + "; ".join(UNVERIFIED) + "."]
    return lines


def _floor_line(results) -> list[str]:
    points = next((r.assessment.comfort for r in results if r.assessment is not None and r.assessment.comfort), ())
    if not points:
        return ["no carbody: no floor points, EN 12299 and Sperling not assessed"]
    where = ", ".join(f"{p.point} x = {p.position[0]:g} m" for p in points)
    return [f"floor points ({where}) on the centreline (lateral offset {points[0].position[1]:g} m), "
            f"{points[0].position[2]:g} m above the rail"]


def _speed(v) -> str:
    return "-" if v is None else f"{v:.2f} m/s ({v * KMH_PER_M_S:.0f} km/h)"


# ----------------------------------------------------------------------------- the command
def cmd_ride(args) -> int:
    """``railhunt ride``: the sweep, its table or JSON, and with --report the store, plots, files."""
    from railcore.case_file import load_case, require_model_implementation
    from validation.ride import RideSettings

    speeds = sorted(set([*(args.speed or []), *(args.speeds or [])]))
    if not speeds:
        raise UsageError("ride: give at least one speed (--speed V or --speeds V1 V2 ...)")
    if not (math.isfinite(args.rtol) and 0.0 < args.rtol < 1.0):
        raise UsageError(f"--rtol: got {args.rtol!r}, expected 0 < value < 1")
    if not (math.isfinite(args.y0) and abs(args.y0) <= 0.02):
        raise UsageError(f"--y0: got {args.y0!r} m, expected |y0| <= 0.02 m")
    out = check_output_dir("--report", args.report) if args.report else None
    if args.store:
        check_output_file("--store", args.store)
    try:
        RideSettings(vertical_weighting=args.vertical_weighting, f0=args.f0)
    except ValueError as exc:
        raise UsageError(f"--f0: {exc}") from None
    track = build_track(args.track, length=args.length, seed=args.seed, band=args.band, fade_in=args.fade_in)
    case = require_model_implementation(load_case(args.case))
    if getattr(case, "vehicle", None) is None or case.model not in ("bogie", "car"):
        raise ModelError(f"{case.origin}: 'railhunt ride' runs bogies and cars (model 'bogie' or 'car'); "
                         f"this case is {getattr(case, 'model', 'a suspended wheelset')!r}")
    try:
        runner = RideRunner(case, args.model, track, y0=args.y0, rtol=args.rtol)
    except ModelError as exc:
        raise UsageError(f"--model {args.model}: {exc}") from None

    def settings_of(V):
        return RideSettings(vertical_weighting=args.vertical_weighting, f0=args.f0,
                            t_skip=runner.t_skip_distance / V)

    store_path = Path(args.store) if args.store else (None if out is None else
                                                      out / f"{case.name}_ride_{args.model}_store.json")
    store = None if store_path is None else RideStore(store_path)
    printer = ProgressPrinter()
    try:
        results = run_sweep(runner, speeds, settings_of, store=store, progress=printer.line, run_progress=printer)
        crit = None
        if out is not None and not args.no_critical_speeds:
            crit = critical_speeds(case, store, printer.line)
    except KeyboardInterrupt:
        printer.clear()
        kept = "" if store is None else f"; {len(store)} finished speed(s) kept in {store_path} (re-run to resume)"
        raise Interrupted(f"ride interrupted{kept}") from None
    doc = summary(case, runner, results, crit)
    lines = format_table(case, runner, results, crit)
    if out is not None:
        from validation.ride_plots import plot_ride

        figures = plot_ride(case.name, args.model, results, crit, out)
        doc["figures"] = [str(p.name) for p in figures]
        (out / f"{case.name}_ride_{args.model}.json").write_text(json.dumps(doc, indent=1))
        md = [f"# Ride comfort and running stability: {case.name} ({args.model})", "", "```", *lines, "```", ""]
        md += [f"![{p.stem}]({p.name})" for p in figures]
        (out / f"{case.name}_ride_{args.model}.md").write_text("\n".join(md) + "\n")
    if args.json:
        print(json.dumps(doc))
    else:
        print("\n".join(lines))
        if out is not None:
            print(f"report: {out / f'{case.name}_ride_{args.model}.md'}")
    return EXIT_FAILED if doc["n_failed"] else EXIT_OK


__all__ = ["DEFAULT_LENGTH", "RideRunner", "RideStore", "RunFailure", "SpeedResult", "TrackSpec", "add_ride_arguments",
           "build_track", "cmd_ride", "criterion_ratio", "failing_speed", "run_sweep", "speed_value"]
