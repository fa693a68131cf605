"""Nonlinear hunting on real profiles: cost of a limit cycle at equal accuracy, native vs Exudyn.

    .venv/bin/python benchmarks/bench_nonlinear_hunting.py [--case NAME] [--quick] [--no-exudyn]
                                                           [--flange-speeds 65 70] [--repeats 3]

The performance figures of nonlinear hunting on real profiles, on the built-in case
``s1002_uic60_wheelset`` (S1002 on UIC60 1:40) with the contact forces of ``railhunt
nonlinear-speed`` (:func:`validation.nonlinear_cli.contact_forces_of`: Shen-Hedrick-Elkins
saturation, mu 0.3, no dead-band spring: the flange is in the contact table).
All figures are measured in the same run, single-threaded (BLAS/OpenMP/numba threads set to 1
unless the environment says otherwise; Exudyn runs one thread with Python user functions):

(a) the nonlinear critical speed V_nl by bisection
    (:func:`railcore.nonlinear_speed.nonlinear_critical_speed_bisection`) with the native simulator
    the CLI builds (:func:`validation.nonlinear_cli.make_simulator`, compiled engine, rtol 1e-8,
    atol 1e-11): bracket [20, 60] m/s, y0 = 5 mm, at most 12 runs of 10 s, 2 s windows, i.e.
    ``railhunt nonlinear-speed s1002_uic60_wheelset --y0 0.005 --v-min 20 --v-max 60`` without the
    resume store. Its wall time is timed after one warm-up run (the first call of the numba kernel
    loads its on-disk cache, or compiles it on a fresh checkout; timed and printed separately).
(b) at V = 1.1 V_nl from y0 = 5 mm at rest, ``t_end`` = 10 s: the native model
    (``native_simulator(model, engine="compiled")``, i.e. ``simulation.simulate(model, V, q0,
    t_end, rtol, atol, engine="compiled")``), a reference at rtol 1e-10 (atol = rtol * 1e-3 as in
    the CLI) and a ladder of looser rtol; per setting the limit-cycle amplitude (max |y| over the
    last window: :func:`railcore.nonlinear_speed.classify`, the amplitude of the verdicts) and the
    hunting frequency, their relative errors against the reference, the work (right-hand-side
    evaluations and accepted steps), the wall time of the whole call (best of ``--repeats``) and
    the simulated-to-wall ratio. The chosen setting is the loosest whose
    amplitude is within 0.5 % of the reference.
(c) the same for the Exudyn wheelset (:func:`exudyn_models.nonlinear_simulator.exudyn_simulator`,
    Python contact user function, default elastic contact ``ContactSettings()``): generalized-alpha
    steps against an Exudyn reference at a small step (one run per step: they take seconds to
    minutes; work: contact user-function calls and time steps). Each model is judged against its own reference (the elastic contact moves the cycle
    by about a percent); the native-vs-Exudyn difference of the references is a separate line. The
    symbolic user function is tried and reported as not available when the model refuses it.
(d) where the contact is: the jumps of the contact table (left wheel; the right wheel mirrors
    them), and per run the largest |y| and contact angle over the last window and over the whole
    run (contact angle from the model's contact table splines); "flange" means a contact angle
    above FLANGE_DELTA_DEG.
(e) the native ladder again at ``--flange-speeds`` (default 65 and 70 m/s), where the cycle runs on
    the flange root; a run that fails (|y| leaves the contact table at 10 mm, SimulationError) is
    reported as failed with its message.
(f) summary: the chosen settings, the bisection time and the targets (bisection < 60 s, native
    >= 20 x faster than real time), and the native-vs-Exudyn speed ratio at equal accuracy.

Progress goes to stderr, the tables to stdout. ``--quick`` (smoke test): 4 s runs with 0.8 s
windows (also in the bisection), two ladder steps per model, one repeat, Exudyn reference 5e-4 s.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: before numpy and numba are imported

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402

import numpy as np  # noqa: E402

from native_model.wheelset.equations_of_motion import wheelset_model  # noqa: E402
from native_model.wheelset.nonlinear_simulator import native_simulator  # noqa: E402
from railcore.case_file import load_case  # noqa: E402
from railcore.errors import ModelError  # noqa: E402
from railcore.nonlinear_speed import (  # noqa: E402
    FAILURES,
    Verdict,
    classify,
    nonlinear_critical_speed_bisection,
)
from validation.nonlinear_cli import contact_forces_of, make_simulator  # noqa: E402

Y0 = 5e-3                     #: m, initial lateral disturbance (at rest)
V_BRACKET = (20.0, 60.0)      #: m/s, bisection bracket
MAX_SPEEDS = 12
BISECTION_RTOL = 1e-8         #: the CLI default
SPEED_FACTOR = 1.1            #: V = 1.1 V_nl
AMPLITUDE_TOL = 5e-3          #: relative amplitude error of an accepted setting
ATOL_PER_RTOL = 1e-3          #: atol = rtol * 1e-3 (validation.nonlinear_cli.make_simulator)
NATIVE_REF_RTOL = 1e-10
NATIVE_RTOLS = (1e-2, 3e-3, 1e-3, 1e-4, 1e-5, 1e-6, 1e-8)   #: loose to tight
EXUDYN_REF_STEP = 1e-4        #: s
EXUDYN_STEPS = (2e-3, 1e-3, 5e-4, 2.5e-4)                    #: s, loose to tight
FLANGE_SPEEDS = (65.0, 70.0)  #: m/s
FLANGE_DELTA_DEG = 10.0       #: contact angle above which the contact is on the flange (root or flank)
OUTPUT = 1e-3                 #: s, output grid of every run (the amplitude is max |y| on it)
TARGET_BISECTION_S = 60.0
TARGET_RATIO = 20.0


def log(*args):
    print(*args, file=sys.stderr, flush=True)


@dataclass
class Run:
    """One setting of one model at one speed (wall: best of the repeats; NaN fields if failed)."""

    model: str
    V: float
    setting: str
    verdict: Verdict | None
    wall: float
    t_end: float
    t: np.ndarray | None = None
    y: np.ndarray | None = None
    evals: int = 0                #: right-hand sides (native) or contact user-function calls (Exudyn)
    steps: int = 0                #: accepted steps (native) or time steps (Exudyn)
    message: str = ""
    amp_err: float = float("nan")
    freq_err: float = float("nan")

    @property
    def failed(self) -> bool:
        return self.verdict is None

    @property
    def ratio(self) -> float:
        return self.t_end / self.wall

    def compare(self, ref: "Run") -> "Run":
        if not self.failed and not ref.failed:
            self.amp_err = self.verdict.amplitude / ref.verdict.amplitude - 1.0
            if self.verdict.frequency and ref.verdict.frequency:
                self.freq_err = self.verdict.frequency / ref.verdict.frequency - 1.0
        return self


def timed_run(sim, model: str, V: float, setting: str, t_end: float, window: float, repeats: int) -> Run:
    """``sim.simulate(V, Y0, t_end)`` ``repeats`` times; the last history classified."""
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        try:
            h = sim.simulate(V, Y0, t_end)
        except FAILURES as exc:
            log(f"    {model} {setting} at {V:.4f} m/s: FAILED: {exc}")
            return Run(model, V, setting, None, time.perf_counter() - t0, t_end, message=str(exc))
        walls.append(time.perf_counter() - t0)
    v = classify(h, window, y0=Y0)
    log(f"    {model} {setting} at {V:.4f} m/s: {v.verdict}, amplitude {v.amplitude * 1e3:.5f} mm, "
        f"best wall {min(walls):.3f} s of {repeats}")
    st = h.stats
    return Run(model, V, setting, v, min(walls), t_end, t=np.asarray(h.t), y=np.asarray(h.y),
               evals=int(st.get("nfev", st.get("user_function_calls", 0))),
               steps=int(st.get("accepted_steps", st.get("steps", 0))))


def loosest_passing(runs: list[Run]) -> Run | None:
    """The loosest run (runs ordered loose to tight) within AMPLITUDE_TOL, with every tighter one too."""
    chosen = None
    for r in reversed(runs):
        if r.failed or not abs(r.amp_err) <= AMPLITUDE_TOL:
            break
        chosen = r
    return chosen


def native_ladder(model, V, t_end, window, rtols, repeats):
    def sim(rtol):
        return native_simulator(model, output_period=OUTPUT, rtol=rtol, atol=rtol * ATOL_PER_RTOL, engine="compiled")

    ref = timed_run(sim(NATIVE_REF_RTOL), "native", V, f"rtol {NATIVE_REF_RTOL:g}", t_end, window, repeats)
    runs = [timed_run(sim(rtol), "native", V, f"rtol {rtol:g}", t_end, window, repeats).compare(ref)
            for rtol in rtols]
    return ref, runs


def exudyn_ladder(case, forces, V, t_end, window, steps, ref_step):
    from exudyn_models.nonlinear_simulator import exudyn_simulator

    def sim(step):
        return exudyn_simulator(case, forces, step=step, output_period=OUTPUT)

    ref = timed_run(sim(ref_step), "Exudyn", V, f"step {ref_step:g} s", t_end, window, 1)
    runs = [timed_run(sim(step), "Exudyn", V, f"step {step:g} s", t_end, window, 1).compare(ref) for step in steps]
    return ref, runs


def symbolic_status(case, forces, V) -> str:
    """'' if the symbolic user function runs on this case, else the model's reason."""
    from exudyn_models.nonlinear_simulator import exudyn_simulator

    try:
        exudyn_simulator(case, forces, step=1e-3, output_period=OUTPUT, user_functions="symbolic").simulate(V, Y0, 0.01)
    except (ModelError, *FAILURES) as exc:
        return f"{type(exc).__name__}: {exc}"
    return ""


def contact_angles(kin, y) -> np.ndarray:
    """Largest track-frame contact angle of the two wheels at each lateral position y, rad."""
    theta = np.zeros(6)
    out = np.empty(len(y))
    for k, yk in enumerate(y):
        left, right = kin.contacts(np.array([0.0, yk, 0.0]), theta)  # normal (0, -s sin delta, cos delta)
        out[k] = max(np.arctan2(-left.normal[1], left.normal[2]), np.arctan2(right.normal[1], right.normal[2]))
    return out


def contact_line(kin, r: Run, window: float) -> str:
    if r.failed:
        return f"    {r.model:7s} {r.V:8.3f} m/s {r.setting:>16s}: failed ({r.message})"
    last = r.y[r.t >= r.t[-1] - window]
    d_last, d_all = np.degrees(contact_angles(kin, last).max()), np.degrees(contact_angles(kin, r.y).max())
    flange = "flange" if d_last > FLANGE_DELTA_DEG else "tread"
    return (f"    {r.model:7s} {r.V:8.3f} m/s {r.setting:>16s}: last window max|y| {np.abs(last).max() * 1e3:7.4f} mm, "
            f"max delta {d_last:6.2f} deg ({flange});  whole run max|y| {np.abs(r.y).max() * 1e3:7.4f} mm, "
            f"max delta {d_all:6.2f} deg")


def fmt_err(e: float) -> str:
    return f"{e:+9.2e}" if np.isfinite(e) else f"{'-':>9s}"


def print_ladder(title, ref: Run, runs: list[Run], chosen: Run | None):
    print(title)
    print(f"    {'setting':>16s} {'verdict':>11s} {'amp (mm)':>10s} {'amp err':>9s} {'f (Hz)':>8s} {'f err':>9s} "
          f"{'evals':>8s} {'steps':>7s} {'wall s':>8s} {'sim/wall':>9s}")
    for r in [ref] + runs:
        tag = " reference" if r is ref else ("  <- chosen" if r is chosen else "")
        if r.failed:
            print(f"    {r.setting:>16s} {'failed':>11s}  {r.message}")
            continue
        v = r.verdict
        f = f"{v.frequency:8.4f}" if v.frequency else f"{'-':>8s}"
        print(f"    {r.setting:>16s} {v.verdict:>11s} {v.amplitude * 1e3:10.6f} {fmt_err(r.amp_err)} {f} "
              f"{fmt_err(r.freq_err)} {r.evals:8d} {r.steps:7d} {r.wall:8.3f} {r.ratio:9.2f}{tag}")
    if chosen is None:
        print(f"    no setting within {AMPLITUDE_TOL:.1%} of the reference amplitude")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="s1002_uic60_wheelset")
    ap.add_argument("--t-end", type=float, default=10.0, help="simulated time of every run, s (default 10)")
    ap.add_argument("--repeats", type=int, default=3, help="native runs per setting, best wall taken (default 3)")
    ap.add_argument("--flange-speeds", type=float, nargs="*", default=list(FLANGE_SPEEDS),
                    help="speeds of the native ladder on the flange, m/s (default 65 70)")
    ap.add_argument("--exudyn-ref-step", type=float, default=EXUDYN_REF_STEP, help="Exudyn reference step, s")
    ap.add_argument("--no-exudyn", action="store_true", help="native model only")
    ap.add_argument("--quick", action="store_true",
                    help="4 s runs, 0.8 s windows, two ladder steps, one repeat, Exudyn reference 5e-4 s (smoke test)")
    args = ap.parse_args(argv)
    rtols, steps = NATIVE_RTOLS, EXUDYN_STEPS
    if args.quick:
        args.t_end = min(args.t_end, 4.0)
        args.repeats = 1
        args.exudyn_ref_step = max(args.exudyn_ref_step, 5e-4)
        rtols, steps = (1e-3, 1e-6), (2e-3, 1e-3)
    t_end, window = args.t_end, args.t_end / 5.0
    wall0 = time.perf_counter()

    case = load_case(args.case)
    forces = contact_forces_of(case)
    model = wheelset_model(case, forces)
    log(f"(a) warm-up and bisection on [{V_BRACKET[0]:g}, {V_BRACKET[1]:g}] m/s, {t_end:g} s runs")
    bis_sim = make_simulator(case, "native", BISECTION_RTOL)
    t0 = time.perf_counter()
    bis_sim.simulate(V_BRACKET[0], Y0, 0.1)
    warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    nl = nonlinear_critical_speed_bisection(bis_sim, *V_BRACKET, Y0, t_end, window=window, max_speeds=MAX_SPEEDS,
                                            progress=lambda line: log("    " + line))
    bis_wall = time.perf_counter() - t0
    if nl.speed is None:
        raise SystemExit(f"bisection gave no speed: status {nl.status}")
    V = SPEED_FACTOR * nl.speed

    log(f"(b) native ladder at {V:.4f} m/s")
    n_ref, n_runs = native_ladder(model, V, t_end, window, rtols, args.repeats)
    n_chosen = loosest_passing(n_runs)

    exu = None
    if not args.no_exudyn:
        import exudyn

        log(f"(c) Exudyn ladder at {V:.4f} m/s (reference step {args.exudyn_ref_step:g} s)")
        sym = symbolic_status(case, forces, V)
        e_ref, e_runs = exudyn_ladder(case, forces, V, t_end, window, steps, args.exudyn_ref_step)
        exu = (e_ref, e_runs, loosest_passing(e_runs), sym, exudyn.__version__)

    flange = []
    for Vf in args.flange_speeds:
        log(f"(e) native ladder at {Vf:g} m/s")
        ref, runs = native_ladder(model, Vf, t_end, window, rtols, args.repeats)
        flange.append((Vf, ref, runs, loosest_passing(runs)))

    # ------------------------------------------------------------------ report
    import numba

    print(f"railhunt nonlinear hunting benchmark, case {case.name}; {forces!r}; "
          f"numba {numba.__version__}, numpy {np.__version__}"
          + (f", exudyn {exu[4]}" if exu else "")
          + f", Python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} CPUs, "
          f"threads {os.environ['NUMBA_NUM_THREADS']} (numba) / {os.environ['OMP_NUM_THREADS']} (BLAS)")
    print(f"runs of {t_end:g} s from y0 = {Y0 * 1e3:g} mm at rest, amplitude = max |y| over the last {window:g} s "
          f"(railcore.nonlinear_speed.classify), output every {OUTPUT * 1e3:g} ms; "
          f"accepted: amplitude within {AMPLITUDE_TOL:.1%} of the model's own reference")
    print()
    print(f"(a) nonlinear critical speed, bisection on [{V_BRACKET[0]:g}, {V_BRACKET[1]:g}] m/s, native compiled "
          f"rtol {BISECTION_RTOL:g}, <= {MAX_SPEEDS} runs")
    print(f"    warm-up run (first call of the numba kernel: cache load or compile): {warm:.2f} s")
    runs_desc = ", ".join(f"{v.speed:.4f} {'H' if v.hunting else 'S'}" for v in nl.verdicts)
    print(f"    runs (H hunting, S stable): {runs_desc}")
    print(f"    V_nl = {nl.speed:.4f} m/s, bracket {nl.bracket[0]:.4f} .. {nl.bracket[1]:.4f} m/s, status {nl.status}, "
          f"{nl.n_simulations} runs in {bis_wall:.2f} s wall "
          f"({'PASS' if bis_wall < TARGET_BISECTION_S else 'MISS'}, target < {TARGET_BISECTION_S:g} s)")
    print()
    print_ladder(f"(b) native, compiled RK45 with breakpoint restarts, atol = rtol * {ATOL_PER_RTOL:g}, at V = {V:.4f} m/s "
                 f"({SPEED_FACTOR:g} V_nl); wall = best of {args.repeats}", n_ref, n_runs, n_chosen)
    print()
    if exu:
        e_ref, e_runs, e_chosen, sym, _ = exu
        print_ladder(f"(c) Exudyn generalized-alpha (rho_inf 0.8), Python user function, elastic contact "
                     f"(ContactSettings() defaults), at V = {V:.4f} m/s; one run per step", e_ref, e_runs, e_chosen)
        print(f"    {'symbolic':>16s} {'-':>11s}  " + (f"not available for tabulated profile contact: {sym}" if sym
                                                    else "available (not timed here)"))
        if not (e_ref.failed or n_ref.failed):
            da = e_ref.verdict.amplitude / n_ref.verdict.amplitude - 1.0
            df = e_ref.verdict.frequency / n_ref.verdict.frequency - 1.0
            print(f"    Exudyn reference vs native reference: amplitude {e_ref.verdict.amplitude * 1e3:.5f} vs "
                  f"{n_ref.verdict.amplitude * 1e3:.5f} mm ({da:+.2%}), frequency {e_ref.verdict.frequency:.4f} vs "
                  f"{n_ref.verdict.frequency:.4f} Hz ({df:+.2%})")
        print()
    kin = model.kinematics
    print("(d) contact: jumps of the contact table (left wheel, y > 0; the right wheel mirrors them at -y)")
    for j in sorted((j for j in kin.table.jumps if j.side > 0), key=lambda j: j.y):
        print(f"    y = {j.y * 1e3:+8.4f} mm: delta {np.degrees(j.before.delta):6.2f} -> {np.degrees(j.after.delta):6.2f} deg, "
              f"r {j.before.r * 1e3:.3f} -> {j.after.r * 1e3:.3f} mm")
    print(f"    per reference run (delta: largest contact angle of the two wheels; flange: delta > {FLANGE_DELTA_DEG:g} deg):")
    refs = [n_ref] + ([exu[0]] if exu else []) + [f[1] for f in flange]
    for r in refs:
        print(contact_line(kin, r, window))
    print()
    for Vf, ref, runs, chosen in flange:
        print_ladder(f"(e) native on the flange, V = {Vf:g} m/s ({Vf / nl.speed:.3f} V_nl); wall = best of {args.repeats}",
                     ref, runs, chosen)
        print()

    print(f"(f) summary (wall per {t_end:g} s simulated, one core)")
    print(f"    {'model':28s} {'V (m/s)':>8s} {'setting':>16s} {'amp err':>9s} {'wall s':>8s} {'sim/wall':>9s}")
    rows = [("native compiled RK45", n_chosen, n_ref)]
    if exu:
        rows.append(("Exudyn gen.-alpha [python]", exu[2], exu[0]))
    rows += [("native compiled RK45", c, ref) for Vf, ref, runs, c in flange]
    for name, c, ref in rows:
        if c is None:
            reason = ref.message if ref.failed else f"no setting within {AMPLITUDE_TOL:.1%}"
            print(f"    {name:28s} {ref.V:8.3f} {'-':>16s}  {reason}")
        else:
            print(f"    {name:28s} {c.V:8.3f} {c.setting:>16s} {fmt_err(c.amp_err)} {c.wall:8.3f} {c.ratio:9.2f}")
    for name, ref in [("native reference", n_ref)] + ([("Exudyn reference", exu[0])] if exu else []):
        print(f"    {name:28s} {ref.V:8.3f} {ref.setting:>16s} {'(ref)':>9s} {ref.wall:8.3f} {ref.ratio:9.2f}")
    print(f"    bisection V_nl = {nl.speed:.4f} m/s: {bis_wall:.2f} s wall for {nl.n_simulations} runs of {t_end:g} s "
          f"({'PASS' if bis_wall < TARGET_BISECTION_S else 'MISS'}, target < {TARGET_BISECTION_S:g} s)")
    if n_chosen is not None:
        print(f"    native at {SPEED_FACTOR:g} V_nl, {n_chosen.setting}: {n_chosen.ratio:.1f} x faster than real time "
              f"({'PASS' if n_chosen.ratio >= TARGET_RATIO else 'MISS'}, target >= {TARGET_RATIO:g} x)")
    if exu and exu[2] is not None and n_chosen is not None:
        print(f"    native / Exudyn speed at equal accuracy (amplitude within {AMPLITUDE_TOL:.1%} of each own reference): "
              f"{exu[2].wall / n_chosen.wall:.0f} x ({n_chosen.setting} vs {exu[2].setting})")
    print()
    print(f"total benchmark wall time {time.perf_counter() - wall0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
