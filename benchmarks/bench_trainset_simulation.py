"""Time simulation of trainsets: cost per car per simulated second against the number of cars.

    .venv/bin/python benchmarks/bench_trainset_simulation.py [--case NAME] [--cars 1 2 5 10 20]
                                                             [--t-end 2] [--rtol 1e-6] [--repeats 3]
                                                             [--norm car|state] [--disturb lead|every]
                                                             [--crossing dense|redo]
                                                             [--engine monolithic|partitioned] [--macro-step H]
                                                             [--iterations K] [--statistic best|median]

The native compiled path (:func:`native_model.vehicle.compiled_simulation.simulate_compiled`) runs
the trainset as one forest of DeNOC chains whose force elements join the cars; its recursive
algorithms are O(n) in the bodies, so the cost per car and simulated second should not grow with
N. For each N the trainset ``--case`` (default ``manchester_trainset_3``: Manchester cars on
S1002/UIC60 with the built-in couplers) rebuilt with N cars, run at ``--fraction`` (default 0.8)
of the single car's linear critical speed from a 3 mm lateral disturbance of the leading wheelset,
saturating contact forces of the case, derived outputs off, one thread. Printed per N: the
coordinates, right-hand-side evaluations, wall and CPU time (best of ``--repeats``, or their
median with ``--statistic median``, after a warm-up run that loads or compiles the numba kernels;
every N is built and warmed up first, then the repeats go round-robin over N, so that a burst of
another job's load on the shared machine falls on all N alike), cost per car per simulated second (CPU
time: the machine is shared) and its ratio to N = 1 (target: flat within 20 %), the cost per car
and evaluation, the leading wheelset's amplitude at the end (the runs decay: a stable speed keeps
the step-size control comparable between N).

``--norm`` is the step-size control's error norm (``simulate_compiled(error_norm=...)``): ``car``
(default) the largest of the cars' RMS norms, which holds every car to the tolerance as if it
ran alone, so that each N runs at the same accuracy per car; ``state`` SciPy's RMS over the whole
state, under which the disturbed leading car's tolerance widens as sqrt(N) among the quiet cars
(fewer evaluations per simulated second as N grows, at a lower accuracy of the leading car).

``--disturb`` is where the 3 mm start is: ``lead`` (default) the leading wheelset c1.w1 only, one
disturbed car among N - 1 quiet ones; ``every`` every car's leading wheelset (c1.w1, c2.w1, ...),
so that every car carries the same motion and the same work per evaluation (a quiet car's
normal-load fixed point converges in about one pass, a moving one's in 2.5: under ``lead`` the
per-car cost falls with N by the physics of the runs, not the algorithm's order; ``every``
measures the order of the algorithm).

``--crossing`` is the integrator's treatment of a wheelset crossing a contact jump
(``simulate_compiled(crossing=...)``): ``dense`` (default) accepts the step up to the crossing on
its dense output, ``redo`` redoes the step up to it (the earlier integrator). Every wheelset's
crossings end a step of the one integrator, so with every car disturbed they grow as N; printed
per N beside the evaluations.

``--engine partitioned`` runs :func:`native_model.vehicle.partitioned_simulation.simulate_partitioned`
instead: one DOPRI5 per car (each with its own steps and crossings, its own RMS norm: the
``car`` norm), the cars coupled through the couplers over macro steps of ``--macro-step`` H
(default the engine's, 5 ms for these couplers; ``docs/trainsets.md``, "Partitioned time
simulation"). Its evaluations are car evaluations (summed over the cars); the monolithic's are
trainset evaluations, so the cost per car and evaluation is CPU / (N evaluations) for the
monolithic run and CPU / evaluations for the partitioned one; the crossings are summed over the cars' integrators alike (and over
the passes with ``--iterations`` K waveform-relaxation passes per macro step).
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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--case", default="manchester_trainset_3")
    p.add_argument("--cars", type=int, nargs="+", default=[1, 2, 5, 10, 20])
    p.add_argument("--t-end", type=float, default=2.0, help="simulated time per run, s")
    p.add_argument("--rtol", type=float, default=1e-6)
    p.add_argument("--fraction", type=float, default=0.8, help="speed as a fraction of the car's V_cr")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--norm", choices=("car", "state"), default="car", help="the step-size control's error norm")
    p.add_argument("--crossing", choices=("dense", "redo"), default="dense",
                   help="a step across a contact jump: accepted up to it (dense) or redone to it (redo)")
    p.add_argument("--disturb", choices=("lead", "every"), default="lead",
                   help="3 mm on the leading wheelset only, or on every car's leading wheelset")
    p.add_argument("--engine", choices=("monolithic", "partitioned"), default="monolithic",
                   help="one integrator over the trainset, or one per car coupled over macro steps")
    p.add_argument("--macro-step", type=float, default=None,
                   help="the partitioned run's macro step H, s (default the engine's: 5 ms here)")
    p.add_argument("--iterations", type=int, default=0, help="the partitioned run's waveform-relaxation passes")
    p.add_argument("--statistic", choices=("best", "median"), default="best",
                   help="the repeats' CPU and wall times: the best or the median")
    args = p.parse_args(argv)

    from native_model.vehicle.compiled_simulation import simulate_compiled
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.partitioned_simulation import simulate_partitioned
    from railcore.case_file import load_case
    from validation.trainset_convergence import trainset_of
    from validation.vehicle_analysis import vehicle_critical_speed

    base = load_case(args.case)
    single = trainset_of(base, 1)
    crit = vehicle_critical_speed(single, "native", scan="adaptive").result.critical_speed
    if crit is None:
        print(f"{args.case}: the single car has no linear critical speed to place the runs", file=sys.stderr)
        return 2
    V = args.fraction * crit.speed
    print(f"{args.case}: single car V_cr {crit.speed:.3f} m/s; runs at {V:.3f} m/s ({args.fraction:g} V_cr), "
          f"y0 3 mm on {'c1.w1' if args.disturb == 'lead' else 'every car' + chr(39) + 's w1'}, t_end {args.t_end:g} s, rtol {args.rtol:g} (atol rtol x 1e-3), error norm "
          f"{args.norm!r}, crossing {args.crossing!r}, compiled, derived off, engine {args.engine!r}"
          + (f" (macro step {'default' if args.macro_step is None else f'{args.macro_step * 1e3:g} ms'}, "
             f"{args.iterations} relaxation passes)"
             if args.engine == "partitioned" else ""))
    print(f"python {platform.python_version()}, {platform.machine()}, load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(f"{args.statistic} of {args.repeats} repeats, round-robin over N")
    print(f"{'N':>4} {'coords':>7} {'evals':>8} {'wall s':>8} {'CPU s':>8} {'s/(car sim s)':>14} {'ratio':>6} "
          f"{'us/(car eval)':>14} {'crossings':>9} {'|y| end mm':>11}")
    runs = []
    for n in args.cars:  # every N built and warmed up first; then the repeats round-robin over N
        case = trainset_of(base, n)
        model = vehicle_model(case, forces=case.contact_forces)
        state0 = np.zeros(2 * model.n_dof)
        for i in range(1, n + 1) if args.disturb == "every" else (1,):
            state0[model.coordinates.index(f"c{i}.w1.y")] = 3e-3

        def run(model=model, state0=state0):
            if args.engine == "partitioned":
                return simulate_partitioned(model, V, state0, args.t_end, rtol=args.rtol, atol=args.rtol * 1e-3,
                                            macro_step=args.macro_step, iterations=args.iterations,
                                            crossing=args.crossing)
            return simulate_compiled(model, V, state0, t_end=args.t_end, rtol=args.rtol, atol=args.rtol * 1e-3,
                                     derived=False, error_norm=args.norm, crossing=args.crossing)

        t0 = time.perf_counter()
        r = run()
        runs.append(dict(n=n, model=model, run=run, warm=time.perf_counter() - t0, result=r, walls=[], cpus=[]))
    for _ in range(args.repeats):
        for x in runs:
            t0, c0 = time.perf_counter(), time.process_time()
            x["result"] = x["run"]()
            x["walls"].append(time.perf_counter() - t0)
            x["cpus"].append(time.process_time() - c0)
    pick = min if args.statistic == "best" else np.median
    rows = []
    for x in runs:
        n, model, r = x["n"], x["model"], x["result"]
        wall, cpu = float(pick(x["walls"])), float(pick(x["cpus"]))
        per = cpu / (n * args.t_end)
        rows.append((n, per))
        if args.engine == "partitioned":  # car evaluations; the end state's c1.w1.y
            stats, car_evals = r["stats"], r["stats"]["nfev"]
            evals, y_end = car_evals / n, r["states"][-1][model.coordinates.index("c1.w1.y")]
        else:
            stats, evals, y_end = r.stats, r.stats["nfev"], r.lateral("c1.w1")[-1]
        print(f"{n:4d} {model.n_dof:7d} {stats['nfev']:8d} {wall:8.3f} {cpu:8.3f} {per:14.4f} {per / rows[0][1]:6.2f} "
              f"{cpu / (n * evals) * 1e6:14.1f} {stats['breakpoint_crossings']:9d} {abs(y_end) * 1e3:11.4f}"
              f"   (first run {x['warm']:.2f} s)", flush=True)
    ratios = [per / rows[0][1] for _, per in rows]
    spread = max(ratios) / min(ratios) - 1.0
    print(f"load average {' '.join(f'{x:.1f}' for x in os.getloadavg())} at the end")
    print(f"cost per car per simulated second: {min(ratios):.2f} .. {max(ratios):.2f} x N = {rows[0][0]}'s; "
          f"spread {spread * 100:.0f} % ({'PASS' if spread <= 0.2 else 'MISS'}, target flat within 20 %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
