"""Exudyn vehicle time runs: Newton's fixed absolute tolerance (1e-5 N) against the scaled one.

    .venv/bin/python benchmarks/bench_exudyn_newton.py --out DIR
        [--runs manchester_car:47.82:6 high_speed_car:70.05:4] [--window 2] [--envelope 0.5]

Each run (CASE:V:T_END, from 5 mm on w1, the case's contact forces, k_n 4e10 N/m, the 0.25 ms
generalized-alpha step of ``railhunt nonlinear-speed --model exudyn`` on real profiles) is made
twice by :func:`exudyn_models.vehicle.simulate`: with ``newton_abs_tol=1e-5`` (the former fixed
default) and with the default :func:`exudyn_models.vehicle.newton_tolerance` (1e-6 of the largest
axle load). Printed per run: steps (more than T_END / step when Newton failed and Exudyn halved
the step), Newton iterations per step, Jacobian updates, CPU time (``time.process_time``, the
whole call) per simulated second; the last window's amplitude of w1.y and the hunting frequency
over the last two windows (:func:`railcore.nonlinear_speed.window_metrics`, as the verdicts), the
envelope max |w1.y| per ``--envelope`` s, and the two runs' differences. One thread (BLAS, numba);
the load average is printed at the start and the end. Each finished run is kept in DIR
(``<case>_<V>_<T>_<tol>.npz`` and ``.json``): a rerun with the same DIR only prints.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_k, "1")

import numpy as np  # noqa: E402

STEP = 2.5e-4        #: s, the Exudyn step on tabulated profiles (exudyn_vehicle_simulator)
OUTPUT = 2e-3        #: s
Y0 = 5e-3            #: m, the nonlinear searches' disturbance on profiles
FIXED = 1e-5         #: N, the former fixed default


def run(case_name: str, V: float, t_end: float, tol, out: Path) -> dict:
    """One run (``tol`` None: the scaled default), from DIR when it is there."""
    label = "scaled" if tol is None else f"{tol:g}"
    stem = f"{case_name}_{V:g}_{t_end:g}_{label}"
    js, npz = out / (stem + ".json"), out / (stem + ".npz")
    if js.exists():
        rec = json.loads(js.read_text())
        rec["t"], rec["y"] = (np.load(npz)[k] for k in ("t", "y"))
        return rec
    import exudyn_models.vehicle as ev
    from exudyn_models.wheelset import ContactSettings
    from railcore.case_file import load_case
    from validation.exudyn_comparison import CONTACT_STIFFNESS
    from validation.nonlinear_cli import contact_forces_of

    case = load_case(case_name)
    print(f"  {case_name} at {V:g} m/s, {t_end:g} s, tolerance {label} ...", file=sys.stderr, flush=True)
    c0 = time.process_time()
    r = ev.simulate(case, V, Y0, t_end, ContactSettings(k_n=CONTACT_STIFFNESS), step=STEP, output_period=OUTPUT,
                    forces=contact_forces_of(case), newton_abs_tol=tol)
    cpu = time.process_time() - c0
    s = r.stats
    rec = {"case": case_name, "V": V, "t_end": t_end, "tolerance": label, "newton_abs_tol": s["newton_abs_tol"],
           "steps": s["steps"], "newton_iterations": s["newton_iterations"],
           "jacobian_updates": s["jacobian_updates"], "cpu_s": cpu, "load": os.getloadavg()[0]}
    np.savez(npz, t=r.t, y=r.y["w1"])
    js.write_text(json.dumps(rec, indent=1))
    rec["t"], rec["y"] = r.t, r.y["w1"]
    return rec


def metrics(rec: dict, window: float):
    from railcore.nonlinear_speed import History, window_metrics

    h = History(t=rec["t"], y=rec["y"], speed=np.full(len(rec["t"]), rec["V"]), final_state=None, stopped=False)
    return window_metrics(h, window, Y0)


def envelope(rec: dict, width: float) -> np.ndarray:
    t, y = rec["t"], np.abs(rec["y"])
    edges = np.arange(0.0, rec["t_end"] + 1e-9, width)
    return np.array([np.max(y[(t >= a) & (t <= b)]) for a, b in zip(edges[:-1], edges[1:])])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--runs", nargs="+", default=["manchester_car:47.82:6", "high_speed_car:70.05:4"])
    ap.add_argument("--window", type=float, default=2.0)
    ap.add_argument("--envelope", type=float, default=0.5)
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    import exudyn

    print(f"Exudyn vehicle runs, fixed vs scaled Newton tolerance; exudyn {exudyn.__version__}, numpy {np.__version__}, "
          f"threads 1; load average at start {os.getloadavg()[0]:.2f}; step {STEP:g} s, y0 {Y0 * 1e3:g} mm, k_n 4e10 N/m")
    for spec in a.runs:
        name, V, T = spec.split(":")
        V, T = float(V), float(T)
        pair = [run(name, V, T, FIXED, a.out), run(name, V, T, None, a.out)]
        print(f"\n{name} at {V:g} m/s, {T:g} s ({T / STEP:.0f} steps asked)")
        print(f"  {'tolerance':>18} {'steps':>6} {'it/step':>8} {'Jacobians':>9} {'CPU s':>7} {'CPU/sim s':>9} "
              f"{'load':>5} {'amp (mm)':>9} {'f (Hz)':>8}")
        ms = []
        for rec in pair:
            m = metrics(rec, a.window)
            ms.append(m)
            f = float("nan") if m.frequency is None else m.frequency
            print(f"  {rec['tolerance'] + ' (' + format(rec['newton_abs_tol'], '.3g') + ' N)':>18} {rec['steps']:>6} "
                  f"{rec['newton_iterations'] / rec['steps']:>8.2f} {rec['jacobian_updates']:>9} {rec['cpu_s']:>7.1f} "
                  f"{rec['cpu_s'] / T:>9.2f} {rec['load']:>5.1f} {m.amplitude * 1e3:>9.5f} {f:>8.4f}")
        (old, new), (mo, mn) = pair, ms
        n = min(len(old["t"]), len(new["t"]))
        same_grid = np.allclose(old["t"][:n], new["t"][:n], rtol=0.0, atol=1e-9)
        d_amp = mn.amplitude / mo.amplitude - 1.0
        d_f = (mn.frequency / mo.frequency - 1.0) if mo.frequency and mn.frequency else float("nan")
        print(f"  scaled vs fixed: amplitude {d_amp:+.2e}, frequency {d_f:+.2e}, CPU fixed / scaled "
              f"{old['cpu_s'] / new['cpu_s']:.2f}" + (f", max |dy(w1)| {np.max(np.abs(old['y'][:n] - new['y'][:n])):.2e} m" if same_grid else ""))
        eo, en = envelope(old, a.envelope), envelope(new, a.envelope)
        print(f"  envelope max|w1.y| per {a.envelope:g} s (mm), fixed : " + " ".join(f"{v * 1e3:.4g}" for v in eo))
        print(f"  envelope max|w1.y| per {a.envelope:g} s (mm), scaled: " + " ".join(f"{v * 1e3:.4g}" for v in en))
        print(f"  envelope, largest relative difference: {np.max(np.abs(en / eo - 1.0)):.2e}")
    print(f"\nload average at end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
