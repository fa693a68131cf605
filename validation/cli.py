"""railhunt: hunting (lateral) stability of rail vehicles, a native DeNOC linkage model of the
suspended wheelset cross-validated against an Exudyn rigid-body model: linear and nonlinear
critical speeds, bifurcation diagrams, contact geometry and equivalent conicity, validation reports.

    railhunt --version
    railhunt cases
    railhunt critical-speed CASE_OR_FILE [--json] [--plot DIR [--all-modes]] [--zeta-min Z]
    railhunt validate [CASES_OR_FILES ...] --report DIR [--full]
    railhunt conicity DELTA_R.csv [--r0 R] [--e E] [--amplitude A ...] [--json]
    railhunt contact CASE_OR_FILE [--json] [--plot DIR]
    railhunt nonlinear-speed CASE_OR_FILE [--method bisection|ramp] [--model native] [--json] [--store FILE]
    railhunt bifurcation CASE_OR_FILE --report DIR
    railhunt study STUDY_OR_FILE [--report DIR] [--scheduler ADDRESS] [--workers N] [--new]

Exit codes (:mod:`validation.cli_common`): 0 success; 1 the command ran but its answer is missing
or partial (a failed run, a search that did not converge, a failed check); 2 bad input (an
unknown case, an invalid case file, an out-of-range option, an output path that cannot be
written), one line on stderr without a traceback unless ``--debug``; 130 interrupted by Ctrl-C,
one line on stderr saying what was interrupted and what is kept.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
from pathlib import Path

from railcore.case_file import builtin_case_names, load_case, require_model_implementation
from railcore.errors import CaseError, ModelError
from railcore.parameters import KMH_PER_M_S
from validation.api import native_critical_speed
from validation.cli_common import (EXIT_BAD_INPUT, EXIT_INTERRUPTED, ExtendAction, Interrupted, UsageError,
                                   check_output_dir)

#: What ``railhunt --help`` says railhunt is (the module docstring's first paragraph).
DESCRIPTION = " ".join(__doc__.split("\n\n")[0].split())
#: Default amplitudes of ``railhunt conicity``, m.
DEFAULT_AMPLITUDES = (0.001, 0.002, 0.003, 0.004, 0.005, 0.006)

def version() -> str:
    """The installed railhunt version (``importlib.metadata``), else the source tree's."""
    from importlib import metadata

    try:
        return metadata.version("railhunt")
    except metadata.PackageNotFoundError:
        from railcore.version import __version__

        return __version__


def _cmd_cases(args) -> int:
    # the [case] tables only: loading a whole profile case would compute its contact table
    from railcore.case_file import builtin_case_header

    for name in builtin_case_names(include_profile_cases=True, include_vehicle_cases=True):
        header = builtin_case_header(name)
        print(f"{name:40s} {header.kinematics:9s} {header.description}")
    return 0


def centred_run_summary(case) -> dict:
    """The static solution the linearization is taken about (at the mid-range speed)."""
    from native_model.wheelset.equations_of_motion import wheelset_model
    from native_model.wheelset.static import centred_run

    V = 0.5 * (case.speed.V_min + case.speed.V_max)
    run = centred_run(wheelset_model(case), V)
    return {"speed_m_s": V, "height_m": run.height, "roll_rad": run.roll,
            "normal_loads_N": list(run.normal_loads), "spin_torque_N_m": run.spin_torque}


def critical_speed_summary(case, result, model: str = "native") -> dict:
    """The JSON object of ``railhunt critical-speed --json`` (a suspended wheelset; the centred run
    is the native model's rigid-contact one)."""
    crossings = result.crossings
    return {
        "case": case.name,
        "model": model,
        "kinematics": case.kinematics,
        "status": result.status,
        "zeta_min": result.zeta_min,
        "V_min_m_s": case.speed.V_min,
        "V_max_m_s": case.speed.V_max,
        "critical_speed_m_s": None if result.critical_speed is None else result.critical_speed.speed,
        "critical_speeds_m_s": [c.speed for c in crossings],
        "critical_speeds_kmh": [c.speed_kmh for c in crossings],
        "frequencies_hz": [c.frequency_hz for c in crossings],
        "wavelengths_m": [c.wavelength_m for c in crossings],
        "directions": [c.direction for c in crossings],
        "amplitude_ratios_psi_y_rad_per_m": [c.amplitude_ratio for c in crossings],
        "phases_psi_y_deg": [c.phase_deg for c in crossings],
        "excluded_modes": [{"eigenvalue_at_V_min": [e.eigenvalue.real, e.eigenvalue.imag], "reason": e.reason}
                           for e in result.excluded_modes],
        "n_evaluations": result.n_evaluations,
        "centred_run": centred_run_summary(case),
    }


def _print_table(case, result, model: str = "native") -> None:
    print(f"case        {case.name}  (model {model}, kinematics {case.kinematics if model == 'native' else 'of Exudyn'})")
    print(f"speed range {case.speed.V_min:g} .. {case.speed.V_max:g} m/s "
          f"({case.speed.V_min * KMH_PER_M_S:g} .. {case.speed.V_max * KMH_PER_M_S:g} km/h), "
          f"zeta_min {result.zeta_min:g}")
    run = centred_run_summary(case)
    print(f"centred run height {run['height_m']:.6f} m, roll {run['roll_rad']:g} rad, normal loads "
          f"{run['normal_loads_N'][0]:.1f} / {run['normal_loads_N'][1]:.1f} N, spin torque "
          f"{run['spin_torque_N_m']:.4g} N m (at {run['speed_m_s']:g} m/s)")
    print(f"status      {result.status}")
    if result.crossings:
        print(f"{'':2s}{'V (m/s)':>12s} {'V (km/h)':>10s} {'f (Hz)':>8s} {'L (m)':>8s} "
              f"{'|psi/y| (rad/m)':>16s} {'phase (deg)':>12s}  direction")
        for c in result.crossings:
            ratio = "-" if c.amplitude_ratio is None else f"{c.amplitude_ratio:.5f}"
            phase = "-" if c.phase_deg is None else f"{c.phase_deg:.2f}"
            word = "destabilizing" if c.direction > 0 else "restabilizing"
            print(f"  {c.speed:12.6f} {c.speed_kmh:10.3f} {c.frequency_hz:8.4f} {c.wavelength_m:8.3f} "
                  f"{ratio:>16s} {phase:>12s}  {word}")
    for e in result.excluded_modes:
        print(f"excluded    lambda = {e.eigenvalue.real:.4g}{e.eigenvalue.imag:+.4g}j 1/s: {e.reason}")
    print(f"eigenvalue evaluations: {result.n_evaluations}")


def _cmd_critical_speed(args) -> int:
    if not (0.0 <= args.zeta_min < 1.0) or math.isnan(args.zeta_min):
        raise UsageError(f"--zeta-min: got {args.zeta_min!r}, expected 0 <= value < 1")
    out = None if args.plot is None else check_output_dir("--plot", args.plot)  # before the computation
    case = require_model_implementation(load_case(args.case))
    from railcore.vehicle import VehicleCase

    if isinstance(case, VehicleCase):
        return _vehicle_critical_speed(case, args, out)
    if args.sensitivities or args.param:
        raise UsageError("--sensitivities/--param: for bogie and car cases (a suspended wheelset: "
                         "railcore.sensitivity.case_sensitivities from Python)")
    if args.model == "native":
        result = native_critical_speed(case, zeta_min=args.zeta_min)
    else:
        from validation.api import critical_speed

        result = critical_speed(case, model="exudyn", zeta_min=args.zeta_min)
    if out is not None:
        from validation.plots import plot_real_parts, plot_root_locus

        plot_real_parts(result, out / f"{case.name}_real_parts.png", f"{case.name}: Re(lambda) vs V",
                        all_modes=args.all_modes)
        plot_root_locus(result, out / f"{case.name}_root_locus.png", f"{case.name}: root locus",
                        all_modes=args.all_modes)
    if args.json:
        print(json.dumps(critical_speed_summary(case, result, args.model)))
    else:
        _print_table(case, result, args.model)
        if args.plot:
            print(f"plots written to {args.plot}")
    return 0


def _vehicle_critical_speed(case, args, out) -> int:
    """``critical-speed`` of a bogie or car: every crossing classified; sensitivities on request."""
    from validation.vehicle_analysis import (
        format_vehicle_table,
        plot_vehicle_analysis,
        vehicle_critical_speed,
        vehicle_sensitivities,
        vehicle_summary,
    )

    analysis = vehicle_critical_speed(case, args.model, args.zeta_min)
    summary = vehicle_summary(case, analysis)
    table = skipped = None
    if args.sensitivities or args.param:
        from validation.cli_common import ProgressPrinter

        printer = ProgressPrinter()
        table, skipped = vehicle_sensitivities(case, args.model, args.param or None, analysis=analysis,
                                               progress=printer.line)
        summary["sensitivities"] = table.to_dict() | {"left_out": [{"path": p, "reason": r} for p, r in skipped]}
    if out is not None:
        plot_vehicle_analysis(case, analysis, out, all_modes=args.all_modes)
    if args.json:
        print(json.dumps(summary))
        return 0
    print(format_vehicle_table(case, analysis))
    if table is not None:
        print(f"\nsensitivities of V_cr = {table.speed:.4f} m/s (eigenvalue derivatives), ranked by elasticity "
              "(p / V_cr) dV_cr/dp:")
        print(table.format())
        for p, r in skipped:
            print(f"  left out {p}: {r}")
    if out is not None:
        print(f"plots written to {args.plot}")
    return 0


def _cmd_validate(args) -> int:
    from validation.report import validate

    out = check_output_dir("--report", args.report)
    try:
        return validate(args.cases, out, full=args.full)
    except KeyboardInterrupt:
        raise Interrupted(f"validate interrupted; REPORT.md not written{_kept_runs(out)}") from None


def _kept_runs(report_dir: Path) -> str:
    """", N finished nonlinear runs kept in ... (re-run to resume)" for the stores of ``validate --full``."""
    n, stores = 0, sorted(report_dir.glob("*_nonlinear_store.json"))
    for p in stores:
        try:
            n += len(json.loads(p.read_text()).get("entries", {}))
        except (OSError, ValueError, AttributeError):  # a store being replaced, or foreign: not counted
            pass
    if not stores:
        return ""
    return f"; {n} finished nonlinear run{'s' if n != 1 else ''} kept in {', '.join(map(str, stores))} " \
           "(re-run the same command to resume)"


def _cmd_conicity(args) -> int:
    from railcore.conicity import equivalent_conicity, read_delta_r_csv

    explicit = args.amplitude is not None
    amplitudes = list(DEFAULT_AMPLITUDES) if args.amplitude is None else args.amplitude
    try:
        y, delta_r = read_delta_r_csv(args.table)
        results = equivalent_conicity(y, delta_r, args.r0, args.e, amplitudes)
    except OSError as exc:
        raise UsageError(f"{args.table}: cannot read file ({exc.strerror})") from None
    except ValueError as exc:  # the table or an option is out of range: say which, no traceback
        text = str(exc)
        raise UsageError(text if text.startswith(str(args.table)) else f"{args.table}: {text}") from None
    if explicit:  # a typed amplitude beyond the table is a mistake (often mm for m); defaults are only marked
        beyond = [r.amplitude for r in results if r.status != "ok"]
        if beyond:
            raise UsageError(beyond_table_message(beyond[0], y))
    rows = [{"amplitude_m": r.amplitude, "equivalent_conicity": None if r.status != "ok" else r.conicity,
             "wavelength_m": None if r.status != "ok" else r.wavelength, "status": r.status} for r in results]
    if args.json:
        print(json.dumps({"table": str(args.table), "method": "EN 15302, integration of the nonlinear "
                          "kinematic equation", "r0_m": args.r0, "e_m": args.e, "results": rows}))
        return 0
    print(f"Delta r table {args.table}: {y.size} points, y from {y[0] * 1e3:g} to {y[-1] * 1e3:g} mm; "
          f"r0 = {args.r0:g} m, e = {args.e:g} m (EN 15302, nonlinear kinematic equation)")
    print(f"{'amplitude (mm)':>15s} {'gamma_e (-)':>12s} {'wavelength (m)':>15s}  status")
    for r in rows:
        if r["status"] == "ok":
            print(f"{r['amplitude_m'] * 1e3:15.3f} {r['equivalent_conicity']:12.5f} {r['wavelength_m']:15.3f}  ok")
        else:
            print(f"{r['amplitude_m'] * 1e3:15.3f} {'-':>12s} {'-':>15s}  {r['status']} (not extrapolated)")
    return 0


def beyond_table_message(amplitude: float, y) -> str:
    """The one line for an ``--amplitude`` (m) that the Delta r table (lateral positions ``y``, m)
    cannot carry: its turning points would lie outside the table."""
    half = 0.5 * (float(y[-1]) - float(y[0]))
    span = f"y from {y[0] * 1e3:g} to {y[-1] * 1e3:g} mm; amplitudes are in metres"
    if amplitude > half:
        return f"--amplitude {amplitude:g} m is beyond the table's half-range {half:.4g} m ({span})"
    # an asymmetric Delta r: the amplitude fits the span but one turning point would not
    return f"--amplitude {amplitude:g} m needs a turning point outside the table ({span})"


def _cmd_contact(args) -> int:
    from validation.contact_cli import run

    return run(args)


def _cmd_nonlinear_speed(args) -> int:
    from validation.nonlinear_cli import cmd_nonlinear_speed

    return cmd_nonlinear_speed(args)


def _cmd_bifurcation(args) -> int:
    from validation.nonlinear_cli import cmd_bifurcation

    return cmd_bifurcation(args)


def _cmd_ride(args) -> int:
    from validation.ride_cli import cmd_ride

    return cmd_ride(args)


def _cmd_study(args) -> int:
    from validation.study.cli import cmd_study

    return cmd_study(args)


def build_parser() -> argparse.ArgumentParser:
    from validation.nonlinear_cli import COST_NOTE

    parser = argparse.ArgumentParser(
        prog="railhunt", description=DESCRIPTION,
        epilog="Exit codes: 0 success, 1 a failed run or check or a search that did not converge, 2 bad "
               "input, 130 interrupted (Ctrl-C). 'railhunt COMMAND --help' for a command's options.")
    parser.add_argument("--version", action="version", version=f"railhunt {version()}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("cases", help="list the built-in cases")
    p.set_defaults(func=_cmd_cases)
    p = sub.add_parser("critical-speed", help="linear critical speed of a case: every crossing (bogies and cars: "
                                              "each mode classified, bogie or carbody hunting)")
    p.add_argument("case", help="built-in case name or TOML file")
    p.add_argument("--model", choices=("native", "exudyn"), default="native",
                   help="native DeNOC model (default) or the Exudyn rigid-body model with elastic contact")
    p.add_argument("--sensitivities", action="store_true",
                   help="bogies and cars: dV_cr/dp of every component parameter, ranked (two linearized families "
                        "per parameter: about 1 s each for a native car)")
    p.add_argument("--param", metavar="PATH", nargs="+", action=ExtendAction,
                   help="only these parameters' sensitivities (case-file paths, e.g. wheelset.w1.m_w "
                        "primary.w2.k_x_p); implies --sensitivities")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="DIR", help="write Re(lambda)-vs-V and root-locus PNGs to DIR")
    p.add_argument("--all-modes", action="store_true",
                   help="plot every mode (default: zoom on the least damped ones, the others named off-scale)")
    p.add_argument("--zeta-min", type=float, default=0.0,
                   help="critical when the least damping ratio falls below this (default 0)")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    p.set_defaults(func=_cmd_critical_speed)
    p = sub.add_parser("validate", help="cross-check the built-in (or given) cases and write a report")
    p.add_argument("cases", nargs="*", help="built-in case names or TOML files (default: all built-in; the "
                                                   "trainsets only with --full or by name)")
    p.add_argument("--report", metavar="DIR", required=True, help="folder for REPORT.md, metrics.json, plots")
    p.add_argument("--full", action="store_true",
                   help="also the time responses and nonlinear checks of the profile cases, the bogies and "
                        "the cars, native against Exudyn (nonlinear critical speed, limit cycles): 15-25 min for "
                        "the suspended wheelset, about 40 min for the Manchester bogie on a loaded 2-core "
                        "machine, more for the cars, nearly all of it Exudyn runs; resumable")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    p.set_defaults(func=_cmd_validate)
    p = sub.add_parser("conicity", help="equivalent conicity (EN 15302) from a measured Delta r table")
    p.add_argument("table", help="CSV file with the header y_mm,delta_r_mm")
    p.add_argument("--r0", type=float, default=0.46, help="nominal rolling radius, m (default 0.46)")
    p.add_argument("--e", type=float, default=0.75,
                   help="half the distance between the contact points, m (default 0.75)")
    p.add_argument("--amplitude", type=float, nargs="+", action=ExtendAction,
                   help="lateral amplitudes, m; repeated: accumulate; one beyond the table is an error "
                        "(default 0.001 ... 0.006, those beyond the table marked as such)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    p.set_defaults(func=_cmd_conicity)
    from validation.nonlinear_cli import add_bifurcation_arguments, add_nonlinear_speed_arguments

    p = sub.add_parser("nonlinear-speed", help="nonlinear critical speed by simulation (bisection or ramp-down)",
                       description="Nonlinear critical speed by time simulation: bisection at fixed speeds from "
                                   "a disturbance, or ramp-down from a large cycle.", epilog=COST_NOTE)
    add_nonlinear_speed_arguments(p)
    p.set_defaults(func=_cmd_nonlinear_speed)
    p = sub.add_parser("bifurcation", help="hunting amplitude vs speed from small and large disturbances (PNG + JSON)",
                       description="Bifurcation diagram: runs on a speed grid from each disturbance; hunting "
                                   "amplitude and frequency against speed, the Hopf character.", epilog=COST_NOTE)
    add_bifurcation_arguments(p)
    p.set_defaults(func=_cmd_bifurcation)
    p = sub.add_parser("contact", help="contact functions against y, jumps and equivalent conicity of a case")
    p.add_argument("case", help="built-in case name or TOML file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="DIR", help="write Delta r, contact-angle, roll and conicity PNGs to DIR")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    p.set_defaults(func=_cmd_contact)
    from validation.ride_cli import __doc__ as RIDE_DOC, add_ride_arguments

    p = sub.add_parser("ride", help="ride comfort (EN 12299, Sperling) and running stability (EN 14363) on "
                                    "irregular track, per speed", description=RIDE_DOC.split("\n\n")[0],
                       epilog="Exit codes: 0 every speed ran and was assessed; 1 a run failed; 2 bad input; "
                              "130 interrupted.")
    add_ride_arguments(p)
    p.set_defaults(func=_cmd_ride)
    from validation.study.cli import DESCRIPTION as STUDY_DESCRIPTION, HELP as STUDY_HELP, add_study_arguments

    p = sub.add_parser("study", help=STUDY_HELP, description=STUDY_DESCRIPTION)
    add_study_arguments(p)
    p.set_defaults(func=_cmd_study)
    return parser


def parse_args(parser: argparse.ArgumentParser, argv: list[str] | None = None) -> argparse.Namespace:
    """``parser.parse_args``, except that ``validate``'s cases may stand on both sides of an option
    (``validate a --report r b``: cases a and b), as every repeated list option accumulates."""
    args, extra = parser.parse_known_args(argv)
    if extra:
        if args.command == "validate" and not any(e.startswith("-") for e in extra):
            args.cases = [*args.cases, *extra]
        else:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (see the module docstring)."""
    if hasattr(signal, "SIGPIPE"):  # `railhunt ... | head` should not end in a traceback
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    args = None
    try:
        args = parse_args(build_parser(), argv)
        return args.func(args)
    except (CaseError, ModelError, UsageError) as exc:
        if getattr(args, "debug", False):
            raise
        print(f"railhunt: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Interrupted as exc:  # the command says what it was doing and what it kept
        if getattr(args, "debug", False):
            raise
        print(f"railhunt: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:
        # numba-compiled chunks and Exudyn's solver return to Python often enough for Ctrl-C to land
        # here within a second (see tests/test_cli_failures.py)
        if getattr(args, "debug", False):
            raise
        what = f"{args.command} interrupted" if args is not None else "interrupted"
        print(f"railhunt: {what}; nothing kept", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
