"""Timing of the linear critical speed of bogies and cars, native DeNOC forest against Exudyn.

    .venv/bin/python benchmarks/bench_vehicle.py [--repeats N] [--cases NAME ...]

For each vehicle case (default: the built-in bogie and car cases the models build), in one run
and with the contact tables already cached (the first call builds them):

(a) the whole linear critical speed from the case: model, speed family and search
    (``validation.vehicle_analysis.vehicle_critical_speed`` without the classification), median
    of N repeats, native and Exudyn, and their ratio;
(b) the parts: one linearization at the mid-range speed, the family (native: three
    linearizations and the check), and the search alone on a built family with its number of
    eigenvalue evaluations;
(c) the eigenvalue floor: one ``numpy.linalg.eigvals`` of the state matrix times the search's
    evaluations, and (a) divided by (floor + one linearization).

Targets of the vehicle issue, printed with PASS/MISS: a native car's whole critical speed in
<= 20 ms and <= 3 x (floor + one linearization); native faster than Exudyn on every row.
"""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np

from bench_native_vs_exudyn import median_wall  # the benchmarks' one timing helper (run from benchmarks/)

TARGET_CAR_S = 20e-3
TARGET_FLOOR_RATIO = 3.0


def median_time(fn, repeats: int) -> float:
    """Median wall time (s) of ``fn()`` over ``repeats`` calls, after one warm-up call."""
    fn()
    return median_wall(fn, repeats)


def pf(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def _family(case, model):
    from validation.vehicle_analysis import vehicle_family

    return vehicle_family(case, model)


def _search(case, family):
    from railcore.critical_speed import find_critical_speeds
    from validation.vehicle_analysis import COORDINATE_PAIR

    s = case.speed
    return find_critical_speeds(family, s.V_min, s.V_max, n_scan=s.n_scan, coordinate_pair=COORDINATE_PAIR)


def _linearize(case, model, V):
    if model == "native":
        from native_model.vehicle.linearization import linearize
        from native_model.vehicle.model import vehicle_model

        return linearize(vehicle_model(case), V)
    from exudyn_models.vehicle import linearize

    return linearize(case, V)


def bench_case(name: str, repeats: int) -> list[dict]:
    from railcore.case_file import load_case

    case = load_case(name)
    V = 0.5 * (case.speed.V_min + case.speed.V_max)
    rows = []
    for model in ("native", "exudyn"):
        whole = median_time(lambda: _search(case, _family(case, model)), repeats)
        lin = median_time(lambda: _linearize(case, model, V), repeats)
        fam = median_time(lambda: _family(case, model), max(3, repeats // 2))
        family = _family(case, model)
        if model == "exudyn":  # the Exudyn family linearizes lazily, per speed: time it cold
            search = median_time(lambda: _search(case, _family(case, model)), max(3, repeats // 2))
        else:
            search = median_time(lambda: _search(case, family), repeats)
        result = _search(case, family)
        A = family.state_matrix(V)
        eig = median_time(lambda: np.linalg.eigvals(A), 20 * repeats)
        floor = eig * result.n_evaluations
        crit = result.critical_speed
        rows.append({"case": name, "model": model, "n": A.shape[0], "whole": whole, "linearize": lin, "family": fam,
                     "search": search, "evals": result.n_evaluations, "eig": eig, "floor": floor,
                     "ratio": whole / (floor + lin), "V_cr": None if crit is None else crit.speed})
    return rows


def main() -> None:
    from railcore.case_file import builtin_case_names, load_case
    from railcore.errors import ModelError
    from railcore.vehicle import VehicleCase

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="repeats per median (default 5)")
    parser.add_argument("--cases", nargs="+", help="vehicle case names or files (default: the built-in ones)")
    args = parser.parse_args()
    names = args.cases or [n for n in builtin_case_names(include_profile_cases=True, include_vehicle_cases=True)
                           if isinstance(load_case(n), VehicleCase)]
    print(f"railhunt vehicle benchmark: medians of {args.repeats} repeats, numpy {np.__version__}, Python "
          f"{platform.python_version()}, {os.cpu_count()} cores, OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '-')}")
    print(f"targets: native car whole critical speed <= {TARGET_CAR_S * 1e3:g} ms and <= {TARGET_FLOOR_RATIO:g} x "
          "(eigenvalue floor + one linearization); native faster than Exudyn")
    head = (f"{'case':18s} {'model':7s} {'states':>6s} {'whole':>9s} {'lin.':>9s} {'family':>9s} {'search':>9s} "
            f"{'evals':>5s} {'floor':>9s} {'ratio':>6s} {'V_cr m/s':>10s}  checks")
    print(head)
    print("-" * len(head))
    for name in names:
        try:
            rows = bench_case(name, args.repeats)
        except ModelError as exc:
            print(f"{name:18s} not built: {exc}")
            continue
        native, exudyn = rows
        for r in rows:
            marks = []
            if r["model"] == "native":
                marks.append(f"native/Exudyn {r['whole'] / exudyn['whole']:.2f} {pf(r['whole'] < exudyn['whole'])}")
                if load_case(name).model == "car":
                    marks.append(f"<= 20 ms {pf(r['whole'] <= TARGET_CAR_S)}")
                    marks.append(f"<= 3 x floor+lin {pf(r['ratio'] <= TARGET_FLOOR_RATIO)}")
            vcr = "-" if r["V_cr"] is None else f"{r['V_cr']:.4f}"
            print(f"{r['case']:18s} {r['model']:7s} {r['n']:6d} {r['whole'] * 1e3:7.1f}ms {r['linearize'] * 1e3:7.1f}ms "
                  f"{r['family'] * 1e3:7.1f}ms {r['search'] * 1e3:7.1f}ms {r['evals']:5d} {r['floor'] * 1e3:7.2f}ms "
                  f"{r['ratio']:6.1f} {vcr:>10s}  {'; '.join(marks)}")


if __name__ == "__main__":
    main()
