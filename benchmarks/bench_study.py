"""Throughput of ``railhunt study``: an N-sample Monte Carlo of the built-in car's linear critical
speed on Dask (1 and 2 workers) against a plain loop over the same samples.

    .venv/bin/python benchmarks/bench_study.py [--samples N] [--workers 1 2] [--repeats R] [--study NAME]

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
the plain loop per sample. "busy" is the share of the workers' wall time spent in samples (the
rest: the cluster's start, the workers' imports and base case, scheduling, storage, idling), a
ratio that the machine's other load inflates less than the walls.
"""

from __future__ import annotations

import os

# One BLAS thread in this process, as Dask's nanny gives each worker process: the plain loop and
# the workers then compute alike (a multi-threaded eigvals of a 58 x 58 matrix only contends
# for the cores the workers need).
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import io  # noqa: E402
import platform  # noqa: E402
import re  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from importlib import resources  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402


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
    from validation.study.evaluate import sample_scan
    from validation.study.spec import base_case
    from validation.vehicle_analysis import vehicle_critical_speed

    case = base_case(study)
    a = vehicle_critical_speed(case, scan=sample_scan("native"))  # the search a sample makes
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
    ap.add_argument("--repeats", type=int, default=3, help="runs of each configuration, interleaved (medians)")
    ap.add_argument("--study", default="uneven_wear_car")
    args = ap.parse_args()
    from validation.study.engine import run_plain, run_study
    from validation.study.evaluate import BaseRecipe, base_case_of

    tmp = Path(tempfile.mkdtemp(prefix="bench_study-"))
    study = lhs_study(args.study, args.samples, tmp)
    n = args.samples
    print(f"railhunt study benchmark: {args.study} as a {n}-sample Latin hypercube of {len(study.parameters)} "
          f"parameters on {study.case}; medians of {args.repeats} interleaved runs; Python "
          f"{platform.python_version()}, {platform.machine()}, {os.cpu_count()} cores; load average at start "
          f"{os.getloadavg()[0]:.2f}")
    # the base case (its contact tables) built before any timing, as the workers' caches would
    base_case_of(BaseRecipe(study.case, tuple(sorted(study.speed.items())), study.digest))
    floor, evals = eigenvalue_floor(study)
    plain_walls, plain_cost, walls, starts, busy, same = [], [], {w: [] for w in args.workers}, \
        {w: [] for w in args.workers}, {w: [] for w in args.workers}, True
    for _ in range(args.repeats):  # interleaved, so that every configuration sees the same machine load
        t0 = time.perf_counter()
        plain = run_plain(study)
        plain_walls.append(time.perf_counter() - t0)
        plain_cost.append(float(plain["elapsed_s"].median()))
        for w in args.workers:
            starts[w].append(cluster_start(w))
            t0 = time.perf_counter()
            r = run_study(study, tmp / f"w{w}.study", workers=w, new=True, stream=io.StringIO())
            walls[w].append(time.perf_counter() - t0)
            assert r.complete, "incomplete study"
            # the workers' share of the wall time spent in samples (the rest: start, scheduling, storage, idling)
            busy[w].append(float(r.frame["elapsed_s"].sum()) / (walls[w][-1] * w))
            same &= bool(np.array_equal(r.frame["V_cr_m_s"].to_numpy(), plain["V_cr_m_s"].to_numpy(), equal_nan=True))
    med = lambda xs: float(np.median(xs))  # noqa: E731
    t_plain = med(plain_walls)
    per = t_plain / n
    print(f"\n(a) plain loop: {t_plain:.2f} s, {n / t_plain:.3g} samples/s, {per * 1e3:.1f} ms per sample "
          f"(median sample {med(plain_cost) * 1e3:.1f} ms); runs {', '.join(f'{x:.1f}' for x in plain_walls)} s")
    print(f"(c) eigenvalue floor: {evals} evaluations x {floor * 1e6:.0f} us = {evals * floor * 1e3:.2f} ms; "
          f"a sample costs {per / (evals * floor):.1f} x the floor")
    print(f"\n(b) {'workers':>7s} {'wall (s)':>9s} {'start (s)':>9s} {'samples/s':>10s} {'speed-up':>9s} "
          f"{'overhead/sample':>16s} {'excl. start':>12s} {'busy':>6s}  runs (s)")
    w0 = args.workers[0]
    for w in args.workers:
        wall, start = med(walls[w]), med(starts[w])
        ov, ov_run = (wall * w - t_plain) / n, (max(wall - start, 0.0) * w - t_plain) / n
        up = med(walls[w0]) / wall if w0 == 1 else float("nan")
        print(f"    {w:7d} {wall:9.2f} {start:9.2f} {n / wall:10.3g} {up:9.2f} {ov * 1e3:9.1f} ms "
              f"{100 * ov / per:4.0f} % "
              f"{ov_run * 1e3:6.1f} ms {100 * ov_run / per:3.0f} % {med(busy[w]):6.2f}  "
              + ", ".join(f"{x:.1f}" for x in walls[w]))
    print(f"results of every run == plain loop: {same}")
    if 1 in walls and 2 in walls:
        w1, w2 = med(walls[1]), med(walls[2])
        ov1 = (w1 - t_plain) / n
        print(f"\ntargets: 10 000 samples in < 120 s on 2 workers: {10_000 * w2 / n:.0f} s extrapolated  "
              f"{pf(10_000 * w2 / n < 120)}; speed-up 1 -> 2 workers {w1 / w2:.2f} >= 1.7  {pf(w1 / w2 >= 1.7)}; "
              f"overhead per sample (1 worker, start included) {100 * ov1 / per:.0f} % <= 10 %  "
              f"{pf(ov1 / per <= 0.10)}")
    print(f"load average at end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
