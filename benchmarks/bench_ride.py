"""Ride runs on irregular track: the built-in car on ERRI high-disturbance track at 200 km/h,
native (compiled) against Exudyn (benchmarks/README.md, "bench_ride.py").

    .venv/bin/python benchmarks/bench_ride.py                      # ~3 min native + ~10 min Exudyn
    .venv/bin/python benchmarks/bench_ride.py --skip-exudyn        # the native part only
    .venv/bin/python benchmarks/bench_ride.py --skip-exudyn --rtols 1e-2,1e-3,1e-4,1e-6 --reference-rtol 1e-8
    .venv/bin/python benchmarks/bench_ride.py --exudyn-length 60   # a shorter Exudyn stretch

(a) Native: ``--case`` (default ``high_speed_car``, the built-in car that runs stably at 200 km/h:
the Manchester car's nonlinear critical speed is 157 km/h and on this track it climbs its flange at
3.86 s) on ``--length`` m (default 2000 m: 36 s simulated) of ``german_high`` track, seed 0, 3-70 m,
fade-in 20 m, at 200 km/h, the compiled engine as ``railhunt ride`` runs it (derived outputs every
2 ms: floor and frame accelerations, guiding forces) at each of ``--rtols`` (default 1e-6, each
``--repeats`` times after a warm-up run) and once at ``--reference-rtol`` (default 1e-8), atol =
rtol x 1e-3 throughout, single-threaded (OMP/MKL/OpenBLAS/NUMBA threads 1). Per rtol: median wall
and CPU time (``time.process_time``), the integrator's counts (evaluations, accepted / rejected
steps, crossings, cut-backs, normal-load passes per evaluation), the real-time factor on CPU
(simulated / CPU s) against the issue's target of 10, and the accuracy: N_MV and the largest EN 14363
ratio against the reference run's.
(b) Exudyn: the same case, track and speed over the first ``--exudyn-length`` m (default 100 m) at
the generalized-alpha step of its nonlinear simulator (0.25 ms) and at 0.5 ms; CPU per simulated
second, and the misfit of each against the native reference over the same stretch: NRMS of
``floor.mid.ay`` and ``w1.sum_Y`` (an N_MV needs 5 s blocks: the stretch is the misfit of the
signals N_MV is made of). The ratio Exudyn / native is that of the CPU times per simulated second.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def worst_ratio(a) -> float:
    """The largest EN 14363 ratio (rms / limit) of an assessment, normal and simplified methods."""
    return max(c.ratio for c in (*a.normal, *a.simplified))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--length", type=float, default=2000.0, help="native track length, m")
    p.add_argument("--exudyn-length", type=float, default=100.0, help="Exudyn stretch, m")
    p.add_argument("--skip-exudyn", action="store_true")
    p.add_argument("--speed-kmh", type=float, default=200.0, help="speed, km/h (default 200)")
    p.add_argument("--track", default="german_high", help="spectrum (default german_high)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--case", default="high_speed_car", help="built-in car or case file (default high_speed_car)")
    p.add_argument("--rtols", default="1e-6",
                   help="comma-separated native rtols to time, each --repeats times (default 1e-6, what railhunt ride runs)")
    p.add_argument("--reference-rtol", type=float, default=1e-8,
                   help="the native reference's rtol, run once (default 1e-8); atol = rtol x 1e-3 throughout")
    args = p.parse_args(argv)
    try:
        rtols = [float(x) for x in args.rtols.split(",") if x.strip()]
    except ValueError:
        p.error(f"--rtols: comma-separated positive numbers, got {args.rtols!r}")
    if not rtols or min(rtols) <= 0.0 or args.reference_rtol <= 0.0:
        p.error(f"--rtols and --reference-rtol: positive numbers, got {args.rtols!r}, {args.reference_rtol!r}")

    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.simulation import simulate
    from railcore.case_file import load_case
    from railcore.track_input import wheelset_arms
    from validation.compare import nrms
    from validation.ride import RideSettings, assess_run
    from validation.ride_runs import build_track

    V = args.speed_kmh / 3.6
    case = load_case(args.case)
    model = vehicle_model(case, forces=case.contact_forces)
    track = build_track(args.track, length=args.length, seed=args.seed)
    t_end = args.length / V
    # skip until the last wheelset is past the 20 m fade-in
    settings = RideSettings(t_skip=(20.0 - float(wheelset_arms(model.assembly).min())) / V)

    def native(rtol, length_t=t_end):
        t0, c0 = time.perf_counter(), time.process_time()
        r = simulate(model, V, t_end=length_t, output_period=2e-3, rtol=rtol, atol=rtol * 1e-3, engine="compiled",
                     track=track.track)
        return r, time.perf_counter() - t0, time.process_time() - c0

    print(f"railhunt ride benchmark: {case.name}, {track.irregularity.source}, {args.length:g} m at "
          f"{V:.3f} m/s ({t_end:.2f} s simulated); Python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()}; load {os.getloadavg()[0]:.2f}", flush=True)
    print(f"(a) native, compiled engine, single-threaded; reference rtol {args.reference_rtol:g} (atol = rtol x 1e-3)")
    native(rtols[0], 0.2)  # warm-up: numba's cache and the contact tables
    rows = {}
    from native_model.vehicle.simulation import VehicleSimulationError

    for rtol in sorted(set(rtols) | {args.reference_rtol}, reverse=True):
        walls, cpus = [], []
        for _ in range(args.repeats if rtol in rtols else 1):
            try:
                r, wall, cpu = native(rtol)
            except VehicleSimulationError as exc:  # the car leaves its table: no benchmark at this speed
                print(f"  rtol {rtol:g}: FAILED ({exc.kind}): {exc}")
                return 1
            walls.append(wall)
            cpus.append(cpu)
        a = assess_run(r, V, case.vehicle, settings)
        rows[rtol] = (r, a, walls, cpus)
        med, cpu = statistics.median(walls), statistics.median(cpus)
        s = r.stats
        print(f"  rtol {rtol:g}: wall {med:.2f} s, CPU {cpu:.2f} s (medians of {len(walls)}: wall "
              f"{', '.join(f'{w:.2f}' for w in walls)}; CPU {', '.join(f'{c:.2f}' for c in cpus)}), integration "
              f"{s.get('wall_time_s', float('nan')):.2f} s + derived outputs {s.get('derived_wall_time_s', float('nan')):.2f} s "
              f"wall; {t_end / cpu:.2f} x real time on CPU (target >= 10: {'PASS' if t_end / cpu >= 10 else 'MISS'}), "
              f"{t_end / med:.2f} x on wall; N_MV {a.N_MV:.6f}, EN 14363 worst ratio {worst_ratio(a):.6f}", flush=True)
        print(f"    evaluations {s.get('nfev', '?')}, accepted / rejected steps {s.get('accepted_steps', '?')} / "
              f"{s.get('rejected_steps', '?')}, crossings {s.get('breakpoint_crossings', '?')}, cut-backs "
              f"{s.get('cut_backs', '?')}, load passes per evaluation {s.get('load_passes_per_evaluation', float('nan')):.3f}",
              flush=True)
    ref = rows[args.reference_rtol][1]
    for rtol in rtols:
        if rtol == args.reference_rtol:
            continue
        a = rows[rtol][1]
        print(f"  accuracy rtol {rtol:g} vs {args.reference_rtol:g}: N_MV {a.N_MV / ref.N_MV - 1:+.2e}, worst EN 14363 "
              f"ratio {worst_ratio(a) / worst_ratio(ref) - 1:+.2e}")
    native_per_s = statistics.median(rows[rtols[0]][3]) / t_end
    if args.skip_exudyn:
        return 0
    import exudyn_models.vehicle as ev
    from exudyn_models.nonlinear_simulator import exudyn_vehicle_simulator

    ref = rows[args.reference_rtol][0]
    T = args.exudyn_length / V
    sim = exudyn_vehicle_simulator(case, case.contact_forces)
    print(f"(b) Exudyn, first {args.exudyn_length:g} m ({T:.2f} s simulated), contact {sim.contact}")
    for step in (sim.step, 2 * sim.step):
        t0, c0 = time.perf_counter(), time.process_time()
        r = ev.simulate(case, V, 0.0, T, sim.contact, step=step, output_period=2e-3, forces=case.contact_forces,
                        track=track.track)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        keep = ref.t <= T + 1e-9
        errs = {n: nrms(ref.t[keep], ref.series(n)[keep], r.t, r.series(n)) for n in ("floor.mid.ay", "w1.sum_Y")}
        print(f"  step {step * 1e3:g} ms: wall {wall:.1f} s, CPU {cpu:.1f} s, {cpu / T:.1f} CPU s per simulated s, "
              f"{cpu / T / native_per_s:.0f} x the native rtol-{rtols[0]:g} run's; NRMS against native rtol "
              f"{args.reference_rtol:g}: " + ", ".join(f"{n} {e:.2e}" for n, e in errs.items()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
