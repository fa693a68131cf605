"""``railhunt nonlinear-speed`` and ``railhunt bifurcation``: nonlinear critical speed by simulation.

    railhunt nonlinear-speed CASE_OR_FILE [--method bisection|ramp] [--model native|exudyn] [--json] [--store FILE]
    railhunt bifurcation CASE_OR_FILE --report DIR [--model native|exudyn] [--store FILE]

Both use the case's ``contact_forces`` or, when the case has none, Shen-Hedrick-Elkins saturation
(mu 0.3) with, for conical treads, the Cooperrider dead-band flange ``FlangeContact()`` (real
profiles carry their flange in the contact table), and the case's creep coefficients or, with
``--creep-coefficients hertz``, those that follow the contact; with the native DeNOC wheelset
(:func:`native_model.wheelset.nonlinear_simulator.native_simulator`) or, with ``--model exudyn``,
the Exudyn wheelset (:func:`exudyn_models.nonlinear_simulator.exudyn_simulator`: constant-speed
runs only, so not the ramp method; generalized-alpha, 0.5 ms step for cones, 0.25 ms for
tabulated profiles).

Defaults are relative to the linear critical speed V_lin of the native linearization
(:func:`railcore.critical_speed.find_critical_speeds` on ``speed_family(case)``), and differ for
conical treads and real profiles (:data:`CONE_DEFAULTS`, :data:`PROFILE_DEFAULTS`). Cones: bisection
on [0.5, 1.1] V_lin from y0 = 8 mm (large: near the 9.1 mm flange clearance); ramp from 1.1 V_lin
down to 0.5 V_lin, collapse at half the start amplitude, 5 s settling; bifurcation at
[0.6 ... 1.1] V_lin from 0.5 mm and 8 mm. Real profiles (S1002/UIC60: a cycle exists from
0.46 V_lin, and runs above ~0.97 V_lin from 5 mm climb the flange out of the 10 mm table):
bisection on [0.3, 0.9] V_lin from 5 mm (below the 6.25 mm flange jump); ramp from 0.6 V_lin down
to 0.3 V_lin, collapse at 0.1 of the start amplitude (the branch itself shrinks to a quarter
between 0.6 V_lin and the fold), 10 s settling; bifurcation at [0.3 ... 1.0] V_lin from 0.5 and
5 mm. Runs of 10 s classified on 2 s windows; the ramp rate from 2 m/s^2, halved until the
collapse speed changes by < 0.2 %. Every default can be given explicitly.

Cost of one 10 s run: about 1 s for a profile case on the native model (the compiled engine,
docs/compiled_dynamics.md), ~5 min for a cone case (the reference DeNOC path; 311 s measured at
1.1 V_lin, rtol 1e-8), and ~2 min on the Exudyn model with tabulated contact (117 s at the
0.25 ms step, benchmarks/README.md). Progress goes to
stderr: one line per finished speed and, during a run that lasts more than 3 s, its speed,
simulated time, elapsed and estimated remaining time (a line every 10 s, or one line updated in
place on a terminal; :class:`validation.cli_common.ProgressPrinter`). Every finished speed is kept
in a resume store (``--store``; default ``<case>.nonlinear-store.json`` next to a case
file or in the working directory for a built-in case, and ``DIR/<case>_bifurcation_store.json``
for ``bifurcation``). Re-running the same command resumes; Ctrl-C says how many runs the store keeps.

Exit codes: 0 a converged search (every run finished), or a bifurcation diagram without failed
runs; 1 a search that failed, did not converge (the bracket or the ramp rates) or found no
speed, or a diagram with failed runs (each named: speed, disturbance, time, and whether the wheel
climbed its flange or the integration failed); 2 bad input; 130 interrupted.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from railcore.case_file import load_case, require_model_implementation
from railcore.errors import ModelError
from validation.provenance import provenance
from validation.cli_common import (EXIT_FAILED, EXIT_OK, ExtendAction, Interrupted, ProgressPrinter, UsageError,
                                   check_output_dir, check_output_file)

DEFAULT_Y0_LARGE = 8e-3      #: m, large disturbance (flange clearance 9.1 mm)
DEFAULT_Y0_SMALL = 5e-4      #: m, small disturbance
DEFAULT_T_END = 10.0         #: s
DEFAULT_WINDOW = 2.0         #: s
DEFAULT_BIFURCATION_SPEEDS = (0.6, 0.7, 0.8, 0.9, 0.95, 1.0, 1.05, 1.1)  #: times V_lin


@dataclass(frozen=True)
class SearchDefaults:
    """Default search settings of a kind of tread (speeds as fractions of V_lin, lengths in m and s)."""

    y0: float
    bisection: tuple[float, float]
    ramp: tuple[float, float]
    collapse_fraction: float
    t_settle: float
    bifurcation_speeds: tuple[float, ...]
    bifurcation_y0s: tuple[float, ...]


CONE_DEFAULTS = SearchDefaults(DEFAULT_Y0_LARGE, (0.5, 1.1), (1.1, 0.5), 0.5, 5.0, DEFAULT_BIFURCATION_SPEEDS,
                               (DEFAULT_Y0_SMALL, DEFAULT_Y0_LARGE))
PROFILE_DEFAULTS = SearchDefaults(5e-3, (0.3, 0.9), (0.6, 0.3), 0.1, 10.0,
                                  (0.3, 0.4, 0.45, 0.5, 0.55, 0.6, 0.7, 0.8, 0.9, 0.95, 1.0), (DEFAULT_Y0_SMALL, 5e-3))


def lead_wheelset(case):
    """The wheelset whose profile sets the defaults: the suspended wheelset, or a vehicle's w1."""
    vehicle = getattr(case, "vehicle", None)
    return case.wheelset if vehicle is None else vehicle.wheelset(1)


def defaults_for(case) -> SearchDefaults:
    """:data:`CONE_DEFAULTS` for conical treads, :data:`PROFILE_DEFAULTS` for real profiles (a
    vehicle: those of its leading wheelset)."""
    from railcore.parameters import ConicalProfile

    return CONE_DEFAULTS if isinstance(lead_wheelset(case).profile, ConicalProfile) else PROFILE_DEFAULTS


def _usage(message):
    return UsageError(message)


#: What the runs cost, for --help (the measured figures of the module docstring).
COST_NOTE = ("Cost of one 10 s run, measured: about 1 s for a profile case on the native model (compiled "
             "engine), ~5 min for a cone case (the reference DeNOC path; 311 s at 1.1 V_lin, rtol 1e-8), "
             "~2 min on the Exudyn model with tabulated contact (117 s at the 0.25 ms step); bogies and cars "
             "on S1002: 0.5-1 s native (compiled), 4-9 min Exudyn per 20 s run. A run that "
             "lasts more than 3 s reports its progress on stderr; every finished run is kept in the "
             "resume store, and re-running the same command resumes. Exit code 0: a result; 1: a run "
             "failed or the search did not converge; 2: bad input; 130: interrupted.")


def add_nonlinear_speed_arguments(p) -> None:
    """Options of ``railhunt nonlinear-speed`` on the argparse sub-parser ``p``."""
    p.add_argument("case", help="built-in case name or TOML file")
    p.add_argument("--method", choices=("bisection", "ramp"), default="bisection",
                   help="brute-force bisection at fixed speeds (default) or ramp-down from a large cycle")
    p.add_argument("--model", choices=("native", "exudyn"), default="native", help="model (default native; exudyn: constant-speed runs, no ramp)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--store", metavar="FILE", help="resume store (default <case>.nonlinear-store.json)")
    p.add_argument("--y0", type=float, help="initial lateral disturbance, m (default 8e-3 cones, 5e-3 profiles)")
    p.add_argument("--v-min", type=float, help="bisection lower speed, m/s (default 0.5 V_lin cones, 0.3 profiles)")
    p.add_argument("--v-max", type=float, help="bisection upper speed, m/s (default 1.1 V_lin cones, 0.9 profiles)")
    p.add_argument("--t-end", type=float, default=DEFAULT_T_END, help="run length, s (default 10)")
    p.add_argument("--window", type=float, default=DEFAULT_WINDOW, help="classification window, s (default 2)")
    p.add_argument("--tol-rel", type=float, default=5e-3, help="bisection relative bracket width (default 5e-3)")
    p.add_argument("--max-speeds", type=int, default=12, help="bisection budget of runs (default 12)")
    p.add_argument("--v-start", type=float, help="ramp start speed, m/s (default 1.1 V_lin cones, 0.6 profiles)")
    p.add_argument("--v-end", type=float, help="ramp lowest speed, m/s (default 0.5 V_lin cones, 0.3 profiles)")
    p.add_argument("--rate0", type=float, default=2.0, help="first ramp deceleration, m/s^2 (default 2)")
    p.add_argument("--t-settle", type=float, help="settling run at the ramp start, s (default 5 cones, 10 profiles)")
    p.add_argument("--collapse-fraction", type=float,
                   help="ramp collapse when the envelope falls below this fraction of its start value; must be "
                        "below A(fold) / A(V_start) (default 0.5 cones, 0.1 profiles)")
    p.add_argument("--rtol", type=float, default=1e-8, help="integrator relative tolerance (default 1e-8)")
    p.add_argument("--creep-coefficients", choices=("frozen", "hertz"), default="frozen",
                   help="frozen: the case's creep coefficients (default); hertz: Hertz and Kalker at each "
                        "contact's curvatures and normal load (profile cases with [material])")
    p.add_argument("--debug", action="store_true", help="show tracebacks")


def add_bifurcation_arguments(p) -> None:
    """Options of ``railhunt bifurcation`` on the argparse sub-parser ``p``."""
    p.add_argument("case", help="built-in case name or TOML file")
    p.add_argument("--report", metavar="DIR", required=True, help="folder for the PNG and JSON")
    p.add_argument("--model", choices=("native", "exudyn"), default="native", help="model (default native; exudyn: constant-speed runs, no ramp)")
    p.add_argument("--store", metavar="FILE", help="resume store (default DIR/<case>_bifurcation_store.json)")
    p.add_argument("--speeds", type=float, nargs="+", action=ExtendAction,
                   help="speeds, m/s (default 0.6 ... 1.1 V_lin cones, 0.3 ... 1.0 V_lin profiles; repeated: "
                        "accumulate)")
    p.add_argument("--y0", type=float, nargs="+", action=ExtendAction,
                   help="initial disturbances, m (default 5e-4 8e-3 cones, 5e-4 5e-3 profiles; repeated: accumulate)")
    p.add_argument("--t-end", type=float, default=DEFAULT_T_END, help="run length, s (default 10)")
    p.add_argument("--window", type=float, default=DEFAULT_WINDOW, help="classification window, s (default 2)")
    p.add_argument("--rtol", type=float, default=1e-8, help="integrator relative tolerance (default 1e-8)")
    p.add_argument("--creep-coefficients", choices=("frozen", "hertz"), default="frozen",
                   help="frozen: the case's creep coefficients (default); hertz: Hertz and Kalker at each "
                        "contact's curvatures and normal load (profile cases with [material])")
    p.add_argument("--json", action="store_true", help="also print the JSON on stdout")
    p.add_argument("--debug", action="store_true", help="show tracebacks")


# ----------------------------------------------------------------- model plumbing (patched in tests)
def contact_forces_of(case, creep_coefficients: str = "frozen"):
    """The case's ``contact_forces`` or the default: saturating creep, and for conical treads the
    dead-band flange (real profiles carry their flange in the contact table: no extra spring);
    ``creep_coefficients`` "frozen" (the case's) or "hertz" (following each contact)."""
    from dataclasses import replace

    from railcore.contact_model import ContactForceModel
    from railcore.flange import FlangeContact
    from railcore.parameters import ConicalProfile

    given = getattr(case, "contact_forces", None)
    if given is not None:
        return given if creep_coefficients == "frozen" else replace(given, creep_coefficients=creep_coefficients)
    flange = FlangeContact() if isinstance(lead_wheelset(case).profile, ConicalProfile) else None
    return ContactForceModel("shen_hedrick_elkins", 0.3, flange, creep_coefficients=creep_coefficients)


def make_simulator(case, model_name: str, rtol: float, creep_coefficients: str = "frozen"):
    """The Simulator of ``case``: the native model, or Exudyn (constant-speed runs only); a bogie
    or car: the native DeNOC forest or the Exudyn vehicle, from an offset of w1."""
    forces = contact_forces_of(case, creep_coefficients)
    if getattr(case, "vehicle", None) is not None:
        return _vehicle_simulator(case, model_name, rtol, forces, creep_coefficients)
    if model_name == "exudyn":
        from exudyn_models.nonlinear_simulator import exudyn_simulator

        try:
            return exudyn_simulator(case, forces)
        except ModelError as exc:
            raise _usage(f"--model exudyn: {exc}") from None
    from native_model.wheelset.equations_of_motion import wheelset_model
    from native_model.wheelset.nonlinear_simulator import native_simulator

    try:
        model = wheelset_model(case, forces=forces)
    except ModelError as exc:
        raise _usage(f"--creep-coefficients {creep_coefficients}: {exc}" if creep_coefficients != "frozen"
                     else str(exc)) from None
    return native_simulator(model, rtol=rtol, atol=rtol * 1e-3)


def _vehicle_simulator(case, model_name: str, rtol: float, forces, creep_coefficients: str):
    if creep_coefficients != "frozen":
        raise _usage(f"--creep-coefficients {creep_coefficients}: bogies and cars run with frozen creep coefficients")
    try:
        if model_name == "exudyn":
            from exudyn_models.nonlinear_simulator import exudyn_vehicle_simulator

            return exudyn_vehicle_simulator(case, forces)
        from native_model.vehicle.model import vehicle_model
        from native_model.vehicle.simulation import vehicle_simulator

        return vehicle_simulator(vehicle_model(case, forces=forces), rtol=rtol, atol=rtol * 1e-3)
    except ModelError as exc:
        raise _usage(f"--model {model_name}: {exc}") from None


def linear_critical_speed(case) -> float | None:
    """First destabilising crossing of the native linearization, m/s (None if stable)."""
    from railcore.critical_speed import find_critical_speeds

    if getattr(case, "vehicle", None) is not None:
        from validation.vehicle_analysis import vehicle_critical_speed

        crit = vehicle_critical_speed(case, "native").result.critical_speed
        return None if crit is None else crit.speed
    from native_model.wheelset.linearization import speed_family

    res = find_critical_speeds(speed_family(case), case.speed.V_min, case.speed.V_max, n_scan=case.speed.n_scan)
    return None if res.critical_speed is None else res.critical_speed.speed


def contact_forces_summary(case, creep_coefficients: str = "frozen") -> tuple[str, dict]:
    """(readable line, JSON dict) of the contact forces of the runs."""
    forces = contact_forces_of(case, creep_coefficients)
    return forces.describe(flange_in_table=not lead_wheelset(case).is_conical), forces.to_dict()


def flag(name: str) -> str:
    """The command-line spelling of a search setting: ``V_min`` -> ``--v-min``."""
    return "--" + name.lower().replace("_", "-")


#: The settings of a search that are lengths, times, speeds or tolerances: all must be > 0.
POSITIVE_SETTINGS = ("y0", "t_end", "window", "tol_rel", "rate0", "t_settle", "rtol",
                     "V_min", "V_max", "V_start", "V_end")


def check_search_settings(spell=str, **settings) -> None:
    """Check the settings of a nonlinear search before any model is built.

    One check for ``railhunt nonlinear-speed`` and :func:`validation.api.nonlinear_critical_speed`:
    the message names the setting as ``spell(name)`` (:func:`flag` for the command line, the
    keyword for Python). A setting left at None takes its default later and is not checked here.

    Raises
    ------
    ValueError
        A setting out of its range (the message gives the range).
    ModelError
        The ramp method asked of the Exudyn simulator, which runs at constant speed only.
    """
    for name in POSITIVE_SETTINGS:
        v = settings.get(name)
        if v is not None and not v > 0.0:
            raise ValueError(f"{spell(name)}: got {v!r}, expected > 0")
    rtol = settings.get("rtol")
    if rtol is not None and not rtol < 1.0:
        raise ValueError(f"{spell('rtol')}: got {rtol!r}, expected 0 < value < 1")
    fraction = settings.get("collapse_fraction")
    if fraction is not None and not 0.0 < fraction < 1.0:
        raise ValueError(f"{spell('collapse_fraction')}: got {fraction!r}, expected 0 < fraction < 1")
    max_speeds = settings.get("max_speeds")
    if max_speeds is not None and max_speeds < 2:
        raise ValueError(f"{spell('max_speeds')}: got {max_speeds}, expected >= 2")
    window, t_end = settings.get("window"), settings.get("t_end")
    if settings.get("method", "bisection") == "bisection" and window is not None and t_end is not None \
            and 2.0 * window > t_end:
        raise ValueError(f"{spell('window')} {window:g} s: two windows must fit in {spell('t_end')} {t_end:g} s")
    if settings.get("method") == "ramp" and settings.get("model") == "exudyn":
        raise ModelError(f"{spell('method')} ramp: the Exudyn simulator runs at constant speed only; use "
                         f"{spell('model')} native")


def check_disturbances(sim, y0s, spell=str) -> None:
    """Disturbances the simulator's contact model can carry (its ``max_disturbance``, m: beyond
    it a cone has left its tread, a contact table its range); ValueError naming ``spell("y0")``."""
    limit = getattr(sim, "max_disturbance", None)
    for y0 in y0s:
        if limit is not None and not (0.0 < y0 <= limit):
            raise ValueError(f"{spell('y0')}: got {y0!r} m, expected 0 < value <= {limit:g} m for this model")


def run_search(case, sim, method: str, *, linear_speed, y0=None, t_end, window, tol_rel, max_speeds, rate0,
               t_settle=None, collapse_fraction=None, V_min=None, V_max=None, V_start=None, V_end=None,
               store=None, progress=None, run_progress=None, spell=str):
    """The nonlinear critical speed of ``case`` on ``sim``: settings checked by
    :func:`check_search_settings`, those left at None from :func:`defaults_for`.

    ``linear_speed`` is a callable returning the native linear critical speed (m/s, or None),
    called only when a default speed needs it. One sequence for the command and the Python API.
    """
    from railcore.nonlinear_speed import Criterion, nonlinear_critical_speed_bisection, nonlinear_critical_speed_ramp

    d = defaults_for(case)
    y0 = d.y0 if y0 is None else y0
    check_disturbances(sim, [y0], spell)

    def of_linear(fraction: float, name: str) -> float:
        return fraction * _need_linear(case, linear_speed(), spell(name))

    if method == "bisection":
        lo = of_linear(d.bisection[0], "V_min") if V_min is None else V_min
        hi = of_linear(d.bisection[1], "V_max") if V_max is None else V_max
        return nonlinear_critical_speed_bisection(sim, lo, hi, y0, t_end, window=window, tol_rel=tol_rel,
                                                  max_speeds=max_speeds, criterion=Criterion(), store=store,
                                                  progress=progress, run_progress=run_progress)
    Vs = of_linear(d.ramp[0], "V_start") if V_start is None else V_start
    Ve = of_linear(d.ramp[1], "V_end") if V_end is None else V_end
    if not Ve < Vs:
        raise ValueError(f"{spell('V_end')} {Ve:g} m/s must be below {spell('V_start')} {Vs:g} m/s")
    return nonlinear_critical_speed_ramp(sim, Vs, y0, rate0, V_end=Ve, window=window,
                                         t_settle=d.t_settle if t_settle is None else t_settle,
                                         fraction=d.collapse_fraction if collapse_fraction is None else collapse_fraction,
                                         criterion=Criterion(), store=store, progress=progress,
                                         run_progress=run_progress)


def default_store_path(case_arg: str, case) -> Path:
    """``<file stem>.nonlinear-store.json`` next to a case file, else ``./<name>.nonlinear-store.json``."""
    p = Path(case_arg)
    if p.suffix == ".toml" or p.exists():
        return p.with_name(p.stem + ".nonlinear-store.json")
    return Path(f"{case.name}.nonlinear-store.json")


def _open_store(path, option="--store"):
    from railcore.nonlinear_speed import ResultStore

    check_output_file(option, path)
    try:
        return ResultStore(path)
    except ValueError as exc:
        raise _usage(f"{option}: {exc}") from None


def _interrupted(command, store, store_path) -> Interrupted:
    n = len(store)
    return Interrupted(f"{command} interrupted; {n} finished run{'s' if n != 1 else ''} kept in {store_path} "
                       "(re-run the same command to resume)")


def _failure_lines(verdicts) -> list[str]:
    from railcore.nonlinear_speed import describe_failure

    return [describe_failure(v) for v in verdicts if v.failed]


def _need_linear(case, V_lin, what):
    """V_lin (m/s), which places the default ``what``; ModelError when the case has none."""
    if V_lin is None:
        raise ModelError(f"{case.name}: no linear critical speed in {case.speed.V_min:g} .. {case.speed.V_max:g} "
                         f"m/s to place the default {what}; give it explicitly")
    return V_lin


# ----------------------------------------------------------------- commands
def _search_settings(args) -> dict:
    """The search settings of ``nonlinear-speed``'s options, by the API's keyword names."""
    return dict(method=args.method, model=args.model, y0=args.y0, t_end=args.t_end, window=args.window,
                tol_rel=args.tol_rel, max_speeds=args.max_speeds, rate0=args.rate0, t_settle=args.t_settle,
                collapse_fraction=args.collapse_fraction, rtol=args.rtol, V_min=args.v_min, V_max=args.v_max,
                V_start=args.v_start, V_end=args.v_end)


def cmd_nonlinear_speed(args) -> int:
    """``railhunt nonlinear-speed``: bisection or ramp-down; text table or ``--json``."""
    settings = _search_settings(args)
    try:  # the options are checked before the case and the model are built, as by the Python API
        check_search_settings(flag, **settings)
    except ValueError as exc:
        raise _usage(str(exc)) from None
    if args.store:  # a bad path must not wait for the case and the model to be built
        check_output_file("--store", args.store)
    case = require_model_implementation(load_case(args.case))
    sim = make_simulator(case, args.model, args.rtol, args.creep_coefficients)
    store_path = Path(args.store) if args.store else default_store_path(args.case, case)
    store = _open_store(store_path, "--store" if args.store else "--store (default)")
    V_lin = linear_critical_speed(case)
    printer = ProgressPrinter()
    wall = time.perf_counter()
    search = {k: v for k, v in settings.items() if k not in ("method", "model", "rtol")}
    try:
        result = run_search(case, sim, args.method, linear_speed=lambda: V_lin, store=store, progress=printer.line,
                            run_progress=printer, spell=flag, **search)
    except ValueError as exc:
        raise _usage(str(exc)) from None
    except KeyboardInterrupt:
        printer.clear()
        raise _interrupted("nonlinear-speed", store, store_path) from None
    wall = time.perf_counter() - wall
    forces_text, forces_dict = contact_forces_summary(case, args.creep_coefficients)
    summary = {"case": case.name, "model": args.model, "contact_forces": forces_dict,
               "contact_forces_description": forces_text,
               "linear_critical_speed_m_s": V_lin, "store": str(store_path), "wall_time_s": wall,
               **result.to_dict(), "provenance": provenance().to_dict()}
    # exit 1 unless the search converged: a failed run, a bracket that never closed or ramp rates
    # that never agreed must not pass for a result in a script
    code = EXIT_OK if result.converged else EXIT_FAILED
    if args.json:
        print(json.dumps(summary))
        return code
    print(f"case        {case.name}  (model {args.model}; {forces_text})")
    print(f"linear V_cr {'-' if V_lin is None else f'{V_lin:.3f} m/s'}")
    print(f"method      {result.method} from y0 = {result.y0 * 1e3:g} mm: status {result.status}")
    if result.method == "bisection":
        print(f"{'V (m/s)':>10s} {'verdict':>11s} {'amp (mm)':>9s} {'rms ratio':>9s} {'f (Hz)':>7s} {'L (m)':>7s}")
        for v in sorted(result.verdicts, key=lambda v: v.speed):
            f = "-" if v.frequency is None else f"{v.frequency:.3f}"
            L = "-" if v.wavelength is None else f"{v.wavelength:.2f}"
            kind = {"flange_climb": "flange climb", "numerical": "numerical failure"}.get(v.failure_kind, "")
            extra = "" if not v.failed else f"  {kind} at t = {v.failure_time} s"
            print(f"{v.speed:10.4f} {v.verdict:>11s} {v.amplitude * 1e3:9.4f} {v.ratio:9.4f} {f:>7s} {L:>7s}{extra}")
    else:
        for r in result.runs:
            vc = "-" if r.collapse_speed is None else f"{r.collapse_speed:.4f} m/s"
            print(f"  rate {r.rate:8.4g} m/s^2: {r.status:12s} collapse at {vc}")
    print(f"{result.n_simulations} new simulations, {wall:.1f} s; store {store_path}")
    for line in search_outcome(result):
        print(line)
    return code


def search_outcome(result) -> list[str]:
    """The closing lines of ``nonlinear-speed``: the speed, or why there is none (a failed run
    named with its speed, disturbance, time and kind; a search that did not converge, with its
    bracket or last collapse speeds)."""
    from railcore.nonlinear_speed import describe_failure, failure_reason

    if result.method == "bisection":
        lo, hi = result.bracket
        bracket = f"bracket {lo:.3f} .. {hi:.3f} m/s"
        climbs = [f"{describe_failure(v)} (counted as not decaying)" for v in result.verdicts
                  if v.failure_kind == "flange_climb"]
        if result.status == "converged":
            return climbs + [f"nonlinear critical speed {result.speed:.3f} m/s, {bracket}"]
        if result.status == "max_speeds":
            width = (hi - lo) / (0.5 * (lo + hi))
            return climbs + [f"NOT CONVERGED: the budget of {len(result.verdicts)} runs (--max-speeds) ended "
                             f"with the {bracket} ({width:.2%} wide, --tol-rel {result.tol_rel:g} asked); no "
                             f"nonlinear critical speed"]
        if result.status == "failed":
            return climbs + [f"FAILED: {describe_failure(v)}" for v in result.verdicts
                             if v.failed and v.failure_kind != "flange_climb"] + \
                   ["no nonlinear critical speed (a run failed; see above)"]
        what = {"hunting_at_V_min": f"the run at V_min = {lo:.3f} m/s already hunts (lower --v-min)",
                "stable_at_V_max": f"the run at V_max = {hi:.3f} m/s does not hunt (raise --v-max)"}
        return climbs + [f"no nonlinear critical speed: {what.get(result.status, result.status)}"]
    if result.status == "converged":
        return [f"collapse speed {result.speed:.3f} m/s (lower estimate), extrapolated to rate 0 "
                f"{result.extrapolated:.3f} m/s"]
    if result.status == "max_halvings":
        v1, v2 = result.runs[-2].collapse_speed, result.runs[-1].collapse_speed
        return [f"NOT CONVERGED: the last two ramps collapsed at {v1:.3f} and {v2:.3f} m/s "
                f"({abs(v2 - v1) / abs(v2):.2%} apart, tolerance {result.rate_tol_rel:.2%}) after "
                f"{len(result.runs)} rates; no collapse speed"]
    if result.status == "failed":
        lines = []
        if result.settle is not None and result.settle.failed:
            lines.append(f"FAILED: settling run: {describe_failure(result.settle)}")
        for r in result.runs:
            if r.status == "failed":
                kind = "flange climb" if r.failure_kind == "flange_climb" else "numerical failure"
                when = "time unknown" if r.collapse_time is None else f"t = {r.collapse_time:.4g} s"
                lines.append(f"FAILED: ramp at {r.rate:g} m/s^2 from {r.V_start:.3f} m/s: {kind} "
                             f"({when}: {failure_reason(r.message)})")
        return lines + ["no collapse speed (a run failed; see above)"]
    what = {"no_cycle": "no cycle at V_start (raise --v-start or --y0)",
            "no_collapse": "the cycle did not collapse before V_end (lower --v-end)"}
    return [f"no collapse speed: {what.get(result.status, result.status)}"]


def cmd_bifurcation(args) -> int:
    """``railhunt bifurcation``: runs on a speed grid from each disturbance; PNG + JSON in --report."""
    from railcore.nonlinear_speed import bifurcation_diagram, hopf_character

    for v in list(args.y0 or []) + list(args.speeds or []):
        if not v > 0.0:
            raise _usage(f"--y0 and --speeds must be > 0, got {v!r}")
    try:
        check_search_settings(flag, model=args.model, t_end=args.t_end, window=args.window, rtol=args.rtol)
    except ValueError as exc:
        raise _usage(str(exc)) from None
    out = check_output_dir("--report", args.report)  # a bad path must not wait for the model
    if args.store:
        check_output_file("--store", args.store)
    case = require_model_implementation(load_case(args.case))
    defaults = defaults_for(case)
    args.y0 = list(defaults.bifurcation_y0s) if args.y0 is None else args.y0
    sim = make_simulator(case, args.model, args.rtol, args.creep_coefficients)
    try:
        check_disturbances(sim, list(args.y0), flag)
    except ValueError as exc:
        raise _usage(str(exc)) from None
    store_path = Path(args.store) if args.store else out / f"{case.name}_bifurcation_store.json"
    store = _open_store(store_path, "--store" if args.store else "--store (default)")
    V_lin = linear_critical_speed(case)
    speeds = args.speeds or [f * _need_linear(case, V_lin, "--speeds") for f in defaults.bifurcation_speeds]
    printer = ProgressPrinter()
    wall = time.perf_counter()
    try:
        d = bifurcation_diagram(sim, sorted(speeds), args.y0, args.t_end, window=args.window, store=store,
                                progress=printer.line, run_progress=printer)
    except KeyboardInterrupt:
        printer.clear()
        raise _interrupted("bifurcation", store, store_path) from None
    wall = time.perf_counter() - wall
    png, js = out / f"{case.name}_bifurcation.png", out / f"{case.name}_bifurcation.json"
    hopf = hopf_character(d, V_lin)
    from validation.plots import plot_bifurcation

    plot_bifurcation(d, V_lin, png, f"{case.name}: hunting amplitude vs speed ({args.model}; {hopf} Hopf)")
    forces_text, forces_dict = contact_forces_summary(case, args.creep_coefficients)
    failures = [p.verdict for p in d.failures]
    summary = {"case": case.name, "model": args.model, "contact_forces": forces_dict,
               "contact_forces_description": forces_text,
               "linear_critical_speed_m_s": V_lin, "hopf": hopf, "store": str(store_path), "wall_time_s": wall,
               "n_failed": len(failures), "failure_kinds": sorted({v.failure_kind for v in failures}),
               **d.to_dict(), "provenance": provenance().to_dict()}
    js.write_text(json.dumps(summary, indent=1))
    if args.json:
        print(json.dumps(summary))
    else:
        failed = f", {len(failures)} FAILED" if failures else ""
        print(f"{len(d.points)} runs ({d.n_simulations} new{failed}, {wall:.1f} s): {png}, {js}")
        for line in _failure_lines(failures):
            print(f"FAILED: {line}")
        print(f"Hopf bifurcation: {hopf} (cycles below the linear critical speed: subcritical)")
    # a diagram with holes is not the diagram asked for: a script must see it
    return EXIT_FAILED if failures else EXIT_OK
