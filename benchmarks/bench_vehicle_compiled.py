"""Compiled vehicle time simulation: cost per simulated second at limit-cycle accuracy, and a
nonlinear critical speed by bisection.

    .venv/bin/python benchmarks/bench_vehicle_compiled.py                 # both cases + bisection, ~2 min
    .venv/bin/python benchmarks/bench_vehicle_compiled.py --no-bisection --no-reference

(a) For ``manchester_bogie`` and ``manchester_car`` with the case's ``[contact_forces]``
(Shen-Hedrick-Elkins, mu 0.3) at V from w1 at 5 mm for ``--t-end`` s: the limit-cycle amplitude
max |w1.y| over the last ``--window`` s of a tight run (rtol 1e-10, atol 1e-13) and of a ladder of
looser tolerances (atol = 1e-3 rtol); for each, the amplitude error and the wall time per
simulated second of ``simulate(..., engine="compiled", derived=False)`` (best of ``--repeats``),
and the loosest setting within 0.5 %. (b) The reference path's cost on a short run (RK45 rtol 1e-6,
the cheapest setting measured in docs/vehicle_model.md), for the ratio. (c) The nonlinear critical
speed of ``--bisection-case`` (default ``manchester_bogie``) by
``railcore.nonlinear_speed.nonlinear_critical_speed_bisection`` on ``vehicle_simulator(model)``
(compiled by default) at the loosest passing tolerance or ``--bisection-rtol``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: before numpy and numba are imported

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from native_model.vehicle.linearization import speed_family  # noqa: E402
from native_model.vehicle.model import vehicle_model  # noqa: E402
from native_model.vehicle.simulation import simulate, vehicle_simulator  # noqa: E402
from railcore.case_file import load_case  # noqa: E402
from railcore.critical_speed import find_critical_speeds  # noqa: E402
from railcore.nonlinear_speed import nonlinear_critical_speed_bisection  # noqa: E402

LADDER = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
TIGHT = 1e-10
TARGET = 5e-3


def amplitude(r, window):
    y = r.lateral("w1")
    return float(np.max(np.abs(y[r.t >= r.t[-1] - window])))


def timed(model, V, y0, t_end, rtol, repeats, engine="compiled", method="RK45"):
    """The run, and its best wall and CPU time (of ``repeats``) per simulated second."""
    best, best_cpu, r = np.inf, np.inf, None
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        r = simulate(model, V, y0=y0, t_end=t_end, rtol=rtol, atol=1e-3 * rtol, derived=False, engine=engine,
                     method=method)
        best = min(best, time.perf_counter() - w)
        best_cpu = min(best_cpu, time.process_time() - c)
    return r, best / t_end, best_cpu / t_end


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=70.0, help="m/s (default 70: a limit cycle of ~2 mm)")
    ap.add_argument("--t-end", type=float, default=6.0)
    ap.add_argument("--window", type=float, default=1.0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--no-reference", action="store_true", help="skip the reference path's short run")
    ap.add_argument("--no-bisection", action="store_true")
    ap.add_argument("--bisection-only", action="store_true", help="skip (a), (b); bisection at --bisection-rtol")
    ap.add_argument("--bisection-rtol", type=float, default=None, help="default: the loosest passing (a)")
    ap.add_argument("--bisection-t-end", type=float, default=20.0,
                    help="s per run (default 20: the limit cycles settle over seconds)")
    ap.add_argument("--bisection-window", type=float, default=4.0)
    ap.add_argument("--bisection-case", default="manchester_bogie", help="manchester_bogie or manchester_car")
    args = ap.parse_args(argv)
    print(f"railhunt compiled vehicle benchmark; numpy {np.__version__}, Python {platform.python_version()}, "
          f"{platform.machine()}; one core; load average {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    chosen = {}
    for name in () if args.bisection_only else ("manchester_bogie", "manchester_car"):
        case = load_case(name)
        model = vehicle_model(case, forces=case.contact_forces)
        simulate(model, args.speed, y0=5e-3, t_end=0.01, engine="compiled", derived=False)  # compile / load cache
        ref, ref_cost, _ = timed(model, args.speed, 5e-3, args.t_end, TIGHT, 1)
        A = amplitude(ref, args.window)
        print(f"\n(a) {name}, V = {args.speed:g} m/s, w1 from 5 mm, {args.t_end:g} s; limit-cycle amplitude over the "
              f"last {args.window:g} s at rtol {TIGHT:g}: {A * 1e3:.5f} mm ({ref.stats['nfev']} evaluations, "
              f"{ref_cost:.3f} s per simulated s)")
        print("    rtol     evals/sim s  crossings  wall s/sim s  x real time  CPU s/sim s  amplitude error")
        passing = None
        for rtol in LADDER:
            r, cost, cpu = timed(model, args.speed, 5e-3, args.t_end, rtol, args.repeats)
            err = abs(amplitude(r, args.window) - A) / A
            ok = err <= TARGET
            if ok and passing is None:
                passing = (rtol, cost)
            print(f"    {rtol:<8g} {r.stats['nfev'] / args.t_end:>11.0f}  {r.stats['breakpoint_crossings']:>9d}  "
                  f"{cost:>12.4f}  {1.0 / cost:>11.1f}  {cpu:>11.4f}  {err:.2e} {'PASS' if ok else 'miss'}")
        chosen[name] = passing
        print(f"    loosest within {TARGET:.1%}: rtol {passing[0]:g}, {passing[1]:.4f} s per simulated s "
              f"({1.0 / passing[1]:.1f}x faster than real time)" if passing else "    none within the target")
        if not args.no_reference:
            T = 0.05
            r, cost, _ = timed(model, args.speed, 5e-3, T, 1e-6, 1, engine="reference")
            print(f"(b) reference path, RK45 rtol 1e-6, {T:g} s: {r.stats['nfev'] / T:.0f} evaluations and {cost:.0f} s "
                  f"per simulated s" + (f"; compiled at rtol {passing[0]:g} is {cost / passing[1]:.0f}x faster"
                                        if passing else ""))
    bname = args.bisection_case
    rtol = args.bisection_rtol or (chosen.get(bname) or (None,))[0]
    if not args.no_bisection and rtol:
        case = load_case(bname)
        model = vehicle_model(case, forces=case.contact_forces)
        w = time.perf_counter()
        V_lin = find_critical_speeds(speed_family(case), case.speed.V_min, case.speed.V_max).crossings[0].speed
        w_lin = time.perf_counter() - w
        sim = vehicle_simulator(model, rtol=rtol, atol=1e-3 * rtol)
        w = time.perf_counter()
        T, win = args.bisection_t_end, args.bisection_window
        res = nonlinear_critical_speed_bisection(sim, 0.3 * V_lin, 0.9 * V_lin, 5e-3, T, window=win, tol_rel=0.02,
                                                 progress=lambda line: print("    " + line, flush=True))
        wall = time.perf_counter() - w
        V_nl = "none" if res.speed is None else f"{res.speed:.2f} m/s"
        print(f"(c) {bname} nonlinear critical speed (bisection, w1 from 5 mm, {T:g} s runs, {win:g} s windows, "
              f"bracket [0.3, 0.9] V_lin = [{0.3 * V_lin:.2f}, {0.9 * V_lin:.2f}] m/s, tol 2 %, {sim.engine} rtol "
              f"{rtol:g}): {res.status}, V_nl = {V_nl}, bracket [{res.bracket[0]:.2f}, {res.bracket[1]:.2f}] "
              f"m/s, {res.n_simulations} runs\n    wall {wall:.1f} s (linear V_lin = {V_lin:.2f} m/s, {w_lin:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
