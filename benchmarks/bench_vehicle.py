"""Timing of the linear critical speed of bogies and cars: the native fast path (compiled
linearization, adaptive search) beside the native complex-step path and Exudyn.

    .venv/bin/python benchmarks/bench_vehicle.py [--repeats N] [--cases NAME ...] [--no-exudyn]
    .venv/bin/python benchmarks/bench_vehicle.py --quick    # the car and the bogie, 5 repeats, Exudyn once

One core: the BLAS threads are set to 1 before numpy is imported (unless OMP_NUM_THREADS or
OPENBLAS_NUM_THREADS is set): on a shared 2-core machine OpenBLAS's threads on a 58 x 58
eigenproblem cost 10 times more than they save. For each vehicle case (default: the built-in bogie
and car cases the models build), contact tables cached (the first call builds them), three rows:

``fast``    native: vehicle model, ``compiled_speed_family`` (central differences of the compiled
            forward dynamics) and ``find_critical_speeds(scan="adaptive")``;
``cstep``   native: vehicle model, the complex-step ``speed_family`` and the grid search (the
            path before the fast one; its ratio to ``fast`` is printed);
``exudyn``  the Exudyn vehicle family and the grid search.

Columns: (whole) the critical speed from the case, median of N repeats after a warm-up; (lin.)
one linearization at the mid-range speed; (family) the speed family; (search) the search alone on
a built family with its eigenvalue evaluations; (floor) that many dense ``eigvals`` of the state
matrix; (ratio) whole / (floor + lin.); for the fast rows also the whole's CPU time (the
process's, which other jobs on the machine inflate less than the wall). For the car's fast row a
profile follows: where its whole time goes, with the cost of one kernel call and of one
eigenproblem so that a reader can scale to another machine.

Targets of the vehicle issue, printed with PASS/MISS: a native car's whole critical speed in
<= 20 ms and <= 3 x (floor + one linearization); native faster than Exudyn on every row.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from bench_native_vs_exudyn import median_wall  # noqa: E402  (the benchmarks' one timing helper)

TARGET_CAR_S = 20e-3
TARGET_FLOOR_RATIO = 3.0
PATHS = ("fast", "cstep", "exudyn")


def median_time(fn, repeats: int) -> float:
    """Median wall time (s) of ``fn()`` over ``repeats`` calls, after one warm-up call."""
    fn()
    return median_wall(fn, repeats)


def median_cpu(fn, repeats: int) -> float:
    """Median CPU time of this process (s) of ``fn()`` over ``repeats`` calls, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return float(np.median(times))


def pf(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def _family(case, path):
    from native_model.vehicle.compiled_linearization import compiled_speed_family
    from native_model.vehicle.linearization import speed_family
    from native_model.vehicle.model import vehicle_model
    from validation.vehicle_analysis import vehicle_family

    if path == "fast":
        return compiled_speed_family(vehicle_model(case), reference="steady")
    if path == "cstep":
        return speed_family(vehicle_model(case))
    return vehicle_family(case, "exudyn")


def _search(case, family, path):
    from railcore.critical_speed import find_critical_speeds
    from validation.vehicle_analysis import COORDINATE_PAIR

    s = case.speed
    return find_critical_speeds(family, s.V_min, s.V_max, n_scan=s.n_scan, coordinate_pair=COORDINATE_PAIR,
                                scan="adaptive" if path == "fast" else "grid")


def _linearize(case, path, V):
    from native_model.vehicle.model import vehicle_model

    if path == "fast":
        from native_model.vehicle.compiled_linearization import compiled_linearize

        return compiled_linearize(vehicle_model(case), V, reference="steady")
    if path == "cstep":
        from native_model.vehicle.linearization import linearize

        return linearize(vehicle_model(case), V)
    from exudyn_models.vehicle import linearize

    return linearize(case, V)


def bench_case(name: str, repeats: int, paths, slow_repeats: int | None = None) -> list[dict]:
    from railcore.case_file import load_case

    case = load_case(name)
    V = 0.5 * (case.speed.V_min + case.speed.V_max)
    rows = []
    for path in paths:
        slow = path == "exudyn"
        r_slow = (slow_repeats or max(3, repeats // 2)) if slow else repeats
        whole = median_time(lambda: _search(case, _family(case, path), path), r_slow)
        cpu = median_cpu(lambda: _search(case, _family(case, path), path), r_slow) if path == "fast" else None
        lin = median_time(lambda: _linearize(case, path, V), r_slow)
        fam = median_time(lambda: _family(case, path), r_slow)
        family = _family(case, path)
        if slow:  # the Exudyn family linearizes lazily, per speed: time it cold
            search = median_time(lambda: _search(case, _family(case, path), path), r_slow)
        else:
            search = median_time(lambda: _search(case, family, path), repeats)
        result = _search(case, family, path)
        A = family.state_matrix(V)
        eig = median_time(lambda: np.linalg.eigvals(A), 20 * repeats)
        floor = eig * result.n_evaluations
        crit = result.critical_speed
        rows.append({"case": name, "model": path, "n": A.shape[0], "whole": whole, "cpu": cpu, "linearize": lin,
                     "family": fam,
                     "search": search, "evals": result.n_evaluations, "eig": eig, "floor": floor,
                     "ratio": whole / (floor + lin), "V_cr": None if crit is None else crit.speed})
    return rows


def profile_fast(name: str, repeats: int) -> list[tuple[str, float, str]]:
    """Where the fast path's whole time goes: (part, median s, note)."""
    from native_model.vehicle import compiled_linearization as cl
    from native_model.vehicle.compiled_dynamics import compile_vehicle
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.part_jacobians import mass_matrix
    from railcore import critical_speed as cs
    from railcore.case_file import load_case
    from railcore.modal_energy import classify_critical_modes

    case = load_case(name)
    model = vehicle_model(case)
    family, info = cl.compiled_speed_family(model, reference="steady", info=True)
    result = _search(case, family, "fast")
    n = model.n_dof
    kernel = cl._Kernel(model, np.zeros(n))
    x = np.zeros(2 * n + len(model.dampers))
    s = case.speed
    V = 0.5 * (s.V_min + s.V_max)
    per_call = median_time(lambda: [kernel(x, V) for _ in range(100)], repeats) / 100
    A = family.state_matrix(V)
    groups = cs._decoupled(family, s.V_min, s.V_max)
    t_eig = median_time(lambda: np.linalg.eig(A), 10 * repeats)
    t_point = median_time(lambda: cs._eigen_point(family, V, n, groups), 10 * repeats)
    t_eigvals = median_time(lambda: cs._eigenvalues(A, groups), 10 * repeats)
    sizes = "whole" if groups is None else " + ".join(str(g.size) for g in groups)
    secant = result.n_evaluations - result.scan_speeds.size - len(result.crossings)
    parts = [
        ("vehicle_model(case)", median_time(lambda: vehicle_model(case), repeats),
         "chains, linkages, contact tables (native_model.vehicle.model)"),
        ("compiled_speed_family", median_time(lambda: cl.compiled_speed_family(model, reference="steady"), repeats),
         f"{info.evaluations} kernel calls, {info.directions} directions"),
        ("  kernel calls", info.evaluations * per_call, f"{info.evaluations} x {per_call * 1e6:.1f} us"),
        ("  mass_matrix", median_time(lambda: mass_matrix(model), repeats), "reference path's M, equal bodies shared"),
        ("  compile_vehicle (pack)", median_time(lambda: compile_vehicle(model), repeats), ""),
        ("search (adaptive)", median_time(lambda: _search(case, family, "fast"), repeats),
         f"{result.n_evaluations} evaluations, {result.scan_speeds.size} scan speeds, groups {sizes} "
         f"(one dense eig of {A.shape[0]}: {t_eig * 1e3:.2f} ms)"),
        ("  eigen + derivatives", result.scan_speeds.size * t_point,
         f"{result.scan_speeds.size} x {t_point * 1e3:.2f} ms (eq. S1 per group)"),
        ("  eigvals (secant)", secant * t_eigvals, f"{secant} x {t_eigvals * 1e3:.2f} ms"),
        ("classification", median_time(lambda: classify_critical_modes(result, family, all_crossings=True), repeats),
         "modal kinetic energy per crossing"),
    ]
    return parts


def main() -> None:
    from railcore.case_file import builtin_case_names, load_case
    from railcore.errors import ModelError
    from railcore.vehicle import VehicleCase

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="repeats per median (default 9)")
    parser.add_argument("--cases", nargs="+", help="vehicle case names or files (default: the built-in ones)")
    parser.add_argument("--no-exudyn", action="store_true", help="leave out the Exudyn rows")
    parser.add_argument("--quick", action="store_true",
                        help="manchester_car and manchester_bogie, 5 repeats, the Exudyn rows once (~2 min)")
    args = parser.parse_args()
    slow_repeats = None
    if args.quick:
        args.repeats, slow_repeats = 5, 1
        args.cases = args.cases or ["manchester_car", "manchester_bogie"]
    names = args.cases or [n for n in builtin_case_names(include_profile_cases=True, include_vehicle_cases=True)
                           if isinstance(load_case(n), VehicleCase)]
    paths = PATHS[:2] if args.no_exudyn else PATHS
    print(f"railhunt vehicle benchmark: medians of {args.repeats} repeats, numpy {np.__version__}, Python "
          f"{platform.python_version()}, {os.cpu_count()} cores, OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}, "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the start")
    print(f"targets: native car whole critical speed <= {TARGET_CAR_S * 1e3:g} ms and <= {TARGET_FLOOR_RATIO:g} x "
          "(eigenvalue floor + one linearization); native faster than Exudyn")
    head = (f"{'case':18s} {'path':7s} {'states':>6s} {'whole':>9s} {'lin.':>9s} {'family':>9s} {'search':>9s} "
            f"{'evals':>5s} {'floor':>9s} {'ratio':>6s} {'V_cr m/s':>12s}  checks")
    print(head)
    print("-" * len(head))
    cars = []
    failed = False
    for name in names:
        try:
            rows = bench_case(name, args.repeats, paths, slow_repeats)
        except ModelError as exc:
            print(f"{name:18s} not built: {exc}")
            failed = True
            continue
        by = {r["model"]: r for r in rows}
        is_car = load_case(name).model == "car"
        if is_car:
            cars.append(name)
        for r in rows:
            marks = []
            if r["model"] == "fast":
                marks.append(f"CPU {r['cpu'] * 1e3:.1f}ms")
                marks.append(f"cstep/fast {by['cstep']['whole'] / r['whole']:.1f}x")
                if "exudyn" in by:
                    marks.append(f"fast/Exudyn {r['whole'] / by['exudyn']['whole']:.3f} "
                                 f"{pf(r['whole'] < by['exudyn']['whole'])}")
                if is_car:
                    marks.append(f"<= 20 ms {pf(r['whole'] <= TARGET_CAR_S)} (CPU {pf(r['cpu'] <= TARGET_CAR_S)})")
                    marks.append(f"<= 3 x floor+lin {pf(r['ratio'] <= TARGET_FLOOR_RATIO)}")
                if by["cstep"]["V_cr"] is not None and r["V_cr"] is not None:
                    marks.append(f"V_cr - cstep {r['V_cr'] - by['cstep']['V_cr']:+.1e} m/s")
            elif r["model"] == "cstep" and "exudyn" in by:
                marks.append(f"cstep/Exudyn {r['whole'] / by['exudyn']['whole']:.2f} "
                             f"{pf(r['whole'] < by['exudyn']['whole'])}")
            vcr = "-" if r["V_cr"] is None else f"{r['V_cr']:.6f}"
            print(f"{r['case']:18s} {r['model']:7s} {r['n']:6d} {r['whole'] * 1e3:7.1f}ms "
                  f"{r['linearize'] * 1e3:7.1f}ms "
                  f"{r['family'] * 1e3:7.1f}ms {r['search'] * 1e3:7.1f}ms {r['evals']:5d} {r['floor'] * 1e3:7.2f}ms "
                  f"{r['ratio']:6.1f} {vcr:>12s}  {'; '.join(marks)}")
    for name in cars:
        print(f"\nwhere the fast path's time goes, {name} (medians of {args.repeats}):")
        for part, t, note in profile_fast(name, args.repeats):
            print(f"  {part:28s} {t * 1e3:8.2f} ms  {note}")
    print(f"\nload average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end ({time.strftime('%H:%M:%S')})")
    raise SystemExit(1 if failed else 0)


if __name__ == "__main__":
    main()
