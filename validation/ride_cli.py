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
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from railcore.errors import ModelError, SimulationError
from railcore.parameters import KMH_PER_M_S
from validation.ride import CRITERIA, criterion_ratio, failing_speed  # noqa: F401 - re-exported
from validation.cli_common import (EXIT_FAILED, EXIT_OK, ExtendAction, Interrupted, ProgressPrinter, UsageError,
                                   check_output_dir, check_output_file)

#: Default length of a realization, m (36 s at 200 km/h, the issue's benchmark run).
DEFAULT_LENGTH = 2000.0
#: Default fade-in of the irregularities, m (railcore.track_input's).
DEFAULT_FADE_IN = 20.0
#: Output period of the runs, s: 500 Hz, above the weightings' 400 Hz (railcore.ride.weighting).
OUTPUT_PERIOD = 2e-3
#: Native integrator tolerance of the ride runs (the compiled engine's RK45): on the built-in car
#: at 160 km/h on 600 m of german_high, N_MV and the largest EN 14363 ratio at 1e-6 are within
#: 2e-6 of those at 1e-8 (benchmarks/bench_ride.py, benchmarks/README.md).
DEFAULT_RTOL = 1e-6
STORE_VERSION = 1
#: Version of what a stored speed holds (in each fingerprint): 2 measures the sliding windows'
#: ends from the run's start.
RESULTS_VERSION = 2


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
                   help=f"native integrator relative tolerance (default {DEFAULT_RTOL:g})")
    p.add_argument("--report", metavar="DIR", help="folder for the store (resume), plots, JSON and Markdown")
    p.add_argument("--store", metavar="FILE", help="resume store (default DIR/<case>_ride_<model>_store.json with "
                                                   "--report, none without)")
    p.add_argument("--no-critical-speeds", action="store_true",
                   help="with --report: leave out the linear and nonlinear critical speeds (native; 10-30 s)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--debug", action="store_true", help="show tracebacks")


# ----------------------------------------------------------------------------- the track
@dataclass(frozen=True)
class TrackSpec:
    """The track of a ride command: the irregularity, its track input and the run length (m)."""

    irregularity: object
    track: object
    length: float
    digest: str

    def to_json(self) -> dict:
        return {"source": self.irregularity.source, "length_m": self.length, "periodic": self.irregularity.periodic,
                "fade_in_m": self.track.fade_in, "digest": self.digest,
                "rms": {c: self.irregularity.rms(c) for c in self.track.channels}}


def build_track(spec: str, *, length: float | None = None, seed: int | None = None, band=None,
                fade_in: float = DEFAULT_FADE_IN) -> TrackSpec:
    """The irregularity of ``--track SPEC`` with its options.

    Raises
    ------
    UsageError
        An unknown spectrum or a missing file; ``--seed`` / ``--band`` with a file; a length out
        of range.
    railcore.errors.CaseError
        A bad CSV file (naming the file, column or row).
    """
    from railcore.track_input import track_input
    from railcore.track_irregularity import DEFAULT_BAND, SPECTRA, read_irregularity_csv, realize, spectrum

    if length is not None and not (math.isfinite(length) and length > 0.0):
        raise UsageError(f"--length: got {length!r}, expected > 0 m")
    if not (math.isfinite(fade_in) and fade_in >= 0.0):
        raise UsageError(f"--fade-in: got {fade_in!r}, expected >= 0 m")
    if spec in SPECTRA:
        band = DEFAULT_BAND if band is None else tuple(band)
        L = DEFAULT_LENGTH if length is None else float(length)
        try:
            irr = realize(spectrum(spec), L, band=band, seed=0 if seed is None else seed)
        except ValueError as exc:
            raise UsageError(f"--track {spec}: {exc}") from None
    else:
        path = Path(spec)
        if not path.is_file():
            raise UsageError(f"--track {spec}: neither a spectrum ({', '.join(SPECTRA)}) nor a file")
        for option, value in (("--seed", seed), ("--band", band)):
            if value is not None:
                raise UsageError(f"{option}: applies to a spectrum, not to the measured file {spec}")
        irr = read_irregularity_csv(path)
        L = irr.length if length is None else float(length)
    track = track_input(irr, fade_in=fade_in)
    track.check_covers(track.s0 + L, "the run of --length")
    if L <= fade_in:
        raise UsageError(f"--length {L:g} m: expected more than the --fade-in {fade_in:g} m")
    h = hashlib.sha256(irr.source.encode())
    h.update(np.ascontiguousarray(irr.s).tobytes())
    for c in sorted(irr.values):
        h.update(c.encode() + np.ascontiguousarray(irr.values[c]).tobytes())
    h.update(repr((fade_in, L)).encode())
    return TrackSpec(irr, track, L, h.hexdigest()[:16])


# ----------------------------------------------------------------------------- one run
@dataclass(frozen=True)
class RunFailure:
    """A run that did not finish: ``kind`` "flange_climb" or "numerical" (or "assessment": it ran
    but could not be assessed, e.g. too short), speed (m/s), time (s)."""

    kind: str
    speed: float
    time: float | None
    message: str

    def describe(self) -> str:
        what = {"flange_climb": "flange climb", "assessment": "run not assessable"}.get(self.kind, "numerical failure")
        when = "time unknown" if self.time is None else f"t = {self.time:.4g} s"
        return f"{what} at V = {self.speed:.3f} m/s ({self.speed * KMH_PER_M_S:.1f} km/h), {when}: {self.message}"


class RideRunner:
    """Runs of one case on one track, by model; the fingerprint of what a stored speed depends on.

    Built from the case once (the native model, or the Exudyn simulator's settings); :meth:`run`
    returns the response of one speed or raises :class:`RunFailure`-carrying ``_Failed``.
    """

    def __init__(self, case, model: str, track: TrackSpec, *, y0: float = 0.0, rtol: float = DEFAULT_RTOL):
        from validation.nonlinear_cli import contact_forces_of

        self.case, self.model_name, self.track, self.y0, self.rtol = case, model, track, float(y0), float(rtol)
        self.forces = contact_forces_of(case)
        if model == "native":
            from native_model.vehicle.compiled_dynamics import compiled_path_refusal
            from native_model.vehicle.model import vehicle_model

            self.native = vehicle_model(case, forces=self.forces)
            self.engine = "compiled" if compiled_path_refusal(self.native) is None else "reference"
            self.assembly = self.native.assembly
            settings = ("native", self.engine, self.rtol)
        else:
            from exudyn_models.nonlinear_simulator import exudyn_vehicle_simulator
            from railcore.vehicle_assembly import assemble

            self.exudyn = exudyn_vehicle_simulator(case, self.forces, output_period=OUTPUT_PERIOD)
            self.assembly = assemble(case.vehicle, case.kinematics)
            settings = ("exudyn", self.exudyn.step, repr(self.exudyn.contact))
        from railcore.track_input import wheelset_arms

        self.arms = wheelset_arms(self.assembly)
        self.settings = settings

    @property
    def t_skip_distance(self) -> float:
        """Track the vehicle runs before its last wheelset is past the fade-in, m."""
        return self.track.track.fade_in + float(-np.min(self.arms))

    def fingerprint(self, ride_settings) -> str:
        parts = [repr((self.case.name, self.case.vehicle, self.forces, self.settings, self.y0, OUTPUT_PERIOD,
                       self.track.digest, asdict(ride_settings), STORE_VERSION, RESULTS_VERSION))]
        from railcore.parameters import WheelRailProfiles

        paths = sorted({str(p) for w in self.case.vehicle.wheelsets if isinstance(w.profile, WheelRailProfiles)
                        for p in (w.profile.wheel_path, w.profile.rail_path)})
        parts += [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in paths]
        return hashlib.sha256("|".join(parts).encode()).hexdigest()[:16]

    def run(self, V: float, progress=None):
        """The response at ``V`` (m/s) over the track's length; raises :class:`_Failed`."""
        from railcore.nonlinear_speed import fraction_progress

        t_end = self.track.length / V
        report = fraction_progress(progress, t_end, lambda t: V, self.y0)
        if self.model_name == "native":
            from native_model.vehicle.simulation import VehicleSimulationError, simulate

            try:
                r = simulate(self.native, V, t_end=t_end, y0=self.y0, output_period=OUTPUT_PERIOD, rtol=self.rtol,
                             atol=self.rtol * 1e-3, engine=self.engine, progress=report, track=self.track.track)
            except VehicleSimulationError as exc:
                raise _Failed(RunFailure(exc.kind, V, exc.time, str(exc))) from None
            if r.event == "flange_climb":
                raise _Failed(RunFailure("flange_climb", V, float(r.t[-1]),
                                         "a wheelset's |y| reached the flange-climb limit"))
            return r
        from exudyn_models.vehicle import simulate

        sim = self.exudyn
        try:
            r = simulate(self.case, V, self.y0, t_end, sim.contact, step=sim.step, output_period=OUTPUT_PERIOD,
                         forces=self.forces, progress=report, track=self.track.track)
        except SimulationError as exc:
            f = sim._failure(exc, V)  # the Exudyn simulator's reading: a table left on a flange is a climb
            raise _Failed(RunFailure(f.kind, V, f.time, str(exc))) from None
        if sim.climb_limit is not None:
            y = np.stack([np.asarray(v) for v in r.y.values()])
            past = np.nonzero(np.max(np.abs(y), axis=0) > sim.climb_limit)[0]
            if past.size:
                raise _Failed(RunFailure("flange_climb", V, float(r.t[past[0]]),
                                         f"|y| passed {sim.climb_limit * 1e3:.1f} mm, past the flange"))
        return r


class _Failed(Exception):
    def __init__(self, failure: RunFailure):
        super().__init__(failure.describe())
        self.failure = failure


# ----------------------------------------------------------------------------- the store
class RideStore:
    """Finished speeds of ``railhunt ride`` in one JSON file, by fingerprint and speed (a
    temporary file renamed into place: a Ctrl-C never leaves half a file)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.data = {"version": STORE_VERSION, "runs": {}, "critical_speeds": {}}
        if self.path.exists():
            try:
                data = json.loads(self.path.read_text())
            except (OSError, ValueError) as exc:
                raise UsageError(f"store {self.path}: cannot read it ({exc}); remove it to start again") from None
            if not isinstance(data, dict) or data.get("version") != STORE_VERSION:
                raise UsageError(f"store {self.path}: not a ride store of version {STORE_VERSION}; remove it")
            self.data = data

    @staticmethod
    def key(fingerprint: str, V: float) -> str:
        return f"{fingerprint}|{V:.9g}"

    def get(self, fingerprint: str, V: float):
        return self.data["runs"].get(self.key(fingerprint, V))

    def put(self, fingerprint: str, V: float, entry: dict) -> None:
        self.data["runs"][self.key(fingerprint, V)] = entry
        self._write()

    def _merge_file(self) -> None:
        # another command on the same store may have added speeds since this one read it: keep them
        try:
            on_disk = json.loads(self.path.read_text())
        except (OSError, ValueError):
            return
        if isinstance(on_disk, dict) and on_disk.get("version") == STORE_VERSION:
            for part in ("runs", "critical_speeds"):
                self.data[part] = {**on_disk.get(part, {}), **self.data[part]}

    def _write(self) -> None:
        self._merge_file()
        tmp = self.path.with_suffix(self.path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.data))
        os.replace(tmp, self.path)

    def __len__(self) -> int:
        return len(self.data["runs"])


# ----------------------------------------------------------------------------- the sweep
@dataclass(frozen=True)
class SpeedResult:
    """One speed of the sweep: its assessment or its failure, whether it came from the store."""

    speed: float
    assessment: object | None
    failure: RunFailure | None
    stored: bool
    wall_time: float
    sim_time: float

    def to_json(self) -> dict:
        d = {"speed_m_s": self.speed, "speed_kmh": self.speed * KMH_PER_M_S, "stored": self.stored,
             "wall_time_s": self.wall_time, "simulated_s": self.sim_time}
        if self.failure is not None:
            d["failure"] = asdict(self.failure)
        else:
            d["assessment"] = self.assessment.to_json()
        return d


def run_sweep(runner: RideRunner, speeds, ride_settings_of, *, store: RideStore | None = None, progress=None,
              run_progress=None) -> list[SpeedResult]:
    """Each speed's run and assessment (from the store when it holds it); ``ride_settings_of(V)``
    gives the assessment settings at V."""
    from validation.ride import RunAssessment, RunCurves, assess_run

    out = []
    for V in speeds:
        settings = ride_settings_of(V)
        fp = runner.fingerprint(settings)
        entry = store.get(fp, V) if store is not None else None
        if entry is not None:
            if "failure" in entry:
                r = SpeedResult(V, None, RunFailure(**entry["failure"]), True, entry["wall_time_s"], entry["simulated_s"])
            else:
                r = SpeedResult(V, RunAssessment.from_json(entry["assessment"], RunCurves.from_json(entry["curves"])),
                                None, True, entry["wall_time_s"], entry["simulated_s"])
        else:
            wall = time.perf_counter()
            try:
                response = runner.run(V, run_progress)
                sim_time = float(response.t[-1])
                try:
                    a = assess_run(response, V, runner.case.vehicle, settings)
                except ValueError as exc:
                    raise _Failed(RunFailure("assessment", V, None, str(exc))) from None
                r = SpeedResult(V, a, None, False, time.perf_counter() - wall, sim_time)
                entry = {"assessment": a.to_json(), "curves": a.curves.to_json()}
            except _Failed as exc:
                r = SpeedResult(V, None, exc.failure, False, time.perf_counter() - wall, 0.0)
                entry = {"failure": asdict(exc.failure)}
            if store is not None:
                store.put(fp, V, entry | {"wall_time_s": r.wall_time, "simulated_s": r.sim_time})
        if progress is not None:
            progress(speed_line(r))
        out.append(r)
    return out


def speed_line(r: SpeedResult) -> str:
    """The progress line of a finished speed."""
    head = f"V = {r.speed:.3f} m/s ({r.speed * KMH_PER_M_S:.1f} km/h)"
    tail = " [stored]" if r.stored else f" ({r.sim_time:.1f} s simulated in {r.wall_time:.1f} s)"
    if r.failure is not None:
        return f"{head}: FAILED: {r.failure.describe()}{' [stored]' if r.stored else f' (after {r.wall_time:.1f} s)'}"
    a = r.assessment
    nmv = "-" if a.N_MV is None else f"{a.N_MV:.3f}"
    worst = max((c.ratio for c in (*a.normal, *a.simplified)), default=float("nan"))
    return f"{head}: N_MV {nmv}, EN 14363 worst ratio {worst:.3f}{tail}"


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
