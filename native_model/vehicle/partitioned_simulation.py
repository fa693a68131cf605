"""Partitioned (multirate) time simulation of a trainset: one adaptive DOPRI5 per car, coupled over macro steps.

The monolithic compiled run (:func:`native_model.vehicle.compiled_simulation.simulate_compiled`)
advances the whole trainset with one integrator, so every wheelset's crossing of a contact jump
ends a step of all cars. Here each car (its wheelsets, bogies, carbody and dashpot states) is its
own compiled sub-model (:func:`car_models`) advanced by its own DOPRI5 with its own steps,
crossings and error norm (the monolithic ``error_norm="car"`` norm of that car): the compiled
integrator :func:`~native_model.vehicle.compiled_kernels._vintegrate` itself, given the coupler
rows whose preloads it sets at every evaluation's time
(:func:`~native_model.vehicle.compiled_kernels._hold_couplers`).

Coupling (Jacobi over macro steps [T0, T0 + H]). A coupler element between carbodies i (lower)
and j (upper) is law (A1), f_i = f_0 - k o (u_i - u_j) - c o (u_i' - u_j'), f_j = -f_i. In car i's
sub-model it is the same element with its upper end on the moving frame (u = u' = 0; the kernel's
law, unchanged) and the preload

    p_i(t) = f_0 + k o u_j(t) + c o u_j'(t),                                      (P1)

in car j's the element turned round (lower j, preload -f_0 + k o u_i + c o u_i'): car i's own
motion acts through the element at every stage, only the neighbour's point motion is given. Over
the macro step p_i is the cubic in t - T0 through (P1) at T0 + (0, 1/3, 2/3, 1) H          (P2)
at the neighbour's predicted states: the cubic Hermite of its [q; q'; s] through its states and
rates at T0 - H and T0, extrapolated to [T0, T0 + H] (second-order Taylor in the first macro
step)                                                                                      (P3)
so the held force's error is the extrapolation's, O(H^4) per macro step. The cars' integrators
are not stopped at the boundaries: a car's step that crosses T0 + H is taken whole on the held
cubic (continued past T0 + H, at most H: the step is cut only there), the car's state and rate
at T0 + H are its dense output's there, and it goes on from the step's end with its own step size
and first-same-as-last evaluation on the next macro step's cubic, whose value at T0 + H is the
last one's there                                                                           (P4)
(so no landing steps and no restarts: a car's evaluations are the lone car's). With
``iterations`` >= 1 the macro step is redone with the neighbours' dense output of the previous
pass at the nodes (waveform relaxation). The neighbour's point motion u, u' is the kernel's (the
floating pose and ``_point_motion`` of :mod:`~native_model.vehicle.compiled_kernels`).

Macro step. The held neighbour lags the coupled carbody modes: :func:`coupling_rate` is omega_c
(the largest sqrt(lambda(M^-1 K)) of the couplers' 6 x 6 stiffness on a carbody, doubled for the
relative mode of two equal cars) and the damping rate lambda(M^-1 C) alike; the macro step is at
most ``h_factor`` / max(omega_c, rate_c) (default 0.15, and 5 ms: a crossing step reaches 2 H past
the last boundary's data, the 0.3 / omega_c of the landing scheme before), where the coupling's
error was measured at or below the monolithic run's own at rtol 1e-6 (``docs/trainsets.md``,
"Partitioned time simulation"); a longer one is refused.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numba
import numpy as np

from native_model.vehicle.compiled_kernels import (CHUNK_END, DONE, _floating_motion_into, _hold_couplers, _n_dof,
                                                   _point_motion, _spring_damper_force_into, _vintegrate, _vrhs)
from native_model.vehicle.compiled_simulation import (CONTROL, _A, _B, _C, _E, _P, compiled, integrator_codes,
                                                     start_loads)
from native_model.denoc._spatial import skew
from native_model.vehicle.model import VehicleModel
from native_model.vehicle.response import full_state
from railcore.modal_energy import car_of


@dataclass
class _Car:
    """One car's sub-model and its integrator's state between macro steps."""

    name: str
    model: VehicleModel
    index: np.ndarray  # its components in the trainset's state [q; q'; s]
    rows: list  # (row of ef, base preload (3), k (3), c (3), neighbour car, neighbour body, neighbour arm (3))


def car_models(model: VehicleModel) -> list[_Car]:
    """Each car of the trainset ``model`` as its own model, the couplers turned into frame-held elements (P1).

    Raises
    ------
    ValueError
        A yaw damper between two cars (its dashpot state would belong to both), or a single vehicle.
    """
    names = []
    for p in model.parts:
        c = car_of(p.body.name)
        if c not in names:
            names.append(c)
    if len(names) < 1 or names == [""]:
        raise ValueError(f"{model.name}: partitioned simulation needs a trainset (bodies 'c<i>.<body>')")
    for d in model.dampers:
        if d.upper is not None and car_of(d.upper) != car_of(d.lower):
            raise ValueError(f"{model.name}: yaw damper {d.name!r} joins two cars; the partitioned run keeps each "
                             f"dashpot state in one car (c_yd = 0 between cars, or the monolithic engine)")
    sl = model.slices()
    n = model.n_dof
    cars = []
    for c in names:
        bodies = tuple(b for b in model.assembly.bodies if car_of(b.name) == c)
        parts = tuple(p for p in model.parts if car_of(p.body.name) == c)
        own = [e for e in model.elements if car_of(e.lower) == c and (e.upper is None or car_of(e.upper) == c)]
        cross = []  # (element as car c's, neighbour body, neighbour arm)
        for e in model.elements:
            if e.upper is None or car_of(e.upper) == car_of(e.lower):
                continue
            if model.part(e.lower).body.kind != "carbody" or model.part(e.upper).body.kind != "carbody":
                raise ValueError(f"{model.name}: element {e.name!r} joins two cars other than at their carbodies; "
                                 f"the partitioned run couples carbodies only")
            if car_of(e.lower) == c:
                cross.append((replace(e, upper=None, arm_upper=np.zeros(3)), e.upper, e.arm_upper))
            elif car_of(e.upper) == c:
                cross.append((replace(e, lower=e.upper, arm_lower=e.arm_upper, upper=None, arm_upper=np.zeros(3),
                                      preload=-np.asarray(e.preload, float)), e.lower, e.arm_lower))
        dampers = tuple(d for d in model.dampers if car_of(d.lower) == c)
        elements = tuple(own) + tuple(e for e, _, _ in cross)
        asm = replace(model.assembly, bodies=bodies, elements=elements, dampers=dampers)
        sub = VehicleModel(name=f"{model.name}.{c}", assembly=asm, parts=parts, elements=elements,
                           forces=model.forces, speed=model.speed, g=model.g)
        q = np.concatenate([np.arange(sl[b.name].start, sl[b.name].stop) for b in bodies])
        di = np.array([i for i, d in enumerate(model.dampers) if car_of(d.lower) == c], np.int64)
        index = np.concatenate([q, n + q, 2 * n + di]).astype(np.int64)
        rows = [(len(own) + r, np.asarray(e.preload, float).copy(), np.asarray(e.k, float), np.asarray(e.c, float),
                 names.index(car_of(nb)), nb, np.ascontiguousarray(arm, dtype=float))
                for r, (e, nb, arm) in enumerate(cross)]
        cars.append(_Car(c, sub, index, rows))
    for car in cars:  # the neighbour's body as an index of its own sub-model
        car.rows = [(r, f0, k, cc, nc, cars[nc].model.index(nb), arm) for r, f0, k, cc, nc, nb, arm in car.rows]
    return cars


def _point_stiffness(arm, k):
    """The 6 x 6 stiffness [moment; force] over [rotation; translation] of a spring k (3, per
    axis) at body arm ``arm`` (m): G^T diag(k) G with G = [-skew(arm), I] (small motions)."""
    G = np.hstack([-skew(arm), np.eye(3)])
    return G.T @ np.diag(k) @ G


def coupling_rate(model: VehicleModel) -> tuple[float, float]:
    """(omega_c rad/s, rate_c 1/s): the fastest carbody-coupler frequency and damping rate of the
    trainset's inter-car elements, sqrt(lambda_max(M^-1 K)) and lambda_max(M^-1 C), each car's
    carbody mass matrix M (6 x 6: inertia about the CG, mass) and the couplers' stiffness K and
    damping C on it, doubled for the relative mode of two equal neighbours (the reduced mass)."""
    K, C, M = {}, {}, {}
    for p in model.parts:
        if p.body.kind == "carbody":
            M[p.body.name] = np.diag([*p.body.inertia, p.body.mass, p.body.mass, p.body.mass])
    for e in model.elements:
        if e.upper is None or car_of(e.upper) == car_of(e.lower):
            continue
        for b, arm in ((e.lower, e.arm_lower), (e.upper, e.arm_upper)):
            K[b] = K.get(b, 0.0) + _point_stiffness(np.asarray(arm, float), np.asarray(e.k, float))
            C[b] = C.get(b, 0.0) + _point_stiffness(np.asarray(arm, float), np.asarray(e.c, float))
    omega = rate = 0.0
    for b in K:
        Minv = np.linalg.inv(M[b])
        omega = max(omega, float(np.sqrt(2.0 * max(np.linalg.eigvals(Minv @ K[b]).real.max(), 0.0))))
        rate = max(rate, float(2.0 * max(np.linalg.eigvals(Minv @ C[b]).real.max(), 0.0)))
    return omega, rate


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _held_preload(bi, bf, state, b, arm, f0, k, c, out):
    """Eq. (P1) into ``out`` (3): f_0 + k o u + c o u' of the point at body-axes ``arm`` of the
    floating body ``b`` (a carbody) of the compiled model (bi, bf) at ``state`` = [q; q'; ...]:
    law (A1) with the lower end at rest. u, u' (eq. V4) by the kernel's kinematics of a floating
    body (its pose and ``_point_motion``), without the wheelsets' linkage solve."""
    th, thd, E = np.empty(6), np.empty(6), np.empty((3, 3))
    R, om, dc, cd = np.empty((1, 3, 3)), np.empty((1, 3)), np.empty((1, 3)), np.empty((1, 3))
    _floating_motion_into(bi, bf, state, _n_dof(bi), b, th, thd, E, R[0], om[0], dc[0], cd[0])
    r, u, v, rest = np.empty(3), np.empty(3), np.empty(3), np.zeros(3)
    _point_motion(dc, R, om, cd, 0, arm, r, u, v)
    _spring_damper_force_into(f0, k, c, rest, u, rest, v, out)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _held_cubic(bi, bf, path, b, arm, f0, k, c, Vinv, first, out):
    """Eq. (P2) into ``out`` (4 x 3): the monomial coefficients of the cubic through (P1) at the
    neighbour's states ``path`` (4 x n_s) at the nodes (``Vinv`` the inverse of their Vandermonde
    matrix); node 0's value ``first`` (3) instead when finite (the previous macro step's cubic at
    its end: the held force continuous, the integrator's first-same-as-last evaluation still valid)."""
    vals = np.empty((4, 3))
    for j in range(4):
        _held_preload(bi, bf, path[j], b, arm, f0, k, c, vals[j])
    if math.isfinite(first[0]):
        for d in range(3):
            vals[0, d] = first[d]
    for i in range(4):
        for d in range(3):
            acc = 0.0
            for j in range(4):
                acc += Vinv[i, j] * vals[j, d]
            out[i, d] = acc



def simulate_partitioned(model: VehicleModel, V: float, state0, t_end: float, *, rtol: float = 1e-6,
                         atol: float = 1e-9, macro_step: float | None = None, h_factor: float = 0.15,
                         iterations: int = 0, crossing: str = "dense", loads: str = "fast", chunk_steps: int = 500):
    """Run the trainset ``model`` at constant speed V (m/s) from ``state0`` to ``t_end`` (s), one
    DOPRI5 per car coupled over macro steps H (module docstring, eqs. P1-P3).

    Parameters
    ----------
    model : VehicleModel
        A trainset on the compiled path (nominal track; no yaw damper between cars).
    state0 : array_like (2 n_dof,) or (2 n_dof + n_dampers,)
    rtol, atol : float
        Each car's DOPRI5 tolerances (its own RMS norm: the monolithic ``error_norm="car"``).
    macro_step : float, optional
        H, s; at most ``h_factor / max(omega_c, rate_c)`` (:func:`coupling_rate`; default that and
        at most 5 ms; one macro step for a single car); t_end is split into equal macro steps no
        longer than it.
    iterations : int
        Waveform-relaxation passes per macro step after the predictor (0: Jacobi on the extrapolated
        neighbours, eq. P3).

    Returns
    -------
    dict
        ``t`` (macro boundaries, s), ``states`` (n_t x n_s, the trainset's [q; q'; s] order),
        ``stats`` (evaluations, steps, crossings summed over the cars and the passes, H, omega_c,
        wall and CPU time).

    Raises
    ------
    ValueError
        A macro step above the stability bound, or bad arguments.
    RuntimeError
        A car's integrator stopped (non-finite, step collapse, left its table, climbed).
    """
    if not (t_end > 0.0 and h_factor > 0.0 and iterations >= 0):
        raise ValueError(f"t_end, h_factor must be positive and iterations >= 0, got {t_end!r}, {h_factor!r}, "
                         f"{iterations!r}")
    cars = car_models(model)
    omega, rate = coupling_rate(model)
    fast = max(omega, rate)
    h_bound = h_factor / fast if fast > 0.0 else float(t_end)
    if not any(car.rows for car in cars):  # one car: nothing to couple, one macro step, no relaxation
        h_bound = macro_step = float(t_end)
        iterations = 0
    if macro_step is None:
        macro_step = min(5e-3, h_bound)
    elif not (0.0 < macro_step <= h_bound * (1.0 + 1e-12)):
        raise ValueError(f"macro_step {macro_step!r} s is outside (0, {h_bound:.4g}] s: the couplers' fastest mode "
                         f"(omega_c {omega:.4g} rad/s, damping rate {rate:.4g} 1/s) lag the explicitly coupled "
                         f"cars beyond h_factor {h_factor:g} / max(omega_c, rate_c): a shorter macro step or the "
                         f"monolithic engine")
    n_macro = int(np.ceil(t_end / macro_step - 1e-9))
    H = t_end / n_macro
    s_full = full_state(model, state0)
    V0 = float(V)
    runs = []
    for car in cars:
        cv = compiled(car.model)
        crossing_code, solve = integrator_codes(cv, crossing, loads)
        st = np.ascontiguousarray(s_full[car.index])
        runs.append(dict(cv=cv, M=_shared_arrays(cv.arrays, [r["M"] for r in runs]), state=st,
                         regions=cv.regions(st[:car.model.n_dof]), guess=start_loads(cv),
                         carry=np.array([1e-4, 0.0, 0.0]), counters=np.zeros(6, np.int64), f0=np.empty(st.size),
                         h=min(1e-4, H), solve=solve,
                         group=np.zeros(st.size, np.int64), n=car.model.n_dof, T=cv.track_arrays(None),
                         where=np.zeros(1, np.int64)))
    bounds = H * np.arange(n_macro + 1.0)  # the macro boundaries T_k
    # each car's dense output is read at T_k + (1/3, 2/3, 1) H of every macro step (the boundary exact)
    t_nodes = (bounds[:-1, None] + H * np.array([1.0 / 3.0, 2.0 / 3.0, 1.0])).ravel()
    t_nodes[2::3] = bounds[1:]
    for car, run in zip(cars, runs):
        run["rows"] = np.array([r[0] for r in car.rows], np.int64)
        run["hold"] = np.zeros((len(car.rows), 4, 3))
        run["t"], run["t0"], run["n_done"] = 0.0, 0.0, 0
        run["out"], run["dout"] = (np.empty((t_nodes.size, run["state"].size)) for _ in range(2))
    times, states = [0.0], [s_full.copy()]
    wall, cpu = time.perf_counter(), time.process_time()
    macro_calls = 0
    taus = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]) * H
    W = _hermite_weights(taus, H)
    Vinv = np.ascontiguousarray(np.linalg.inv(np.vander(taus, 4, increasing=True)))
    no_first = np.full((max(len(car.rows) for car in cars), 3), np.nan)
    prev = [None] * len(runs)  # each car's (s, f) at the previous macro boundary
    for m in range(n_macro):
        T0, T1 = bounds[m], bounds[m + 1]
        last = m == n_macro - 1
        if m == 0:  # f at the start, the couplers held at the start's motion
            for car, run in zip(cars, runs):
                start = [np.ascontiguousarray(np.tile(r["state"], (4, 1))) for r in runs]
                _fit_hold(car, run, runs, start, Vinv, no_first)
                _hold_couplers(run["M"], run["rows"], run["hold"], 0.0, 0.0)
                _vrhs(run["state"], V0, run["regions"], run["M"], run["guess"], run["solve"], run["f0"], run["T"], 0.0,
                      0.0)
                run["counters"][0] += 1
                run["carry"][2] = 1.0
            cur = [(run["state"].copy(), run["f0"].copy()) for run in runs]
        else:  # each car's state and rate at T0 from its dense output (its integrator ran past T0)
            cur = [(run["out"][3 * m - 1].copy(), run["dout"][3 * m - 1].copy()) for run in runs]
        # every car's motion over [T0, T1] predicted (eq. P3): the cubic Hermite through its last two
        # boundaries, extrapolated; Taylor at the first macro step
        paths = [_extrapolated(pv, cu, run["n"], taus, H, W) for pv, cu, run in zip(prev, cur, runs)]
        saved = [_save(run) for run in runs] if iterations else None
        for it in range(iterations + 1):
            if it:
                for run, sv in zip(runs, saved):
                    _restore(run, sv)
            for car, run in zip(cars, runs):
                # the held cubic over [T0, T1] through (P1) at T0 + (0, 1/3, 2/3, 1) H (P2), its value at T0
                # the previous cubic's (the car's step that crossed T0 had run on it up to past T0)
                first = no_first if m == 0 else _cubic_at(run["hold"], T0 - run["t0"])
                _fit_hold(car, run, runs, paths, Vinv, first)
                run["t0"] = T0
                # the step that crosses T1 is not cut to it (it ends at most H past it), except at the end
                t_stop = T1 if last else min(T1 + H, bounds[-1])
                T = run["T"]
                t, h, n_done = run["t"], run["h"], run["n_done"]
                while True:
                    code, t, h, n_done = _vintegrate(
                        run["state"], t, t_stop, h, run["regions"], V0, 0.0, float(rtol), float(atol), t_nodes,
                        run["out"], n_done, -1.0, -1.0, int(chunk_steps), run["M"], run["solve"], _A, _B, _C, _E, _P,
                        run["counters"], run["carry"], run["guess"], run["f0"], run["where"], T,
                        run["group"], 1, crossing_code, CONTROL, run["rows"], run["hold"], T0, T1, run["dout"])
                    macro_calls += 1
                    if code != CHUNK_END or t >= T1:
                        break
                if code not in (DONE, CHUNK_END):
                    raise RuntimeError(f"{model.name}: car {car.name} stopped at t = {t:.5f} s (kernel code {code})")
                if code == DONE and not last:
                    # the step was cut to H past T1: the next one starts from the controller's step
                    # before the cut, not from the cut's (that bound is not an accuracy limit)
                    h = max(h, run["h"]) if h < 0.5 * run["h"] else h
                run["t"], run["h"], run["n_done"] = t, h, n_done
            if iterations:  # the next pass holds the neighbours' dense output of this one
                paths = [np.ascontiguousarray(np.vstack([cu[0], run["out"][3 * m:3 * m + 3]]))
                         for cu, run in zip(cur, runs)]
        prev = cur
        full = np.empty_like(s_full)
        for car, run in zip(cars, runs):
            full[car.index] = run["state"] if run["t"] == T1 else run["out"][3 * m + 2]
        times.append(T1)
        states.append(full)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    stats = {"engine": "partitioned", "macro_step": H, "n_macro": n_macro, "omega_c": omega, "rate_c": rate,
             "iterations": iterations, "rtol": rtol, "atol": atol,
             "nfev": int(sum(r["counters"][0] for r in runs)),
             "accepted_steps": int(sum(r["counters"][1] for r in runs)),
             "rejected_steps": int(sum(r["counters"][2] for r in runs)),
             "breakpoint_crossings": int(sum(r["counters"][3] for r in runs)),
             "nfev_per_car": [int(r["counters"][0]) for r in runs], "kernel_calls": macro_calls,
             "wall_time_s": wall, "cpu_time_s": cpu}
    return {"t": np.array(times), "states": np.array(states), "stats": stats, "cars": [c.name for c in cars]}


def _shared_arrays(M, others):
    """The packed arrays ``M`` with every read-only one equal to an earlier car's replaced by that
    one (the cars' contact tables, 0.6 MB each on S1002/UIC60, are then held once in the caches,
    as the monolithic packing holds them once for all its wheelsets); the elements (M[7]), whose
    coupler rows each car's run sets, stay its own."""
    out = list(M)
    for i, a in enumerate(M):
        if i == 7:
            continue
        for other in others:
            b = other[i]
            if b.dtype == a.dtype and b.shape == a.shape and np.array_equal(a, b):
                out[i] = b
                break
    return tuple(out)


def _hermite_weights(taus, H):
    """The cubic Hermite weights (4 nodes x [s(T0 - H), H f(T0 - H), s(T0), H f(T0)]) at T0 + ``taus``."""
    th = 1.0 + np.asarray(taus, float) / H  # T0 - H at 0, T0 at 1
    return np.column_stack([2 * th ** 3 - 3 * th ** 2 + 1, th ** 3 - 2 * th ** 2 + th, -2 * th ** 3 + 3 * th ** 2,
                            th ** 3 - th ** 2])


def _extrapolated(prev, cur, n, taus, H, W):
    """A car's states at T0 + ``taus`` (eq. P3; 4 x n_s): the cubic Hermite of [q; q'; s] through its
    (s, f) at T0 - H (``prev``) and T0 (``cur``) (weights ``W``, :func:`_hermite_weights`), or with
    no ``prev`` the Taylor polynomial q + tau q' + tau^2 / 2 q'', q' + tau q''."""
    s1, f1 = cur
    if prev is None:
        tau = taus[:, None]
        x = s1 + tau * f1
        x[:, :n] += 0.5 * tau * tau * f1[n:2 * n]
        return np.ascontiguousarray(x)
    s0, f0 = prev
    return W @ np.vstack([s0, H * f0, s1, H * f1])


def _fit_hold(car, run, runs, paths, Vinv, first):
    """Car ``car``'s held coupler preloads (eq. P1 at the neighbours' states ``paths``, 4 x n_s each,
    at the nodes) as the interpolating cubic in t - T0 into ``run["hold"]`` (n_r x 4 x 3, eq. P2);
    node 0 at ``first`` (n_r x 3) where finite. Sets the rows of ef at T0, as the kernel does."""
    for i, (row, f0, k, c, nc, nb, arm) in enumerate(car.rows):
        M = runs[nc]["M"]
        _held_cubic(M[0], M[1], paths[nc], nb, arm, f0, k, c, Vinv, first[i], run["hold"][i])
        run["M"][7][row, 12:15] = run["hold"][i, 0]


def _cubic_at(hold, tau):
    """The held cubics ``hold`` (n_r x 4 x 3, monomials in t - t0) at t - t0 = ``tau`` (n_r x 3)."""
    return hold[:, 0] + tau * (hold[:, 1] + tau * (hold[:, 2] + tau * hold[:, 3]))


def _save(run):
    """A car's integrator state at the start of a macro step (its evaluation counters run on)."""
    return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in run.items()
            if k not in ("cv", "M", "group", "counters", "T", "out", "dout", "where")}


def _restore(run, saved):
    for k, v in saved.items():
        if isinstance(v, np.ndarray):
            run[k][...] = v
        else:
            run[k] = v


__all__ = ["car_models", "coupling_rate", "simulate_partitioned"]
