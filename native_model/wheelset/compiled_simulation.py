"""Time integration of the compiled wheelset: Dormand-Prince 5(4) that stops at every breakpoint.

The equations of motion on tabulated profiles are analytic only between breakpoints in y: the
contact jumps, where the contact point and angle themselves jump, and the corners of the flange
law (the spline nodes between them are C2 joins, not breakpoints). An embedded Runge-Kutta step that
straddles one sees a non-smooth right-hand side, its error estimate fails, and the step size
collapses at every crossing: SciPy's RK45 and DOP853 need ~10^5 evaluations for 10 s of S1002
hunting. Here each region between breakpoints keeps its own (analytic) polynomials; a step that
leaves the region is accepted up to the crossing, located on the step's dense output (sampled, so
that a step whose ends are inside but which grazes a breakpoint is caught, then bisected), whose
state it takes there (``crossing="dense"``, the default, as the vehicle's integrator), or is cut
back to the crossing and redone (``crossing="redo"``, its exact twin: the standard treatment of a
switching surface, Hairer, Norsett & Wanner, "Solving ODEs I", 2nd ed., sec. II.6 "Dense output,
discontinuities"); the integration goes on with the next region's polynomials. The
Dormand-Prince step itself is shared with the vehicle's integrator (the small kernels of
:mod:`native_model.wheelset.compiled_kernels` that both loops call). The method is SciPy's RK45
(its tableau, error norm and step-size control, read from ``scipy.integrate.RK45``; PI step-size
control as Hairer's DOPRI5, no growth right after a rejection), compiled with the kernel of
:mod:`native_model.wheelset.compiled_dynamics` (both in :mod:`native_model.wheelset.compiled_kernels`).
A stop at |y| = y_stop is located on the dense output too.

The speed may ramp linearly, V(t) = V_0 + rate t (the ramp method of the nonlinear critical
speed), entering the equations at every stage, as in the reference path.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import RK45

from native_model.wheelset.compiled_dynamics import CompiledWheelset
from native_model.wheelset.compiled_kernels import (CHUNK_END, CONTROL, CROSSINGS, DEFAULT_CROSSING, DONE, LEFT_TABLE,
                                                     NOT_FINITE, STEP_COLLAPSE, STOPPED, _integrate)
from native_model.wheelset.time_grid import output_grid

_C = np.ascontiguousarray(RK45.C, dtype=float)
_A = np.ascontiguousarray(RK45.A, dtype=float)
_B = np.ascontiguousarray(RK45.B, dtype=float)
_E = np.ascontiguousarray(RK45.E, dtype=float)
_P = np.ascontiguousarray(RK45.P, dtype=float)


def crossing_code(crossing: str) -> int:
    """The integrators' kernel code of a crossing treatment (its index in :data:`CROSSINGS`), shared
    by the wheelset's and the vehicle's.

    Raises
    ------
    ValueError
        A treatment not among :data:`CROSSINGS`.
    """
    if crossing not in CROSSINGS:
        raise ValueError(f"crossing must be one of {', '.join(map(repr, CROSSINGS))}, got {crossing!r}")
    return CROSSINGS.index(crossing)


def integrate(cw: CompiledWheelset, state0, t_end: float, *, V0: float, rate: float = 0.0,
              output_period: float = 1e-3, rtol: float = 1e-8, atol: float = 1e-11,
              y_stop: float | None = None, progress=None, chunk_steps: int = 2000,
              crossing: str = DEFAULT_CROSSING):
    """Integrate the compiled wheelset from ``state0`` = (q, q_dot) over [0, t_end].

    Parameters
    ----------
    cw : CompiledWheelset
    state0 : array_like (6,)
        (x, y, psi) in m, m, rad and their rates.
    t_end : float
        End time, s.
    V0, rate : float
        Speed V(t) = V0 + rate t, m/s and m/s^2.
    output_period : float
        Spacing of the output grid, s.
    rtol, atol : float
        Error tolerances of the 5(4) pair (SciPy's RMS norm; atol in m, rad, m/s, rad/s).
    y_stop : float, optional
        Stop when |y| reaches it, m (located on the dense output; the output grid ends there).
    progress : callable, optional
        Called with the fraction of t_end done after every ``chunk_steps`` accepted steps.
    crossing : {"dense", "redo"}
        A step across a breakpoint (docs/compiled_dynamics.md, "Integrating across contact jumps"):
        ``"dense"`` accepts it up to the crossing, located on its dense output, and takes the state
        there from it (the vehicle integrator's default); ``"redo"``, its exact twin, cuts the step
        back to the crossing and redoes it (one step more per crossing).

    Returns
    -------
    t : ndarray (n,)
    states : ndarray (n, 6)
        On the output grid, up to where the run ended.
    code : int
        DONE, STOPPED (|y| reached y_stop) or a failure: STEP_COLLAPSE, NOT_FINITE, LEFT_TABLE.
    t_final : float
        Where the run ended, s.
    final_state : ndarray (6,)
    stats : dict
        Evaluations, accepted and rejected steps, breakpoint crossings, steps cut back to a
        crossing (none with ``"dense"``), the crossing treatment, wall and CPU time.
    """
    code_crossing = crossing_code(crossing)
    state = np.array(state0, dtype=float)
    if state.shape != (6,) or not np.all(np.isfinite(state)):
        raise ValueError(f"state0 must be 6 finite numbers (x, y, psi and rates), got {state0!r}")
    if not (t_end > 0.0 and output_period > 0.0 and chunk_steps >= 1):
        raise ValueError(f"t_end, output_period and chunk_steps must be positive, got {t_end!r}, "
                         f"{output_period!r}, {chunk_steps!r}")
    t_out = output_grid(t_end, output_period)
    out = np.empty((t_out.size, 6))
    cw._check_range(state[1])
    region = cw.region(state[1])
    lo, hi = cw.y_range
    counters = np.zeros(5, dtype=np.int64)
    carry = np.zeros(11)  # error norm, load guesses, rejected, f at the state and whether it is set
    carry[0], carry[1], carry[2] = 1e-4, 0.5 * cw.params[4], 0.5 * cw.params[4]
    t, h, n_done = 0.0, min(1e-4, t_end), 0
    wall, cpu = time.perf_counter(), time.process_time()
    while True:
        code, t, h, region, n_done = _integrate(
            state, t, float(t_end), h, region, float(V0), float(rate), float(rtol), float(atol), t_out, out,
            n_done, -1.0 if y_stop is None else float(y_stop), chunk_steps, cw.breakpoints, lo, hi,
            cw.reg_interval, cw.reg_flange, cw.edges, cw.origin, cw.coef, cw.params, _A, _B, _C, _E, _P, counters,
            carry, CONTROL, code_crossing)
        if progress is not None:
            progress(min(t / t_end, 1.0))
        if code != CHUNK_END:
            break
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    stats = {"method": "RK45 with breakpoint restarts (compiled)", "rtol": rtol, "atol": atol, "crossing": crossing,
             "nfev": int(counters[0]), "accepted_steps": int(counters[1]), "rejected_steps": int(counters[2]),
             "breakpoint_crossings": int(counters[3]), "cut_backs": int(counters[4]), "wall_time_s": wall,
             "cpu_time_s": cpu}
    return t_out[:n_done], out[:n_done], int(code), float(t), state, stats


__all__ = ["CHUNK_END", "CROSSINGS", "DONE", "LEFT_TABLE", "NOT_FINITE", "STEP_COLLAPSE", "STOPPED", "crossing_code",
           "integrate"]
