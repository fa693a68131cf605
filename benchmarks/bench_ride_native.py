"""The native ride run's integrator settings: cost and accuracy of the compiled engine on irregular track.

    .venv/bin/python benchmarks/bench_ride_native.py                               # ~2 min + the reference
    .venv/bin/python benchmarks/bench_ride_native.py --rtols 1e-3 --option crossing=redo --option crossing=dense
    .venv/bin/python benchmarks/bench_ride_native.py --reference-json ref.json     # keep the reference run

The issue's ride run, ``--case`` (default ``high_speed_car``, the built-in car that runs stably at
200 km/h) on ``--length`` m (default 2000: 36 s simulated) of ``german_high`` track, seed 0, 3-70 m,
fade-in 20 m, at 200 km/h, on the compiled engine
(:func:`native_model.vehicle.compiled_simulation.simulate_compiled`) with derived outputs every 2 ms
(what the assessment needs), one thread. For each rtol of ``--rtols`` (atol = rtol x 1e-3) and each
``--option`` (keyword=value of ``simulate_compiled``, e.g. ``crossing=dense``, ``loads=plain``;
several options of one run joined by commas; none: the defaults), ``--repeats`` runs after a
warm-up: right-hand-side evaluations, accepted / rejected steps, crossings, cut-backs, normal-load
passes per evaluation, CPU time of the whole call (``time.process_time``, median; the integration's
and derived outputs' wall times of the last run beside it), the real-time factor on CPU (36 s / CPU
s; the issue's target >= 10) and the errors of N_MV (EN 12299) and of the largest EN 14363 ratio
against one run at ``--reference-rtol`` (default 1e-7, default options), relative. The load average
is printed at the start and the end.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402


def parse_options(text: str) -> dict:
    """``"a=1,b=x"`` -> {"a": 1, "b": "x"} (numbers as float, else strings); ``""`` -> {}."""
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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--case", default="high_speed_car")
    p.add_argument("--length", type=float, default=2000.0, help="track length, m")
    p.add_argument("--speed-kmh", type=float, default=200.0)
    p.add_argument("--rtols", default="1e-2,1e-3", help="comma-separated rtols (atol = rtol x 1e-3)")
    p.add_argument("--option", action="append", default=None,
                   help="simulate_compiled keyword=value[,keyword=value] of one variant (repeatable)")
    p.add_argument("--reference-rtol", type=float, default=1e-7)
    p.add_argument("--reference-json", default=None,
                   help="file holding the reference's N_MV and worst ratio (read if present, else written)")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    rtols = [float(x) for x in args.rtols.split(",") if x.strip()]
    variants = [parse_options(o) for o in (args.option or [""])]

    from native_model.vehicle.compiled_simulation import simulate_compiled
    from native_model.vehicle.model import vehicle_model
    from railcore.case_file import load_case
    from railcore.track_input import wheelset_arms
    from validation.ride import RideSettings, assess_run
    from validation.ride_runs import build_track

    V = args.speed_kmh / 3.6
    case = load_case(args.case)
    model = vehicle_model(case, forces=case.contact_forces)
    track = build_track("german_high", length=args.length, seed=0)
    t_end = args.length / V
    settings = RideSettings(t_skip=(20.0 - float(wheelset_arms(model.assembly).min())) / V)

    def run(rtol, opts, t=t_end):
        c0 = time.process_time()
        r = simulate_compiled(model, V, t_end=t, output_period=2e-3, rtol=rtol, atol=rtol * 1e-3,
                              track=track.track, **opts)
        return r, time.process_time() - c0

    print(f"native ride run: {case.name}, {track.irregularity.source}, {args.length:g} m at {V:.3f} m/s "
          f"({t_end:.2f} s simulated), compiled, one thread; Python {platform.python_version()}, "
          f"{platform.machine()}; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    run(rtols[0], variants[0], 0.2)  # warm-up: numba's cache, the contact tables
    ref = None
    if args.reference_json and os.path.exists(args.reference_json):
        with open(args.reference_json) as fh:
            ref = json.load(fh)
        if ref.get("rtol") != args.reference_rtol or ref.get("length") != args.length or ref.get("case") != case.name:
            ref = None
    if ref is None:
        r, cpu = run(args.reference_rtol, {})
        a = assess_run(r, V, case.vehicle, settings)
        ref = {"rtol": args.reference_rtol, "length": args.length, "case": case.name, "N_MV": a.N_MV,
               "worst": a.worst_ratio, "cpu": cpu, "nfev": r.stats["nfev"]}
        if args.reference_json:
            with open(args.reference_json, "w") as fh:
                json.dump(ref, fh)
    print(f"reference rtol {ref['rtol']:g}: N_MV {ref['N_MV']:.7f}, worst EN 14363 ratio {ref['worst']:.7f} "
          f"({ref['nfev']} evaluations, {ref['cpu']:.1f} s CPU)")
    print(f"{'rtol':>6} {'options':>28} {'evals':>8} {'acc/rej':>13} {'cross':>6} {'cut':>5} {'passes':>6} "
          f"{'CPU s':>6} {'integ':>6} {'deriv':>5} {'x RT':>5} {'N_MV':>9} {'EN14363':>9}  CPU repeats")
    for rtol in rtols:
        for opts in variants:
            cpus = []
            for _ in range(args.repeats):
                r, cpu = run(rtol, opts)
                cpus.append(cpu)
            a = assess_run(r, V, case.vehicle, settings)
            s, cpu = r.stats, statistics.median(cpus)
            name = ",".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in opts.items()) or "default"
            print(f"{rtol:6.0e} {name:>28} {s['nfev']:8d} {s['accepted_steps']:6d}/{s['rejected_steps']:<6d} "
                  f"{s['breakpoint_crossings']:6d} {s['cut_backs']:5d} {s['load_passes_per_evaluation']:6.2f} "
                  f"{cpu:6.2f} {s['wall_time_s']:6.2f} {s['derived_wall_time_s']:5.2f} {t_end / cpu:5.2f} "
                  f"{a.N_MV / ref['N_MV'] - 1:+9.1e} {a.worst_ratio / ref['worst'] - 1:+9.1e}  "
                  + " ".join(f"{c:.2f}" for c in cpus), flush=True)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
