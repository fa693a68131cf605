"""Throughput of ``railhunt study``: an N-sample Monte Carlo of the built-in car's linear critical
speed on Dask (1 and 2 workers) against a plain loop over the same samples.

    .venv/bin/python benchmarks/bench_study.py [--samples N] [--workers 1 2] [--study uneven_wear_car]

The study is the built-in one's 32 parameters and ranges with its design replaced by a Latin
hypercube of N samples (default 60). Printed:

(a) the plain loop: the N samples one after the other in this process
    (:func:`validation.study.engine.run_plain`: ``with_parameters`` and the classified critical
    speed per sample; the base case built once, not timed), wall time and samples per second;
(b) per worker count: the whole study from the folder's creation to the last batch written
    (``run_study`` into a new folder: the LocalCluster's start, the workers' imports, the
    batches, the Parquet files), wall time, samples per second, the speed-up against 1 worker,
    and the overhead per sample against the plain loop, with and without the cluster's start
    (timed alone: a LocalCluster of that size started and closed);
(c) the per-sample cost against its eigenvalue floor: one ``numpy.linalg.eigvals`` of the base
    car's state matrix times the search's eigenvalue evaluations.

Targets of the study issue, printed with PASS/MISS: 10 000 samples in under 2 minutes on 2 cores
(extrapolated from the 2-worker rate), 1 -> 2 workers speed-up >= 1.7, overhead <= 10 % of
the plain loop per sample.
"""

from __future__ import annotations

import argparse
import io
import os
import platform
import re
import tempfile
import time
from importlib import resources
from pathlib import Path

import numpy as np


def pf(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def lhs_study(name: str, n: int, folder: Path):
    """The built-in study ``name`` with its design replaced by an n-sample Latin hypercube."""
    from validation.study.spec import read_study

    text = (resources.files("railcore.studies") / f"{name}.toml").read_text()
    text = re.sub(r'(?m)^design = ".*"$', 'design = "lhs"', text)
    text = re.sub(r"(?m)^(samples|levels) = .*$", f"samples = {n}", text)
    path = folder / f"{name}_lhs{n}.toml"
    path.write_text(text)
    return read_study(path)


def cluster_start(n: int) -> float:
    """Wall time (s) to start and close a LocalCluster of n workers with a client."""
    from validation.study.engine import _connect

    t0 = time.perf_counter()
    client, cluster = _connect(None, n)
    client.close()
    cluster.close()
    return time.perf_counter() - t0


def eigenvalue_floor(study) -> tuple[float, int]:
    """(s per eigvals of the base car's state matrix, the search's evaluations)."""
    from validation.study.spec import base_case
    from validation.vehicle_analysis import vehicle_critical_speed

    case = base_case(study)
    a = vehicle_critical_speed(case)
    m = a.family.state_matrix(0.5 * (case.speed.V_min + case.speed.V_max))
    ts = []
    for _ in range(30):
        t0 = time.perf_counter()
        np.linalg.eigvals(m)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), int(a.result.n_evaluations)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=60)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--study", default="uneven_wear_car")
    args = ap.parse_args()
    from validation.study.engine import run_plain, run_study
    from validation.study.evaluate import BaseRecipe, base_case_of

    tmp = Path(tempfile.mkdtemp(prefix="bench_study-"))
    study = lhs_study(args.study, args.samples, tmp)
    n = args.samples
    print(f"railhunt study benchmark: {args.study} as a {n}-sample Latin hypercube of {len(study.parameters)} "
          f"parameters on {study.case}; Python {platform.python_version()}, {platform.machine()}, "
          f"{os.cpu_count()} cores; load average at start {os.getloadavg()[0]:.2f}")
    # the base case (its contact tables) built before any timing, as the workers' caches would
    base_case_of(BaseRecipe(study.case, tuple(sorted(study.speed.items())), study.digest))
    floor, evals = eigenvalue_floor(study)
    t0 = time.perf_counter()
    plain = run_plain(study)
    t_plain = time.perf_counter() - t0
    per = t_plain / n
    failed = int((plain["status"] == "failed").sum())
    print(f"\n(a) plain loop: {t_plain:.2f} s, {n / t_plain:.3g} samples/s, {per * 1e3:.1f} ms per sample "
          f"(median of the samples {np.median(plain['elapsed_s']) * 1e3:.1f} ms), {failed} failed")
    print(f"(c) eigenvalue floor: {evals} evaluations x {floor * 1e6:.0f} us = {evals * floor * 1e3:.2f} ms; "
          f"a sample costs {per / (evals * floor):.1f} x the floor")
    rows, walls = [], {}
    for w in args.workers:
        start = cluster_start(w)
        t0 = time.perf_counter()
        r = run_study(study, tmp / f"w{w}.study", workers=w, new=True, stream=io.StringIO())
        wall = time.perf_counter() - t0
        walls[w] = wall
        assert r.complete, "incomplete study"
        same = np.array_equal(r.frame["V_cr_m_s"].to_numpy(), plain["V_cr_m_s"].to_numpy(), equal_nan=True)
        rows.append((w, wall, start, n / wall, (wall * w - t_plain) / n, (max(wall - start, 0) * w - t_plain) / n,
                     same))
    print(f"\n(b) {'workers':>7s} {'wall (s)':>9s} {'start (s)':>9s} {'samples/s':>10s} {'speed-up':>9s} "
          f"{'overhead/sample':>16s} {'excl. start':>12s}  results == plain loop")
    for w, wall, start, rate, ov, ov_run, same in rows:
        up = walls[args.workers[0]] / wall if args.workers[0] == 1 else float("nan")
        print(f"    {w:7d} {wall:9.2f} {start:9.2f} {rate:10.3g} {up:9.2f} {ov * 1e3:9.1f} ms {100 * ov / per:4.0f} % "
              f"{ov_run * 1e3:6.1f} ms {100 * ov_run / per:3.0f} %  {same}")
    if 1 in walls and 2 in walls:
        rate2 = n / walls[2]
        print(f"\ntargets: 10 000 samples in < 120 s on 2 workers: {10_000 / rate2:.0f} s extrapolated  "
              f"{pf(10_000 / rate2 < 120)}; speed-up 1 -> 2 workers {walls[1] / walls[2]:.2f} >= 1.7  "
              f"{pf(walls[1] / walls[2] >= 1.7)}; overhead per sample (1 worker, with start) "
              f"{100 * rows[0][4] / per:.0f} % <= 10 %  {pf(rows[0][4] / per <= 0.10)}")
    print(f"load average at end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
