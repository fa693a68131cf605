"""Throughput of ``railhunt study``: a Monte Carlo of the built-in car's linear critical speed on
Dask (1 and 2 workers) against a plain loop over the same samples.

    .venv/bin/python benchmarks/bench_study.py [--samples N] [--small N0] [--workers 1 2] [--repeats R]
    .venv/bin/python benchmarks/bench_study.py --quick      # N = 120, N0 = 40 (smoke test)
    .venv/bin/python benchmarks/bench_study.py --full       # also the real 10 000-sample study (~2 min more)

The study is the built-in one's 32 parameters and ranges with its design replaced by a Latin
hypercube of N samples (default 400), and a second one of N0 samples (default N / 4). Printed:

(a) the plain loop: the N samples one after the other in this process
    (:func:`validation.study.engine.run_plain`: ``with_parameters`` and the classified critical
    speed per sample; the base case built once, not timed), wall time and samples per second;
(b) per worker count: the whole N0- and N-sample studies from the folder's creation to the last
    batch written (``run_study`` into a new folder: the LocalCluster's start, the workers'
    imports, base case and kernels, the batches, the Parquet files). Their difference over
    N - N0 samples is the **marginal** wall time per sample (what a sample costs once the
    workers run), the rest the **fixed** start of a study; the speed-up is the ratio of the
    marginal costs, the overhead per sample the marginal cost times the workers less the plain
    loop's per sample (scheduling, serialization, storage, the client's share of the cores);
(c) the per-sample cost against its eigenvalue floor: one ``numpy.linalg.eigvals`` of the base
    car's state matrix times the search's eigenvalue evaluations.

(d) the same in CPU time, which the machine's other load distorts far less than the walls: the
plain loop's process time per sample, and per worker count the CPU of the whole study (the
workers' processes, reaped when the cluster closes, ``RUSAGE_CHILDREN``, and this process: client,
scheduler, nannies, Parquet) with its marginal per sample over N - N0 and its overhead against the
plain loop's ("client": this process's share of the marginal); "10 000 idle" is 10 000 samples
at what the marginal CPU would give as wall on as many idle cores (fixed as measured + 10 000 x
marginal CPU / workers): an estimate for a loaded machine, not a measurement.

(f) the machine's own ceiling for two workers: the plain loop of the same N samples in two
processes at once (no Dask, no folder; each warmed up, both started together), their walls and
CPU per sample, and the speed-up they reach, 2 x (a) / the slower of the two. On a machine whose
two cores slow each other down (shared caches and memory bandwidth, or a hypervisor's vCPUs
sharing a host core), no scheduler's 1 -> 2 workers speed-up can exceed it: printed beside (b)'s
speed-up as that speed-up's share of it.

(e) with ``--full``: the real study of ``--full-samples`` samples (default 10 000, a Latin hypercube of
its own) on 2 workers, from the folder's creation to the last batch written, its wall and CPU time,
against the 120 s target; and its first samples against the plain loop's of the same design.

Targets of the study issue, printed with PASS/MISS: 10 000 samples in under 2 minutes on 2 cores
(fixed + 10 000 x marginal of 2 workers), 1 -> 2 workers speed-up >= 1.7 (marginal), overhead per
sample <= 10 % of the plain loop's (1 worker, marginal). "busy" is the share of the workers'
wall time spent in samples (the sum of the rows' ``elapsed_s`` over wall x workers), a ratio that
the machine's other load distorts less than the walls.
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
import resource  # noqa: E402
import sys  # noqa: E402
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


def _plain_twin(path: str, barrier, out) -> None:
    """(f), in a child process: the plain loop of the study at ``path``, warmed up, started at the
    barrier; puts (wall s, CPU s) on ``out``."""
    from validation.study.engine import run_plain
    from validation.study.evaluate import base_case_of, recipe_of
    from validation.study.spec import read_study

    study = read_study(path)
    base_case_of(recipe_of(study))
    run_plain(study, samples=range(3))
    barrier.wait()
    t0, c0 = time.perf_counter(), time.process_time()
    run_plain(study)
    out.put((time.perf_counter() - t0, time.process_time() - c0))


def plain_pair(path: Path) -> tuple[float, float, float, float]:
    """(f): (wall, CPU) of each of two plain loops of the study at ``path`` run at once, s."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    barrier, out = ctx.Barrier(2), ctx.Queue()
    procs = [ctx.Process(target=_plain_twin, args=(str(path), barrier, out)) for _ in range(2)]
    for p in procs:
        p.start()
    got = [out.get() for _ in procs]
    for p in procs:
        p.join()
    (w1, c1), (w2, c2) = got
    return w1, c1, w2, c2


def cpu_times() -> tuple[float, float]:
    """(this process's, its reaped children's) user + system CPU time, s."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, kids.ru_utime + kids.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=400)
    ap.add_argument("--small", type=int, default=None, help="samples of the second study (default N / 4)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=1, help="runs of each configuration, interleaved (medians)")
    ap.add_argument("--study", default="uneven_wear_car")
    ap.add_argument("--quick", action="store_true", help="N = 120, N0 = 40")
    ap.add_argument("--full", action="store_true", help="also run the real study of --full-samples on 2 workers")
    ap.add_argument("--full-samples", type=int, default=10_000)
    args = ap.parse_args()
    if args.quick:
        args.samples, args.small = 120, 40
    from validation.study.engine import run_plain, run_study
    from validation.study.evaluate import base_case_of, recipe_of

    n = args.samples
    n0 = args.small or max(1, n // 4)
    if not 0 < n0 < n:
        raise SystemExit(f"--small: got {n0}, expected 0 < N0 < N = {n}")
    tmp = Path(tempfile.mkdtemp(prefix="bench_study-"))
    study, small = lhs_study(args.study, n, tmp), lhs_study(args.study, n0, tmp)
    print(f"railhunt study benchmark: {args.study} as Latin hypercubes of {n} and {n0} samples of "
          f"{len(study.parameters)} parameters on {study.case}; medians of {args.repeats} interleaved runs; Python "
          f"{platform.python_version()}, {platform.machine()}, {os.cpu_count()} cores; load average at start "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())} ({time.strftime('%H:%M:%S')})", flush=True)
    # the base case (its contact tables) built before any timing, as the workers' caches would
    base_case_of(recipe_of(study))
    floor, evals = eigenvalue_floor(study)
    run_plain(study, samples=range(3))  # the kernels loaded, the first sample's imports done
    med = lambda xs: float(np.median(xs))  # noqa: E731
    plain_walls, plain_cost, plain_cpu, same = [], [], [], True
    pairs = []  # (f): (wall, CPU, wall, CPU) of two plain loops at once
    walls = {(w, m): [] for w in args.workers for m in (n0, n)}
    cpus = {(w, m): [] for w in args.workers for m in (n0, n)}  # (this process, workers) CPU, s
    busy = {w: [] for w in args.workers}
    for _ in range(args.repeats):  # interleaved, so that every configuration sees the same machine load
        t0, c0 = time.perf_counter(), time.process_time()
        plain = run_plain(study)
        plain_walls.append(time.perf_counter() - t0)
        plain_cpu.append(time.process_time() - c0)
        plain_cost.append(float(plain["elapsed_s"].median()))
        pairs.append(plain_pair(tmp / f"{args.study}_lhs{n}.toml"))
        for w in args.workers:
            for m, st in ((n0, small), (n, study)):
                t0, (me0, kids0) = time.perf_counter(), cpu_times()
                r = run_study(st, tmp / f"w{w}-{m}.study", workers=w, new=True, stream=io.StringIO())
                walls[(w, m)].append(time.perf_counter() - t0)
                me1, kids1 = cpu_times()
                cpus[(w, m)].append((me1 - me0, kids1 - kids0))
                assert r.complete, "incomplete study"
            # the workers' share of the wall time spent in samples (the rest: start, scheduling, storage, idling)
            busy[w].append(float(r.frame["elapsed_s"].sum()) / (walls[(w, n)][-1] * w))
            same &= bool(np.array_equal(r.frame["V_cr_m_s"].to_numpy(), plain["V_cr_m_s"].to_numpy(), equal_nan=True))
            print(f"  {w} worker(s): {n0} samples {walls[(w, n0)][-1]:.1f} s, {n} samples {walls[(w, n)][-1]:.1f} s",
                  file=sys.stderr, flush=True)
    t_plain = med(plain_walls)
    per = t_plain / n
    print(f"\n(a) plain loop: {t_plain:.2f} s, {n / t_plain:.3g} samples/s, {per * 1e3:.1f} ms per sample "
          f"(median sample {med(plain_cost) * 1e3:.1f} ms); runs {', '.join(f'{x:.1f}' for x in plain_walls)} s")
    print(f"(c) eigenvalue floor: {evals} evaluations x {floor * 1e6:.0f} us = {evals * floor * 1e3:.2f} ms; "
          f"a sample costs {per / (evals * floor):.1f} x the floor")
    print(f"\n(b) {'workers':>7s} {f'wall {n0}':>9s} {f'wall {n}':>9s} {'fixed':>7s} {'marginal':>9s} {'samples/s':>10s} "
          f"{'speed-up':>9s} {'overhead/sample':>16s} {'busy':>6s}")
    marginal, fixed = {}, {}
    for w in args.workers:
        W0, W1 = med(walls[(w, n0)]), med(walls[(w, n)])
        marginal[w] = (W1 - W0) / (n - n0)
        fixed[w] = W1 - n * marginal[w]
        ov = marginal[w] * w - per
        up = marginal[1] / marginal[w] if 1 in marginal else float("nan")
        print(f"    {w:7d} {W0:8.2f}s {W1:8.2f}s {fixed[w]:6.2f}s {marginal[w] * 1e3:7.2f}ms {1 / marginal[w]:10.3g} "
              f"{up:9.2f} {ov * 1e3:9.2f} ms {100 * ov / per:4.0f} % {med(busy[w]):6.2f}")
    print(f"results of every run == plain loop: {same}")
    cpu_per = med(plain_cpu) / n
    print(f"\n(d) CPU time: plain loop {cpu_per * 1e3:.2f} ms per sample (process time; wall {per * 1e3:.2f} ms)")
    print(f"    {'workers':>7s} {f'CPU {n0}':>9s} {f'CPU {n}':>9s} {'client':>8s} {'fixed':>7s} {'marginal':>9s} "
          f"{'overhead/sample':>16s} {'10 000 idle':>12s}")
    for w in args.workers:
        c0_, c1_ = (med([a + b for a, b in cpus[(w, m)]]) for m in (n0, n))
        mine = med([a for a, _ in cpus[(w, n)]]) - med([a for a, _ in cpus[(w, n0)]])
        cm = (c1_ - c0_) / (n - n0)
        ov = cm - cpu_per
        idle = fixed[w] + 10_000 * cm / w
        print(f"    {w:7d} {c0_:8.2f}s {c1_:8.2f}s {mine / (n - n0) * 1e3:6.2f}ms {c1_ - n * cm:6.2f}s {cm * 1e3:7.2f}ms "
              f"{ov * 1e3:9.2f} ms {100 * ov / cpu_per:4.0f} % {idle:10.0f} s")
    if 1 in marginal and 2 in marginal:
        total = fixed[2] + 10_000 * marginal[2]
        up = marginal[1] / marginal[2]
        ov1 = (marginal[1] - per) / per
        print(f"\ntargets: 10 000 samples in < 120 s on 2 workers: {total:.0f} s extrapolated "
              f"(fixed {fixed[2]:.1f} s + 10 000 x {marginal[2] * 1e3:.2f} ms)  {pf(total < 120)}; speed-up 1 -> 2 "
              f"workers {up:.2f} >= 1.7  {pf(up >= 1.7)}; overhead per sample (1 worker) {100 * ov1:.0f} % <= 10 %  "
              f"{pf(ov1 <= 0.10)}")
    slow = med([max(p[0], p[2]) for p in pairs])
    ceiling = 2.0 * t_plain / slow
    print(f"\n(f) two plain loops at once (two processes, no Dask): {n} samples each in "
          + ", ".join(f"{p[0]:.1f} / {p[2]:.1f} s" for p in pairs)
          + f" (CPU {med([p[1] + p[3] for p in pairs]) / (2 * n) * 1e3:.2f} ms per sample against "
          f"{cpu_per * 1e3:.2f} ms alone): the machine's own 1 -> 2 speed-up {ceiling:.2f}")
    if 1 in marginal and 2 in marginal:
        print(f"    the 2-worker study's speed-up {marginal[1] / marginal[2]:.2f} is "
              f"{100 * marginal[1] / marginal[2] / ceiling:.0f} % of it")
    if args.full:
        same &= full_study(args.study, args.full_samples, tmp)
    print(f"load average at end {' '.join(f'{x:.2f}' for x in os.getloadavg())} ({time.strftime('%H:%M:%S')})")
    raise SystemExit(0 if same else 1)


def full_study(name: str, n: int, tmp: Path, workers: int = 2, check: int = 40) -> bool:
    """(e): the real n-sample study on ``workers`` workers, timed from the folder's creation to the
    last batch written; True when its first ``check`` samples equal the plain loop's."""
    from validation.study.engine import run_plain, run_study

    study = lhs_study(name, n, tmp)
    print(f"\n(e) the real study: {n} samples on {workers} workers (load average at start "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}, {time.strftime('%H:%M:%S')})", flush=True)
    t0, (me0, kids0) = time.perf_counter(), cpu_times()
    r = run_study(study, tmp / f"full-w{workers}-{n}.study", workers=workers, new=True, stream=io.StringIO())
    wall = time.perf_counter() - t0
    me1, kids1 = cpu_times()
    assert r.complete, "incomplete study"
    cpu = (me1 - me0) + (kids1 - kids0)
    busy = float(r.frame["elapsed_s"].sum()) / (wall * workers)
    failed = int((r.frame["status"] == "failed").sum())
    plain = run_plain(study, samples=range(check))
    same = bool(np.array_equal(r.frame["V_cr_m_s"].to_numpy()[:check], plain["V_cr_m_s"].to_numpy(), equal_nan=True))
    print(f"    wall {wall:.1f} s ({n / wall:.0f} samples/s), CPU {cpu:.1f} s ({cpu / n * 1e3:.2f} ms per sample: "
          f"workers {(kids1 - kids0):.1f} s, this process {(me1 - me0):.1f} s), busy {busy:.2f}, {failed} failed; "
          f"first {check} == plain loop: {same}")
    print(f"    target: {n} samples in < 120 s on {workers} workers: {wall:.0f} s  {pf(wall < 120)}"
          + ("" if n == 10_000 else f" (for {n} samples, not 10 000)"))
    return same


if __name__ == "__main__":
    main()
