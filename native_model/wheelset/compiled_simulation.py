"""Time integration of the compiled wheelset: Dormand-Prince 5(4) that stops at every breakpoint.

The equations of motion on tabulated profiles are analytic only between breakpoints in y (the
spline nodes, where a derivative of the contact functions jumps; the contact jumps, where the
contact point and angle themselves jump; the flange corners). An embedded Runge-Kutta step that
straddles one sees a non-smooth right-hand side, its error estimate fails, and the step size
collapses at every crossing: SciPy's RK45 and DOP853 need ~10^5 evaluations for 10 s of S1002
hunting. Here each region between breakpoints keeps its own (analytic) polynomials; a step that
leaves the region is cut back to the crossing, located on the step's dense output, and the
integration goes on with the next region's polynomials: the standard treatment of a switching
surface (Hairer, Norsett & Wanner, "Solving ODEs I", 2nd ed., sec. II.6 "Dense output,
discontinuities"). The method is SciPy's RK45 (its tableau, error norm and step-size control, read
from ``scipy.integrate.RK45``), compiled with the kernel of
:mod:`native_model.wheelset.compiled_dynamics`.

The speed may ramp linearly, V(t) = V_0 + rate t (the ramp method of the nonlinear critical
speed), entering the equations at every stage, as in the reference path.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.integrate import RK45

from native_model.wheelset.compiled_dynamics import CompiledWheelset, _jit, _rhs

_C = np.ascontiguousarray(RK45.C, dtype=float)
_A = np.ascontiguousarray(RK45.A, dtype=float)
_B = np.ascontiguousarray(RK45.B, dtype=float)
_E = np.ascontiguousarray(RK45.E, dtype=float)
_P = np.ascontiguousarray(RK45.P, dtype=float)

#: kernel return codes
DONE, STOPPED, STEP_COLLAPSE, NOT_FINITE, LEFT_TABLE, CHUNK_END = 0, 1, -1, -2, -3, 2

_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_BETA = 0.04
_EXPO = 0.2 - 0.75 * _BETA


@_jit
def _stages(t, s, h, V0, rate, region, ri, rf, edges, origin, coef, prm, guess, K, A, C):
    """Stages 2..6 of one step from K[0] = f(t, s) (K[6] is left for f at the end)."""
    n = s.size
    tmp = np.empty(n)
    for st in range(1, 6):
        ys = s.copy()
        for j in range(st):
            a = A[st, j]
            if a != 0.0:
                for i in range(n):
                    ys[i] += h * a * K[j, i]
        _rhs(ys, V0 + rate * (t + C[st] * h), region, ri, rf, edges, origin, coef, prm, guess, tmp)
        K[st] = tmp


@_jit
def _dense(s_old, Q, x, h, out):
    """Dense output y(t + x h) = s_old + h Q [x, x^2, x^3, x^4]."""
    p1, p2, p3, p4 = x, x * x, x * x * x, x * x * x * x
    for i in range(s_old.size):
        out[i] = s_old[i] + h * (Q[i, 0] * p1 + Q[i, 1] * p2 + Q[i, 2] * p3 + Q[i, 3] * p4)


@_jit
def _crossing(s_old, Q, h, b):
    """First x in (0, 1] with y(x) = b on the dense output, by bisection (y(0) - b, y(1) - b of
    opposite signs); 60 halvings: to rounding."""
    lo, hi = 0.0, 1.0
    tmp = np.empty(s_old.size)
    f_lo = s_old[1] - b
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        _dense(s_old, Q, mid, h, tmp)
        f_mid = tmp[1] - b
        if (f_mid > 0.0) == (f_lo > 0.0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return hi


@_jit
def _integrate(state, t, t_end, h, region, V0, rate, rtol, atol, t_out, out, n_done, y_stop,
               max_steps, brk, y_lo, y_hi, ri, rf, edges, origin, coef, prm, A, B, C, E, P, counters):
    """Advance ``state`` (in place) from t towards t_end, at most ``max_steps`` accepted steps.

    Writes the dense output at the times ``t_out[n_done:]`` into ``out`` (n_out x 6). Returns
    (code, t, h, region, n_done). ``counters`` accumulates [evaluations, accepted, rejected,
    breakpoint crossings].
    """
    n = state.size
    K = np.empty((7, n))
    f0 = np.empty(n)
    s_new = np.empty(n)
    Q = np.empty((n, 4))
    tmp = np.empty(n)
    n_brk = brk.size
    guess = np.full(2, 0.5 * prm[4])  # normal loads: each evaluation starts from the last one's
    _rhs(state, V0 + rate * t, region, ri, rf, edges, origin, coef, prm, guess, f0)
    counters[0] += 1
    steps = 0
    err_old = 1e-4
    landing = False  # the current h was cut to reach a breakpoint
    target = 0
    while t < t_end:
        if steps >= max_steps:
            return CHUNK_END, t, h, region, n_done
        h_min = 10.0 * (np.nextafter(t, np.inf) - t)
        if h < h_min:
            return STEP_COLLAPSE, t, h, region, n_done
        if t + h > t_end:
            h = t_end - t
        # one trial step
        K[0] = f0
        _stages(t, state, h, V0, rate, region, ri, rf, edges, origin, coef, prm, guess, K, A, C)
        for i in range(n):
            acc = 0.0
            for j in range(6):
                acc += B[j] * K[j, i]
            s_new[i] = state[i] + h * acc
        _rhs(s_new, V0 + rate * (t + h), region, ri, rf, edges, origin, coef, prm, guess, tmp)
        K[6] = tmp
        counters[0] += 6
        norm = 0.0
        for i in range(n):
            acc = 0.0
            for j in range(7):
                acc += E[j] * K[j, i]
            sc = atol + rtol * max(abs(state[i]), abs(s_new[i]))
            norm += (h * acc / sc) ** 2
        norm = math.sqrt(norm / n)
        if not math.isfinite(norm):
            h *= _MIN_FACTOR
            counters[2] += 1
            landing = False
            if not np.all(np.isfinite(state)):
                return NOT_FINITE, t, h, region, n_done
            continue
        if norm > 1.0:
            h *= max(_MIN_FACTOR, _SAFETY * norm ** -_EXPO)
            counters[2] += 1
            landing = False
            continue
        # accepted by the error test: does it leave the region?
        for i in range(n):
            for k in range(4):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * P[j, k]
                Q[i, k] = acc
        y_new = s_new[1]
        switch = 0
        if landing:
            switch = target  # the step cut back to the crossing: switch, whatever the rounding
        else:
            lo = brk[region - 1] if region > 0 else -np.inf
            hi = brk[region] if region < n_brk else np.inf
            if y_new > hi or y_new < lo:
                b = hi if y_new > hi else lo
                direction = 1 if y_new > hi else -1
                if (state[1] - b) * (y_new - b) < 0.0:
                    x = _crossing(state, Q, h, b)
                    if x < 1.0 - 1e-12:
                        h = x * h  # redo the step up to the crossing on this region's polynomials
                        landing = True
                        target = direction
                        counters[2] += 1
                        continue
                switch = direction  # ends on the boundary, or started a rounding beyond it
        landing = False
        # output, stop event and table range on the accepted step
        t_new = t + h
        while n_done < t_out.size and t_out[n_done] <= t_new:
            _dense(state, Q, (t_out[n_done] - t) / h, h, tmp)
            out[n_done] = tmp
            n_done += 1
        for i in range(n):
            state[i] = s_new[i]
        t = t_new
        steps += 1
        counters[1] += 1
        if y_stop > 0.0 and abs(y_new) >= y_stop:
            return STOPPED, t, h, region, n_done
        if y_new < y_lo or y_new > y_hi:
            return LEFT_TABLE, t, h, region, n_done
        if switch != 0:
            region += switch
            counters[3] += 1
            _rhs(state, V0 + rate * t, region, ri, rf, edges, origin, coef, prm, guess, f0)  # the new polynomials
            counters[0] += 1
        else:
            f0[:] = K[6]  # first same as last
        # PI control (Hairer & Wanner's DOPRI5, beta = 0.04): damps the step-size oscillation
        # where stability, not accuracy, limits the step (the creep modes, ~ -f/(m V))
        if norm == 0.0:
            factor = _MAX_FACTOR
        else:
            factor = min(_MAX_FACTOR, max(_MIN_FACTOR, _SAFETY * norm ** -_EXPO * err_old ** _BETA))
        err_old = max(norm, 1e-4)
        h *= factor
    return DONE, t, h, region, n_done



def integrate(cw: CompiledWheelset, state0, t_end: float, *, V0: float, rate: float = 0.0,
              output_period: float = 1e-3, rtol: float = 1e-8, atol: float = 1e-11,
              y_stop: float | None = None, progress=None, chunk_steps: int = 2000):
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
        Stop when |y| reaches it, m.
    progress : callable, optional
        Called with the fraction of t_end done after every ``chunk_steps`` accepted steps.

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
        Evaluations, accepted and rejected steps, breakpoint crossings, wall time.
    """
    state = np.array(state0, dtype=float)
    if state.shape != (6,) or not np.all(np.isfinite(state)):
        raise ValueError(f"state0 must be 6 finite numbers (x, y, psi and rates), got {state0!r}")
    t_out = np.arange(0.0, t_end + 0.5 * output_period, output_period)
    t_out = t_out[t_out <= t_end]
    out = np.empty((t_out.size, 6))
    cw._check_range(state[1])
    region = cw.region(state[1])
    lo, hi = cw.y_range
    counters = np.zeros(4, dtype=np.int64)
    t, h, n_done = 0.0, min(1e-4, t_end), 0
    wall = time.perf_counter()
    while True:
        code, t, h, region, n_done = _integrate(
            state, t, float(t_end), h, region, float(V0), float(rate), float(rtol), float(atol), t_out, out,
            n_done, -1.0 if y_stop is None else float(y_stop), chunk_steps, cw.breakpoints, lo, hi,
            cw.reg_interval, cw.reg_flange, cw.edges, cw.origin, cw.coef, cw.params, _A, _B, _C, _E, _P, counters)
        if progress is not None:
            progress(min(t / t_end, 1.0))
        if code != CHUNK_END:
            break
    wall = time.perf_counter() - wall
    stats = {"method": "RK45 with breakpoint restarts (compiled)", "rtol": rtol, "atol": atol,
             "nfev": int(counters[0]), "accepted_steps": int(counters[1]), "rejected_steps": int(counters[2]),
             "breakpoint_crossings": int(counters[3]), "wall_time_s": wall}
    return t_out[:n_done], out[:n_done], int(code), float(t), state, stats
