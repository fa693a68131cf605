"""The compiled wheelset's two treatments of a contact-jump crossing: cost and accuracy.

    .venv/bin/python benchmarks/bench_wheelset_crossing.py [--repeats 5] [--t-end 10] [--speeds 34.2461 65]

The S1002/UIC60 wheelset (built-in case ``s1002_uic60_wheelset``, the contact forces of ``railhunt
nonlinear-speed``: Shen-Hedrick-Elkins, mu 0.3, the flange in the contact table) from y0 = 5 mm at
rest, ``t_end`` s, output every 1 ms, integrated by
:func:`native_model.wheelset.compiled_simulation.integrate` with ``crossing="dense"`` (the step
across a breakpoint accepted up to the crossing on its dense output) and with its exact twin
``crossing="redo"`` (the step cut back to the crossing and redone), at the speeds ``--speeds``
(default 1.1 V_nl = 34.2461 m/s of ``bench_nonlinear_hunting.py``, the cycle on the tread across the
+-0.209 mm jumps, and 65 m/s, the cycle on the flange root across all of them) and a ladder of
rtol (atol = rtol * 1e-3, the CLI's convention).

Per run: right-hand-side evaluations, accepted / rejected steps, crossings, cut-backs, the CPU
time (``time.process_time``, median of ``--repeats`` runs, dense and redo alternating, so that a
change of the machine's load falls on both), and two errors against the rtol 1e-10 run of the
same twin and, in brackets, of the other: the largest |y - y_ref| over the run relative to the
reference's max |y|, and the relative error of the limit-cycle amplitude (max |y| over the last
2 s). The machine's load average (``os.getloadavg``) is printed beside each table.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: before numpy and numba are imported

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from native_model.wheelset.compiled_dynamics import compile_wheelset  # noqa: E402
from native_model.wheelset.compiled_kernels import CROSSINGS, DEFAULT_CROSSING  # noqa: E402
from native_model.wheelset.compiled_simulation import DONE, integrate  # noqa: E402
from native_model.wheelset.equations_of_motion import wheelset_model  # noqa: E402
from railcore.case_file import load_case  # noqa: E402
from validation.nonlinear_cli import contact_forces_of  # noqa: E402

Y0 = 5e-3                 #: m, initial lateral disturbance (at rest)
OUTPUT = 1e-3             #: s, output period
WINDOW = 2.0              #: s, the last window of the amplitude
REF_RTOL = 1e-10
RTOLS = (1e-3, 1e-6, 1e-8)
ATOL_PER_RTOL = 1e-3
#: the integrator's crossing treatments, the default first
TWINS = (DEFAULT_CROSSING, *(c for c in CROSSINGS if c != DEFAULT_CROSSING))


def run(cw, V, t_end, rtol, crossing):
    """One run; returns (t, y, stats) with the CPU time in stats["cpu_time_s"]."""
    t, s, code, *_, stats = integrate(cw, [0.0, Y0, 0.0, 0.0, 0.0, 0.0], t_end, V0=V, output_period=OUTPUT,
                                      rtol=rtol, atol=rtol * ATOL_PER_RTOL, crossing=crossing)
    if code != DONE:
        raise RuntimeError(f"run at V = {V} m/s, rtol {rtol:g}, {crossing} ended with code {code}")
    return t, s[:, 1], stats


def errors(y, ref, t, t_end):
    """(largest |y - y_ref| / max |y_ref|, relative amplitude error over the last WINDOW s)."""
    last = t >= t_end - WINDOW - 1e-12
    amp, amp_ref = np.max(np.abs(y[last])), np.max(np.abs(ref[last]))
    return np.max(np.abs(y - ref)) / np.max(np.abs(ref)), amp / amp_ref - 1.0


def table(cw, V, t_end, repeats):
    load = os.getloadavg()
    print(f"\nV = {V:g} m/s, {t_end:g} s from y0 = {Y0 * 1e3:g} mm; CPU = median of {repeats} (dense and redo "
          f"alternating); load average before {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    refs = {c: run(cw, V, t_end, REF_RTOL, c) for c in TWINS}
    t = refs["dense"][0]
    d_ref = np.max(np.abs(refs["dense"][1] - refs["redo"][1])) / np.max(np.abs(refs["redo"][1]))
    print(f"    rtol 1e-10 references: max |y| {np.max(np.abs(refs['redo'][1])) * 1e3:.6f} mm, amplitude "
          f"{np.max(np.abs(refs['redo'][1][t >= t_end - WINDOW - 1e-12])) * 1e3:.6f} mm; dense vs redo {d_ref:.2e} "
          f"of max |y|; evaluations dense {refs['dense'][2]['nfev']}, redo {refs['redo'][2]['nfev']}")
    print(f"    {'rtol':>6} {'crossing':>8} {'evals':>8} {'acc/rej':>11} {'cross':>6} {'cuts':>5} {'CPU s':>7} "
          f"{'y err (other ref)':>22} {'amp err (other ref)':>24}")
    for rtol in RTOLS:
        cpu = {c: [] for c in TWINS}
        last = {}
        for _ in range(repeats):
            for c in TWINS:
                last[c] = run(cw, V, t_end, rtol, c)
                cpu[c].append(last[c][2]["cpu_time_s"])
        for c in TWINS:
            other = "redo" if c == "dense" else "dense"
            _, y, st = last[c]
            e, a = errors(y, refs[c][1], t, t_end)
            eo, ao = errors(y, refs[other][1], t, t_end)
            print(f"    {rtol:>6g} {c:>8} {st['nfev']:>8} {st['accepted_steps']:>5}/{st['rejected_steps']:<5} "
                  f"{st['breakpoint_crossings']:>6} {st['cut_backs']:>5} {statistics.median(cpu[c]):>7.3f} "
                  f"{e:>10.2e} ({eo:.2e}) {a:>+11.2e} ({ao:+.2e})")
    load = os.getloadavg()
    print(f"    load average after {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--speeds", type=float, nargs="+", default=[34.2461, 65.0])
    args = ap.parse_args(argv)
    case = load_case("s1002_uic60_wheelset")
    forces = contact_forces_of(case)
    cw = compile_wheelset(wheelset_model(case, forces))
    t0 = time.process_time()
    run(cw, args.speeds[0], 0.01, 1e-6, "dense")  # the kernels load from numba's cache (or compile)
    print(f"compiled wheelset crossings: case s1002_uic60_wheelset, {forces}; warm-up "
          f"{time.process_time() - t0:.2f} s CPU; threads numba {os.environ['NUMBA_NUM_THREADS']}")
    for V in args.speeds:
        table(cw, V, args.t_end, args.repeats)


if __name__ == "__main__":
    main()
