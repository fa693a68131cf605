"""Ride runs on irregular track: the built-in car on ERRI high-disturbance track at 200 km/h,
native (compiled) against Exudyn (benchmarks/README.md, "bench_ride.py").

    .venv/bin/python benchmarks/bench_ride.py                      # ~3 min native + ~10 min Exudyn
    .venv/bin/python benchmarks/bench_ride.py --skip-exudyn        # the native part only
    .venv/bin/python benchmarks/bench_ride.py --exudyn-length 60   # a shorter Exudyn stretch

(a) Native: ``--case`` (default ``manchester_car``; ``high_speed_car`` is the built-in car that runs
stably at 200 km/h: the Manchester car's nonlinear critical speed is 157 km/h and on this track it
climbs its flange at 3.86 s) on ``--length`` m (default 2000 m: 36 s simulated) of
``german_high`` track, seed 0, 3-70 m, fade-in 20 m, at 200 km/h, the compiled engine as ``railhunt
ride`` runs it (rtol 1e-6, derived outputs every 2 ms: floor and frame accelerations, guiding
forces) and at rtol 1e-8 (the reference); median wall time of ``--repeats`` runs after a warm-up
run, single-threaded (OMP/MKL/OpenBLAS/NUMBA threads 1), its real-time factor (simulated / wall)
against the issue's target of 10, and the accuracy: N_MV and the largest EN 14363 ratio at rtol
1e-6 against 1e-8.
(b) Exudyn: the same case, track and speed over the first ``--exudyn-length`` m (default 100 m) at
the generalized-alpha step of its nonlinear simulator (0.25 ms) and at 0.5 ms; wall time per
simulated second, and the accuracy of each against the native reference over the same stretch:
NRMS of ``floor.mid.ay`` and ``w1.sum_Y`` (an N_MV needs 5 s blocks: the stretch is the misfit
of the signals N_MV is made of). The ratio Exudyn / native is that of the wall times per simulated
second at the settings of comparable accuracy.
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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--length", type=float, default=2000.0, help="native track length, m")
    p.add_argument("--exudyn-length", type=float, default=100.0, help="Exudyn stretch, m")
    p.add_argument("--skip-exudyn", action="store_true")
    p.add_argument("--speed-kmh", type=float, default=200.0, help="speed, km/h (default 200)")
    p.add_argument("--track", default="german_high", help="spectrum (default german_high)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--case", default="manchester_car", help="built-in car or case file (default manchester_car)")
    args = p.parse_args(argv)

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
        t0 = time.perf_counter()
        r = simulate(model, V, t_end=length_t, output_period=2e-3, rtol=rtol, atol=rtol * 1e-3, engine="compiled",
                     track=track.track)
        return r, time.perf_counter() - t0

    print(f"railhunt ride benchmark: {case.name}, {track.irregularity.source}, {args.length:g} m at "
          f"{V:.3f} m/s ({t_end:.2f} s simulated); Python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()}; load {os.getloadavg()[0]:.2f}", flush=True)
    print("(a) native, compiled engine, single-threaded")
    native(1e-6, 0.2)  # warm-up: numba's cache and the contact tables
    rows = {}
    from native_model.vehicle.simulation import VehicleSimulationError

    for rtol in (1e-6, 1e-8):
        walls = []
        for _ in range(args.repeats if rtol == 1e-6 else 1):
            try:
                r, wall = native(rtol)
            except VehicleSimulationError as exc:  # the car leaves its table: no benchmark at this speed
                print(f"  rtol {rtol:g}: FAILED ({exc.kind}): {exc}")
                return 1
            walls.append(wall)
        a = assess_run(r, V, case.vehicle, settings)
        rows[rtol] = (r, a, walls)
        med = statistics.median(walls)
        worst = max(c.ratio for c in (*a.normal, *a.simplified))
        print(f"  rtol {rtol:g}: wall {med:.2f} s (median of {len(walls)}: {', '.join(f'{w:.2f}' for w in walls)}), "
              f"integration {r.stats.get('wall_time_s', float('nan')):.2f} s + derived outputs "
              f"{r.stats.get('derived_wall_time_s', float('nan')):.2f} s; {t_end / med:.1f} x real time "
              f"(target >= 10: {'PASS' if t_end / med >= 10 else 'MISS'}); N_MV {a.N_MV:.4f}, "
              f"EN 14363 worst ratio {worst:.4f}", flush=True)
    a6, a8 = rows[1e-6][1], rows[1e-8][1]
    print(f"  accuracy rtol 1e-6 vs 1e-8: N_MV {a6.N_MV / a8.N_MV - 1:+.2e}, worst EN 14363 ratio "
          f"{max(c.ratio for c in (*a6.normal, *a6.simplified)) / max(c.ratio for c in (*a8.normal, *a8.simplified)) - 1:+.2e}")
    native_per_s = statistics.median(rows[1e-6][2]) / t_end
    if args.skip_exudyn:
        return 0
    import exudyn_models.vehicle as ev
    from exudyn_models.nonlinear_simulator import exudyn_vehicle_simulator

    ref = rows[1e-8][0]
    T = args.exudyn_length / V
    sim = exudyn_vehicle_simulator(case, case.contact_forces)
    print(f"(b) Exudyn, first {args.exudyn_length:g} m ({T:.2f} s simulated), contact {sim.contact}")
    for step in (sim.step, 2 * sim.step):
        t0 = time.perf_counter()
        r = ev.simulate(case, V, 0.0, T, sim.contact, step=step, output_period=2e-3, forces=case.contact_forces,
                        track=track.track)
        wall = time.perf_counter() - t0
        keep = ref.t <= T + 1e-9
        errs = {n: nrms(ref.t[keep], ref.series(n)[keep], r.t, r.series(n)) for n in ("floor.mid.ay", "w1.sum_Y")}
        print(f"  step {step * 1e3:g} ms: wall {wall:.1f} s, {wall / T:.1f} s per simulated s, "
              f"{wall / T / native_per_s:.0f} x the native rtol-1e-6 run's; NRMS against native rtol 1e-8: "
              + ", ".join(f"{n} {e:.2e}" for n, e in errs.items()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
