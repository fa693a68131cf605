"""Ride runs on irregular track: the built-in car on ERRI high-disturbance track at 200 km/h,
native (compiled) against Exudyn (benchmarks/README.md, "bench_ride.py").

    .venv/bin/python benchmarks/bench_ride.py                      # ~2 min native + ~45 CPU min Exudyn
    .venv/bin/python benchmarks/bench_ride.py --skip-exudyn        # the native part only
    .venv/bin/python benchmarks/bench_ride.py --skip-exudyn --rtols 1e-2,1e-3,1e-4,1e-6 --reference-rtol 1e-8
    .venv/bin/python benchmarks/bench_ride.py --skip-exudyn --rtols 1e-3 --option crossing=redo,loads=plain --option ""
    .venv/bin/python benchmarks/bench_ride.py --out DIR --skip-native --exudyn-only --exudyn-steps 1.25e-4 &
    .venv/bin/python benchmarks/bench_ride.py --out DIR --skip-native --exudyn-only --exudyn-steps 1e-3,5e-4,2.5e-4
    .venv/bin/python benchmarks/bench_ride.py --out DIR --skip-native --rtols 1e-2,1e-3,1e-4,1e-6  # the table

(a) Native: ``--case`` (default ``high_speed_car``, the built-in car that runs stably at 200 km/h:
the Manchester car's nonlinear critical speed is 157 km/h and on this track it climbs its flange at
3.86 s) on ``--length`` m (default 2000 m: 36 s simulated) of ``german_high`` track, seed 0, 3-70 m,
fade-in 20 m, at 200 km/h, the compiled engine as ``railhunt ride`` runs it (derived outputs every
2 ms: floor and frame accelerations, guiding forces) at each of ``--rtols`` (default
``validation.ride_runs.DEFAULT_RTOL``, 1e-4, what ``railhunt ride`` runs; each ``--repeats`` times
after a warm-up run) and once at ``--reference-rtol`` (default 1e-8), atol =
rtol x 1e-3 throughout, single-threaded (OMP/MKL/OpenBLAS/NUMBA threads 1). Per rtol: median wall
and CPU time (``time.process_time``), the integrator's counts (evaluations, accepted / rejected
steps, crossings, cut-backs, normal-load passes per evaluation), the real-time factor on CPU
(simulated / CPU s) against the issue's target of 10, and the accuracy: N_MV and the largest EN 14363
ratio against the reference run's. Each ``--option`` (keyword=value of
:func:`native_model.vehicle.compiled_simulation.simulate_compiled`, e.g. ``crossing=redo``,
``loads=plain``, several of one variant joined by commas; ``""``: the defaults; none given: the
defaults only) is one variant of the integrator timed at each rtol, so that a setting and its exact
twin are measured in the same run; the reference always runs with the defaults.
(b) Exudyn at the same accuracy: over the first ``--exudyn-length`` m (default 1000 m: 18 s at
200 km/h, three 5-s blocks of N_MV after the fade-in) of the same track, each formulation's own
discretization error against its own converged run: the native at each of ``--rtols`` against
``--reference-rtol``, Exudyn (generalized-alpha, fixed step) at each of ``--exudyn-steps`` against
the smallest of them (h/2 or h/4 of the steps it judges), measured on what the assessment reports:
N_MV (largest over the floor points) and the worst EN 14363 ratio (relative errors), NRMS of
``floor.mid.ay`` and ``w1.sum_Y`` after the fade-in. Per native rtol, the largest Exudyn step whose
four errors are all at most the native's, at that step and at every finer one run, is "the same
accuracy" (per quantity too), and the CPU ratio Exudyn / native is printed for it (the whole
``simulate`` call of each, ``time.process_time``); when no step run matches, the ratio at the finest
judged step is a lower bound, and a step extrapolated with the observed order of convergence is
printed, marked so, when it lies above the reference step (below it the errors are not measured).
The cross-model difference (the native reference, with the ride's pair gauge pose and with the exact
per-side one, against the finest Exudyn run: a difference of the models, not a discretization
error) is printed beside.

Each finished run of (b) is kept in ``--out`` (``rows.json`` and one ``.npz`` of its two series per
run) and re-used from there: several processes may run different ``--exudyn-steps`` of one
campaign into one directory (``--exudyn-only``), and a last call with every step prints the table.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402


SIGNALS = ("floor.mid.ay", "w1.sum_Y")
OUTPUT_PERIOD = 2e-3  # s, derived outputs / Exudyn sensors
QUANTITIES = ("N_MV", "EN 14363", *(f"NRMS {s}" for s in SIGNALS))


class RowStore:
    """Finished runs of part (b) in a directory: ``rows.json`` (key -> row) and ``<n>.npz`` (the run's
    time and :data:`SIGNALS`); None keeps them in memory only. Each ``put`` re-reads the file first,
    so that processes writing different keys to one directory keep each other's rows."""

    def __init__(self, directory):
        self.dir = None if directory is None else Path(directory)
        self.mem = {}
        if self.dir is not None:
            self.dir.mkdir(parents=True, exist_ok=True)

    def _rows(self) -> dict:
        f = self.dir / "rows.json"
        return json.loads(f.read_text()) if f.exists() else {}

    def get(self, key: str):
        """(row, series) or None."""
        if self.dir is None:
            return self.mem.get(key)
        row = self._rows().get(key)
        if row is None:
            return None
        with np.load(self.dir / row["series_file"]) as z:
            return row, {k: z[k] for k in z.files}

    def put(self, key: str, row: dict, series: dict) -> None:
        if self.dir is None:
            self.mem[key] = (row, series)
            return
        import fcntl

        name = hashlib.sha256(key.encode()).hexdigest()[:16] + ".npz"
        np.savez(self.dir / name, **series)
        with open(self.dir / "rows.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # read-modify-write: another process may be adding its row
            rows = self._rows()
            rows[key] = dict(row, series_file=name)
            tmp = self.dir / f"rows.json.{os.getpid()}"
            tmp.write_text(json.dumps(rows, indent=1, sort_keys=True))
            tmp.replace(self.dir / "rows.json")


def _git_head() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parents[1], check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _row_of(response, assessment, cpu: float, wall: float, t_skip: float, stats: dict):
    """The stored row and series of one run (series from ``t_skip`` on: the assessed part)."""
    t = np.asarray(response.t)
    keep = t >= t_skip
    series = {"t": t[keep], **{s: np.asarray(response.series(s))[keep] for s in SIGNALS}}
    row = {"N_MV": float(assessment.N_MV), "EN 14363": assessment.worst_ratio, "cpu_s": float(cpu),
           "wall_s": float(wall), "load": os.getloadavg()[0], "git": _git_head(),
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "stats": stats}
    return row, series


def _errors(row, series, ref_row, ref_series) -> dict:
    """|relative error| of N_MV and of the worst EN 14363 ratio, NRMS of :data:`SIGNALS` (on the
    output grid), of one run against a reference run."""
    from validation.compare import nrms

    e = {q: abs(row[q] / ref_row[q] - 1.0) for q in ("N_MV", "EN 14363")}
    for s in SIGNALS:
        e[f"NRMS {s}"] = nrms(ref_series["t"], ref_series[s], series["t"], series[s], step=OUTPUT_PERIOD)
    return e


def _fmt_errors(e: dict) -> str:
    return ", ".join(f"{q} {e[q]:.2e}" for q in QUANTITIES)


def exudyn_part(args, case, model, track, V, rtols, native, settings) -> int:
    """Part (b): module docstring."""
    import exudyn_models.vehicle as ev
    from exudyn_models.nonlinear_simulator import exudyn_vehicle_simulator
    from railcore.errors import SimulationError
    from validation.ride import assess_run

    steps = sorted(args.exudyn_steps, reverse=True)
    L = args.exudyn_length
    T = L / V
    store = RowStore(args.out)
    sim = exudyn_vehicle_simulator(case, case.contact_forces)
    where = f"{case.name}|{V:.9g}|{track.digest}|{L:g}"
    print(f"(b) the same accuracy, first {L:g} m ({T:.2f} s simulated, assessed from t = {settings.t_skip:.3f} s); "
          f"Exudyn generalized-alpha, contact {sim.contact}; runs kept in {args.out or '(memory)'}", flush=True)

    def one(kind: str, setting: float):
        key = f"{kind}|{setting:.6g}|{where}"
        got = None if (kind.startswith("native") and args.rerun_native) else store.get(key)
        if got is not None:
            return got
        t0, c0 = time.perf_counter(), time.process_time()
        if kind.startswith("native"):  # "native" (the ride's pair gauge pose) or "native_per_side"
            r, _, _ = native(setting, T, "per_side" if kind == "native_per_side" else "pair")
            s = r.stats
            stats = {k: s.get(k) for k in ("nfev", "accepted_steps", "rejected_steps", "breakpoint_crossings",
                                            "cut_backs", "load_passes_per_evaluation")}
        else:
            try:
                r = ev.simulate(case, V, 0.0, T, sim.contact, step=setting, output_period=OUTPUT_PERIOD,
                                forces=case.contact_forces, track=track.track)
            except SimulationError as exc:
                print(f"  Exudyn step {setting * 1e3:g} ms: FAILED: {exc}", flush=True)
                return None
            stats = {k: r.stats.get(k) for k in ("steps", "newton_iterations", "jacobian_updates", "cpu_time_s")}
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        try:
            assessment = assess_run(r, V, case.vehicle, settings)
        except ValueError as exc:  # e.g. unevenly spaced samples: the run is kept out of the table
            print(f"  {kind} {setting:g}: not assessable: {exc}", flush=True)
            return None
        row, series = _row_of(r, assessment, cpu, wall, settings.t_skip, stats)
        store.put(key, row, series)
        print(f"  ran {kind} {setting:g}: CPU {cpu:.1f} s, wall {wall:.1f} s, load {row['load']:.2f}", flush=True)
        return row, series

    natives = {}
    if not args.exudyn_only:
        for rtol in sorted(set(rtols) | {args.reference_rtol}, reverse=True):
            natives[rtol] = one("native", rtol)
    exudyns = {h: one("exudyn", h) for h in steps}
    exudyns = {h: v for h, v in exudyns.items() if v is not None}
    if args.exudyn_only or not exudyns:
        return 0
    if any(v is None for v in natives.values()):
        print("  a native run could not be assessed: no table")
        return 1
    n_ref = natives[args.reference_rtol]
    print(f"  native (the whole simulate call; reference rtol {args.reference_rtol:g}):")
    n_err = {}
    for rtol, (row, ser) in natives.items():
        s = row["stats"]
        line = (f"    rtol {rtol:g}: CPU {row['cpu_s']:.2f} s ({row['cpu_s'] / T:.3f} CPU s per simulated s, "
                f"{T / row['cpu_s']:.2f} x real time), {s['nfev']} evaluations, {s['accepted_steps']} / "
                f"{s['rejected_steps']} steps, {s['breakpoint_crossings']} crossings, "
                f"{s['load_passes_per_evaluation']:.2f} load passes per evaluation; N_MV {row['N_MV']:.6f}, "
                f"EN 14363 {row['EN 14363']:.6f}")
        if rtol != args.reference_rtol:
            n_err[rtol] = _errors(row, ser, *n_ref)
            line += f"\n      error against rtol {args.reference_rtol:g}: {_fmt_errors(n_err[rtol])}"
        print(line)
    h_ref = min(exudyns)
    x_ref = exudyns[h_ref]
    print(f"  Exudyn (the whole simulate call; reference step {h_ref * 1e3:g} ms):")
    x_err = {}
    for h, (row, ser) in sorted(exudyns.items(), reverse=True):
        s = row["stats"]
        line = (f"    step {h * 1e3:g} ms: CPU {row['cpu_s']:.1f} s ({row['cpu_s'] / T:.2f} CPU s per simulated s), "
                f"{s['steps']} steps, {s['newton_iterations'] / max(s['steps'], 1):.2f} Newton iterations per step, "
                f"{s['jacobian_updates']} Jacobians, load {row['load']:.1f}; N_MV {row['N_MV']:.6f}, "
                f"EN 14363 {row['EN 14363']:.6f}")
        if h != h_ref:
            x_err[h] = _errors(row, ser, *x_ref)
            line += f"\n      error against step {h_ref * 1e3:g} ms: {_fmt_errors(x_err[h])}"
        print(line)
    print("  the same accuracy (every quantity's Exudyn error <= the native's):")
    judged = sorted(x_err, reverse=True)
    for rtol, en in sorted(n_err.items(), reverse=True):
        cpu_n = natives[rtol][0]["cpu_s"]
        # per quantity: the largest step from which on every finer judged step matches too (an error
        # that falls below the native's once by chance and rises again does not count)
        per = {}
        for q in QUANTITIES:
            ok = [h for h in judged if all(x_err[g][q] <= en[q] for g in judged if g <= h)]
            per[q] = max(ok) if ok else None
        print(f"    native rtol {rtol:g}, per quantity: " + ", ".join(
            f"{q} {'none' if h is None else f'{h * 1e3:g} ms'}" for q, h in per.items()))
        if all(h is not None for h in per.values()):
            match = min(per.values())
            cpu_x = exudyns[match][0]["cpu_s"]
            print(f"      all four: Exudyn step {match * 1e3:g} ms; CPU Exudyn / native = {cpu_x:.1f} / {cpu_n:.2f} s "
                  f"= {cpu_x / cpu_n:.0f}")
            continue
        h2 = judged[-1]  # the finest judged step
        bound = exudyns[h2][0]["cpu_s"] / cpu_n
        line = (f"      all four: no Exudyn step run matches; CPU Exudyn / native > {bound:.0f} (the finest judged "
                f"step, {h2 * 1e3:g} ms, costs {exudyns[h2][0]['cpu_s']:.0f} s and is still less accurate)")
        if len(judged) >= 2:
            h1 = judged[-2]
            need = {q: en[q] / x_err[h2][q] for q in QUANTITIES if per[q] is None}
            q = min(need, key=need.get)
            p_obs = math.log(x_err[h1][q] / x_err[h2][q]) / math.log(h1 / h2) if x_err[h2][q] > 0 else float("nan")
            if p_obs > 0.1:
                h_x = h2 * need[q] ** (1.0 / p_obs)
                if h_x >= h_ref:  # within the runs' reach: errors are measured against h_ref
                    cpu_x = exudyns[h2][0]["cpu_s"] * h2 / h_x  # in proportion to the steps
                    line += (f"; EXTRAPOLATED from {q} (order {p_obs:.2f} from {h1 * 1e3:g} and {h2 * 1e3:g} ms): step "
                             f"{h_x * 1e3:.3g} ms, CPU ~{cpu_x:.0f} s, ratio ~{cpu_x / cpu_n:.0f}")
                else:
                    line += (f"; {q} would need a step below the reference's {h_ref * 1e3:g} ms (order {p_obs:.2f}: "
                             f"{h_x * 1e3:.2g} ms), beyond what these runs measure")
        print(line)
    # the native reference also with the exact per-side gauge pose (docs/track_irregularities.md, T16-T18),
    # the twin of Exudyn's per-side contact
    n_side = one("native_per_side", args.reference_rtol)
    for label, ref in (("pair gauge pose, the ride's", n_ref), ("exact per-side gauge pose", n_side)):
        d = _errors(x_ref[0], x_ref[1], *ref)
        print(f"  cross-model (Exudyn {h_ref * 1e3:g} ms against native rtol {args.reference_rtol:g}, {label}; a model "
              f"difference): N_MV {x_ref[0]['N_MV'] / ref[0]['N_MV'] - 1:+.2e}, EN 14363 "
              f"{x_ref[0]['EN 14363'] / ref[0]['EN 14363'] - 1:+.2e}, "
              + ", ".join(f"NRMS {s} {d[f'NRMS {s}']:.2e}" for s in SIGNALS))
    return 0


def parse_options(text: str) -> dict:
    """``"a=1,b=x"`` -> {"a": 1.0, "b": "x"} (numbers as float, else strings); ``""`` -> {}."""
    out = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        if "=" not in item:
            raise ValueError(f"--option: keyword=value, got {item!r}")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            out[k.strip()] = v.strip()
    return out


def _option_name(opts: dict) -> str:
    return ",".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in opts.items()) or "defaults"


def _floats(p, text: str, name: str) -> list[float]:
    try:
        out = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        out = []
    if not out or min(out) <= 0.0:
        p.error(f"{name}: comma-separated positive numbers, got {text!r}")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--length", type=float, default=2000.0, help="track length and part (a)'s run, m")
    p.add_argument("--exudyn-length", type=float, default=1000.0, help="part (b)'s stretch, m (default 1000)")
    p.add_argument("--exudyn-steps", default="1e-3,5e-4,2.5e-4,1.25e-4",
                   help="part (b)'s Exudyn steps, s (default 1e-3,5e-4,2.5e-4,1.25e-4; the smallest is the reference)")
    p.add_argument("--out", default=None, help="part (b)'s run store, a directory (default: none, in memory)")
    p.add_argument("--skip-native", action="store_true", help="skip part (a)")
    p.add_argument("--skip-exudyn", action="store_true", help="skip part (b)")
    p.add_argument("--exudyn-only", action="store_true",
                   help="part (b) runs its Exudyn steps only (into --out), no native runs and no table")
    p.add_argument("--rerun-native", action="store_true",
                   help="part (b) runs its native rows again (after a change of the native code) instead of "
                        "reading them")
    p.add_argument("--speed-kmh", type=float, default=200.0, help="speed, km/h (default 200)")
    p.add_argument("--track", default="german_high", help="spectrum (default german_high)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--case", default="high_speed_car", help="built-in car or case file (default high_speed_car)")
    from validation.ride_runs import DEFAULT_RTOL

    p.add_argument("--rtols", default=f"{DEFAULT_RTOL:g}",
                   help=f"comma-separated native rtols to time, each --repeats times (default {DEFAULT_RTOL:g}, what "
                        "railhunt ride runs)")
    p.add_argument("--reference-rtol", type=float, default=1e-8,
                   help="the native reference's rtol, run once (default 1e-8); atol = rtol x 1e-3 throughout")
    p.add_argument("--option", action="append", default=None,
                   help="part (a): one integrator variant, simulate_compiled keyword=value[,keyword=value] "
                        "(repeatable; \"\" for the defaults)")
    args = p.parse_args(argv)
    rtols = _floats(p, args.rtols, "--rtols")
    try:
        variants = [parse_options(o) for o in (args.option or [""])]
    except ValueError as exc:
        p.error(str(exc))
    args.exudyn_steps = _floats(p, args.exudyn_steps, "--exudyn-steps")
    if not args.reference_rtol > 0.0:
        p.error(f"--reference-rtol: a positive number, got {args.reference_rtol!r}")
    if max(args.exudyn_steps) > 0.5 * OUTPUT_PERIOD:
        # a step equal to the sensors' period skips samples now and then (measured at 2 ms: 3 ms gaps),
        # and the assessment needs evenly spaced samples at >= 400 Hz
        p.error(f"--exudyn-steps: at most half the output period, {0.5 * OUTPUT_PERIOD:g} s, got "
                f"{max(args.exudyn_steps):g}")
    if not args.skip_exudyn and not 0.0 < args.exudyn_length <= args.length:
        p.error(f"--exudyn-length: in (0, --length = {args.length:g}] m, got {args.exudyn_length:g}")

    from native_model.vehicle.compiled_dynamics import kernel_track
    from native_model.vehicle.compiled_simulation import simulate_compiled
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.simulation import VehicleSimulationError
    from railcore.case_file import load_case
    from railcore.track_input import wheelset_arms
    from validation.ride import RideSettings, assess_run
    from validation.ride_runs import build_track

    V = args.speed_kmh / 3.6
    case = load_case(args.case)
    model = vehicle_model(case, forces=case.contact_forces)
    track = build_track(args.track, length=args.length, seed=args.seed)
    t_end = args.length / V
    # skip until the last wheelset is past the 20 m fade-in
    settings = RideSettings(t_skip=(20.0 - float(wheelset_arms(model.assembly).min())) / V)

    def native(rtol, length_t=t_end, gauge_pose="pair", options=None):
        """The run of ``simulate(..., engine="compiled")`` (what ``railhunt ride`` runs), with the
        integrator's ``options`` passed on."""
        t0, c0 = time.perf_counter(), time.process_time()
        r = simulate_compiled(model, V, t_end=length_t, output_period=OUTPUT_PERIOD, rtol=rtol, atol=rtol * 1e-3,
                              track=kernel_track(model, track.track, gauge_pose, "material"), **(options or {}))
        return r, time.perf_counter() - t0, time.process_time() - c0

    print(f"railhunt ride benchmark: {case.name}, {track.irregularity.source}, {args.length:g} m at "
          f"{V:.3f} m/s ({t_end:.2f} s simulated); Python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()}; git {_git_head()}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
          f"load {os.getloadavg()[0]:.2f}", flush=True)
    if not (args.skip_native and (args.skip_exudyn or args.exudyn_only)):
        native(rtols[0], 0.2)  # warm-up: numba's cache and the contact tables
    if not args.skip_native:
        print(f"(a) native, compiled engine, single-threaded; reference rtol {args.reference_rtol:g} "
              f"(atol = rtol x 1e-3)")
        rows = {}
        # each rtol of --rtols with each variant, --repeats times; the reference (defaults) once unless timed
        runs = [(rtol, opts) for rtol in sorted(set(rtols) | {args.reference_rtol}, reverse=True)
                for opts in (variants if rtol in rtols else [{}])]
        if (args.reference_rtol, {}) not in runs:
            runs.append((args.reference_rtol, {}))
        for rtol, opts in runs:
            walls, cpus = [], []
            for _ in range(args.repeats if rtol in rtols else 1):
                try:
                    r, wall, cpu = native(rtol, options=opts)
                except VehicleSimulationError as exc:  # the car leaves its table: no benchmark at this speed
                    print(f"  rtol {rtol:g}, {_option_name(opts)}: FAILED ({exc.kind}): {exc}")
                    return 1
                walls.append(wall)
                cpus.append(cpu)
            a = assess_run(r, V, case.vehicle, settings)
            rows[rtol, _option_name(opts)] = a
            med, cpu = statistics.median(walls), statistics.median(cpus)
            s = r.stats
            print(f"  rtol {rtol:g}, {_option_name(opts)}: wall {med:.2f} s, CPU {cpu:.2f} s (medians of {len(walls)}: "
                  f"wall {', '.join(f'{w:.2f}' for w in walls)}; CPU {', '.join(f'{c:.2f}' for c in cpus)}), "
                  f"integration {s.get('wall_time_s', float('nan')):.2f} s + derived outputs "
                  f"{s.get('derived_wall_time_s', float('nan')):.2f} s wall; {t_end / cpu:.2f} x real time on CPU "
                  f"(target >= 10: {'PASS' if t_end / cpu >= 10 else 'MISS'}), {t_end / med:.2f} x on wall; "
                  f"N_MV {a.N_MV:.6f}, EN 14363 worst ratio {a.worst_ratio:.6f}; load {os.getloadavg()[0]:.2f}",
                  flush=True)
            print(f"    evaluations {s.get('nfev', '?')}, accepted / rejected steps {s.get('accepted_steps', '?')} / "
                  f"{s.get('rejected_steps', '?')}, crossings {s.get('breakpoint_crossings', '?')}, cut-backs "
                  f"{s.get('cut_backs', '?')}, load passes per evaluation "
                  f"{s.get('load_passes_per_evaluation', float('nan')):.3f}", flush=True)
        ref = rows[args.reference_rtol, _option_name({})]
        for (rtol, name), a in rows.items():
            if (rtol, name) == (args.reference_rtol, _option_name({})):
                continue
            print(f"  accuracy rtol {rtol:g}, {name} vs {args.reference_rtol:g}: N_MV {a.N_MV / ref.N_MV - 1:+.2e}, "
                  f"worst EN 14363 ratio {a.worst_ratio / ref.worst_ratio - 1:+.2e}")
    if args.skip_exudyn:
        return 0
    return exudyn_part(args, case, model, track, V, rtols, native, settings)


if __name__ == "__main__":
    sys.exit(main())
