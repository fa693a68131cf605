"""The runs of ``railhunt ride`` (``docs/ride_quality.md``, "The ride command"): the track of a
command, one run of either model at one speed with its failure named, the store of finished speeds
and the sweep over speeds. Used by :mod:`validation.ride_cli` (the command) and
:mod:`validation.ride_comparison` (both models on one track); imports neither, nor
:mod:`validation.api`.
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

from railcore.errors import SimulationError
from railcore.parameters import KMH_PER_M_S
from validation.cli_common import UsageError

#: Default length of a realization, m (36 s at 200 km/h, the issue's benchmark run).
DEFAULT_LENGTH = 2000.0
#: Default fade-in of the irregularities, m (railcore.track_input's).
DEFAULT_FADE_IN = 20.0
#: Output period of the runs, s: 500 Hz, above the weightings' 400 Hz (railcore.ride.weighting).
OUTPUT_PERIOD = 2e-3
#: Native integrator tolerance of the ride runs (the compiled engine's RK45; atol = rtol x 1e-3):
#: measured against rtol 1e-8 on german_high, seed 0 (benchmarks/bench_ride.py; docs/ride_quality.md,
#: "The native tolerance"), N_MV within 1.2e-5 and the largest EN 14363 ratio within 5.8e-4
#: (high_speed_car at 200 km/h on 2 km; manchester_car at 100 and 160 km/h on 600 m), 2.5 times
#: cheaper than 1e-6; at 1e-3 a spectrum peak's f0 switched and the ratio moved by 2 %.
DEFAULT_RTOL = 1e-4
STORE_VERSION = 1
#: Version of what a stored speed holds (in each fingerprint): 2 measures the sliding windows'
#: ends from the run's start.
RESULTS_VERSION = 2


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
            # a run that could not be assessed is a fault of the assessment, not an outcome of the run:
            # not kept, so that a fixed assessment runs it again
            if store is not None and not (r.failure is not None and r.failure.kind == "assessment"):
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
    worst = float("nan") if a.worst_ratio is None else a.worst_ratio
    return f"{head}: N_MV {nmv}, EN 14363 worst ratio {worst:.3f}{tail}"


__all__ = ["DEFAULT_FADE_IN", "DEFAULT_LENGTH", "DEFAULT_RTOL", "OUTPUT_PERIOD", "RideRunner", "RideStore",
           "RunFailure", "SpeedResult", "TrackSpec", "build_track", "run_sweep", "speed_line"]
