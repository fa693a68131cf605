"""Timing of a trainset's linear critical speed against the number of cars N: the sparse path
(block assembly T11-T13, the component mode synthesis search T14-T17) beside its Arnoldi twin
(T7-T10), the dense path, and Exudyn.

    .venv/bin/python benchmarks/bench_trainset.py [--sparse 2,5,10,20,40,100] [--arnoldi 2,5,10]
                                                  [--dense 5,10,20,40] [--exudyn 2,3]
                                                  [--repeats 3] [--case manchester_trainset_3]

One core (BLAS threads 1, as bench_vehicle.py); the sparse rows are the median of ``--repeats``
runs (wall and CPU time, ``time.process_time``: the CPU time is the figure on a loaded machine),
the others one run each (the dense N = 40 row takes many minutes; the load is printed). Rows:

``sparse N``  case read with N cars, :func:`native_model.vehicle.trainset_linearization.
              trainset_critical_speed` (each distinct car's compiled family once, the couplers'
              blocks, the synthesis search on 8 scan speeds, Brent's refinement and the Arnoldi
              check at the crossing);
``arnoldi N`` the same with ``method="arnoldi"`` (the seeded shift-invert search, the twin);
``dense N``   case read, the compiled family of the whole trainset (one forest) and the dense
              grid search on the same 8 speeds with the same tolerance
              (:func:`railcore.critical_speed.find_critical_speeds`, ``eigvals`` of the dense
              state matrix);
``exudyn N``  the Exudyn trainset family and the dense grid search (its own linearization per
              speed; elastic contact at the validation's k_n).

Printed: wall and CPU time, the parts' wall times, the critical speed, its difference from the
dense one where both ran, and the dense times' fitted exponent t ~ N^p with the extrapolation to
the largest sparse N (the ratio dense / sparse there). Target of the trainset issue, printed with
PASS/MISS (wall and CPU): the 100-car critical speed in under 10 s on one core.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

N_SCAN = 8
TOL = 1e-6


def _case(name: str, n: int):
    from railcore.case_file import load_case
    from validation.trainset_convergence import trainset_of

    return trainset_of(load_case(name), n)


def sparse_row(name: str, n: int, method: str = "cms") -> dict:
    from native_model.vehicle.trainset_linearization import trainset_critical_speed

    c0, t0 = time.process_time(), time.perf_counter()
    case = _case(name, n)
    t1 = time.perf_counter()
    result, family, info = trainset_critical_speed(case, n_scan=N_SCAN, tol=TOL, method=method)
    t2 = time.perf_counter()
    crit = result.critical_speed
    return {"path": "sparse" if method == "cms" else method, "n": n, "seconds": t2 - t0,
            "cpu": time.process_time() - c0, "read": t1 - t0, "cars": info.seconds["cars"],
            "assembly": info.seconds["assembly"], "search": t2 - t1 - sum(info.seconds.values()),
            "runs": result.n_evaluations, "states": family.n_states, "V_cr": None if crit is None else crit.speed}


def median_row(rows: list) -> dict:
    """The run of median wall time, with the median CPU time."""
    rows = sorted(rows, key=lambda r: r["seconds"])
    out = dict(rows[len(rows) // 2])
    out["cpu"] = float(np.median([r["cpu"] for r in rows]))
    out["repeats"] = len(rows)
    return out


def _dense_search(family, case, name):
    from railcore.critical_speed import find_critical_speeds

    s = case.speed
    return find_critical_speeds(family, s.V_min, s.V_max, n_scan=N_SCAN, tol=TOL,
                                coordinate_pair=("c1.w1.y", "c1.w1.psi"))


def dense_row(name: str, n: int) -> dict:
    from native_model.vehicle.compiled_linearization import compiled_speed_family
    from native_model.vehicle.model import vehicle_model

    c0, t0 = time.process_time(), time.perf_counter()
    case = _case(name, n)
    t1 = time.perf_counter()
    family = compiled_speed_family(vehicle_model(case), reference="centred")
    t2 = time.perf_counter()
    result = _dense_search(family, case, name)
    t3 = time.perf_counter()
    crit = result.critical_speed
    return {"path": "dense", "n": n, "seconds": t3 - t0, "cpu": time.process_time() - c0, "read": t1 - t0,
            "cars": t2 - t1, "assembly": 0.0,
            "search": t3 - t2, "runs": result.n_evaluations, "states": family.n_states,
            "V_cr": None if crit is None else crit.speed}


def exudyn_row(name: str, n: int) -> dict:
    from validation.vehicle_analysis import vehicle_family

    c0, t0 = time.process_time(), time.perf_counter()
    case = _case(name, n)
    t1 = time.perf_counter()
    family = vehicle_family(case, "exudyn")
    t2 = time.perf_counter()
    result = _dense_search(family, case, name)
    t3 = time.perf_counter()
    crit = result.critical_speed
    return {"path": "exudyn", "n": n, "seconds": t3 - t0, "cpu": time.process_time() - c0, "read": t1 - t0,
            "cars": t2 - t1, "assembly": 0.0,
            "search": t3 - t2, "runs": result.n_evaluations, "states": int(getattr(family, "n_states", 0)),
            "V_cr": None if crit is None else crit.speed}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="manchester_trainset_3")
    ap.add_argument("--sparse", default="2,5,10,20,40,100")
    ap.add_argument("--dense", default="5,10,20,40")
    ap.add_argument("--arnoldi", default="2,5,10")
    ap.add_argument("--exudyn", default="2,3")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    ints = lambda s: [int(x) for x in s.split(",") if x]  # noqa: E731
    print(f"# bench_trainset: {args.case}, {platform.processor() or platform.machine()}, "
          f"load average {os.getloadavg()[0]:.2f} at start; one BLAS thread; n_scan {N_SCAN}, tol {TOL:g} m/s")
    _case(args.case, 2)  # the contact tables and the compiled kernels warm
    from native_model.vehicle.trainset_linearization import trainset_critical_speed

    for method in ("cms", "arnoldi"):
        trainset_critical_speed(_case(args.case, 2), n_scan=N_SCAN, tol=TOL, method=method)
    rows = []
    header = (f"{'path':7s} {'N':>4s} {'states':>6s} {'whole (s)':>10s} {'CPU (s)':>8s} {'read':>6s} {'lin.':>6s} "
              f"{'asm.':>6s} {'search':>8s} {'runs':>5s} {'V_cr (m/s)':>14s} {'vs dense':>10s}")
    print(header, flush=True)
    dense_v = {}
    plan = ([("dense", n) for n in ints(args.dense)] + [("sparse", n) for n in ints(args.sparse)]
            + [("arnoldi", n) for n in ints(args.arnoldi)] + [("exudyn", n) for n in ints(args.exudyn)])
    for path, n in plan:
        try:
            if path == "sparse":
                row = median_row([sparse_row(args.case, n) for _ in range(max(1, args.repeats))])
            elif path == "arnoldi":
                row = sparse_row(args.case, n, method="arnoldi")
            else:
                row = {"dense": dense_row, "exudyn": exudyn_row}[path](args.case, n)
        except KeyboardInterrupt:
            print(f"{path} N = {n}: interrupted; the rows above are complete")
            break
        rows.append(row)
        if path == "dense":
            dense_v[n] = row["V_cr"]
        diff = (f"{row['V_cr'] / dense_v[n] - 1.0:+.1e}" if n in dense_v and row["V_cr"] and path != "dense"
                else "")
        print(f"{path:7s} {n:4d} {row['states']:6d} {row['seconds']:10.2f} {row['cpu']:8.2f} {row['read']:6.2f} "
              f"{row['cars']:6.2f} {row['assembly']:6.2f} {row['search']:8.2f} {row['runs']:5d} {row['V_cr']:14.8f} "
              f"{diff:>10s}  (load {os.getloadavg()[0]:.1f})", flush=True)
    dense = [(r["n"], r["seconds"]) for r in rows if r["path"] == "dense"]
    sparse = {r["n"]: r["seconds"] for r in rows if r["path"] == "sparse"}
    if len(dense) >= 2 and sparse:
        n, t = np.log([d[0] for d in dense]), np.log([d[1] for d in dense])
        p, c = np.polyfit(n, t, 1)
        big = max(sparse)
        est = float(np.exp(c) * big ** p)
        print(f"dense time fitted t ~ N^{p:.2f} over N = {', '.join(str(d[0]) for d in dense)}: N = {big} "
              f"extrapolated {est:.0f} s, sparse {sparse[big]:.1f} s, ratio {est / sparse[big]:.0f}")
    native = {r["n"]: r for r in rows if r["path"] == "sparse"}
    arnoldi = {r["n"]: r for r in rows if r["path"] == "arnoldi"}
    for n in sorted(set(native) & set(arnoldi)):
        print(f"arnoldi / synthesis N = {n}: wall {arnoldi[n]['seconds'] / native[n]['seconds']:.1f}, "
              f"CPU {arnoldi[n]['cpu'] / native[n]['cpu']:.1f}; V_cr {arnoldi[n]['V_cr'] / native[n]['V_cr'] - 1:+.1e}")
    for r in rows:
        if r["path"] == "exudyn" and r["n"] in native:
            ref = native[r["n"]]
            print(f"exudyn N = {r['n']}: {r['seconds']:.1f} s wall, {r['cpu']:.1f} s CPU: "
                  f"{r['seconds'] / ref['seconds']:.0f} (wall), {r['cpu'] / ref['cpu']:.0f} (CPU) times the native "
                  "sparse path; V_cr "
                  f"{r['V_cr'] / ref['V_cr'] - 1:+.2e}")
    if 100 in native:
        w, c = native[100]["seconds"], native[100]["cpu"]
        print(f"target: 100-car critical speed < 10 s on one core: wall {w:.1f} s {'PASS' if w < 10 else 'MISS'}, "
              f"CPU {c:.1f} s {'PASS' if c < 10 else 'MISS'}")
    print(f"# load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
