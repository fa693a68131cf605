"""Partitioned (multirate) time simulation of a trainset: one adaptive DOPRI5 per car, coupled over macro steps.

The monolithic compiled run (:func:`native_model.vehicle.compiled_simulation.simulate_compiled`)
advances the whole trainset with one integrator, so every wheelset's crossing of a contact jump
ends a step of all cars. Here each car (its wheelsets, bogies, carbody and dashpot states) is its
own compiled sub-model (:func:`car_models`) advanced by its own DOPRI5 with its own steps,
crossings and error norm (the monolithic ``error_norm="car"`` norm of that car): the compiled
integrator :func:`~native_model.vehicle.compiled_kernels._vintegrate` itself, given the coupler
rows whose preloads it sets at every evaluation's time
(:func:`~native_model.vehicle.compiled_kernels._hold_couplers`), and the macro loop below is
compiled too (:func:`~native_model.vehicle.compiled_kernels._vpartitioned`, one call per run).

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

import time
from dataclasses import dataclass, replace

import numpy as np

from numba.typed import List

from native_model.vehicle.compiled_kernels import DONE, _vpartitioned
from native_model.vehicle.compiled_simulation import (CONTROL, _A, _B, _C, _E, _P, compiled, integrator_codes,
                                                     start_loads)
from native_model.denoc._spatial import skew
from native_model.wheelset.compiled_kernels import DEFAULT_CROSSING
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


def simulate_partitioned(model: VehicleModel, V: float, state0, t_end: float, *, rtol: float = 1e-6,
                         atol: float = 1e-9, macro_step: float | None = None, h_factor: float = 0.15,
                         iterations: int = 0, crossing: str = DEFAULT_CROSSING, loads: str = "fast",
                         chunk_steps: int = 500):
    """Run the trainset ``model`` at constant speed V (m/s) from ``state0`` to ``t_end`` (s), one
    DOPRI5 per car coupled over macro steps H (module docstring, eqs. P1-P4).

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
        ``stats`` (evaluations, steps, crossings summed over the cars and the passes, each car's
        evaluations, H, omega_c, the integrator's calls, wall and CPU time).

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
    N = len(cars)
    bounds = H * np.arange(n_macro + 1.0)  # the macro boundaries T_k
    # each car's dense output is read at T_k + (1/3, 2/3, 1) H of every macro step (the boundary exact)
    t_nodes = (bounds[:-1, None] + H * np.array([1.0 / 3.0, 2.0 / 3.0, 1.0])).ravel()
    t_nodes[2::3] = bounds[1:]
    taus = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]) * H
    W = np.ascontiguousarray(_hermite_weights(taus, H))
    Vinv = np.ascontiguousarray(np.linalg.inv(np.vander(taus, 4, increasing=True)))
    lists = {k: List() for k in ("M", "state", "regions", "guess", "f0", "T", "group", "rows", "hold", "out", "dout",
                                 "hist", "path", "index", "saved")}
    solve = np.empty(N, np.int64)
    crossing_code = 0
    packed = []
    for c, car in enumerate(cars):
        cv = compiled(car.model)
        crossing_code, solve[c] = integrator_codes(cv, crossing, loads)
        M = _shared_arrays(cv.arrays, packed)
        packed.append(M)
        st = np.ascontiguousarray(s_full[car.index])
        n_s, n_r = st.size, len(car.rows)
        guess = start_loads(cv)
        for key, value in (("M", M), ("state", st), ("regions", cv.regions(st[:car.model.n_dof])),
                           ("guess", guess), ("f0", np.empty(n_s)), ("T", cv.track_arrays(None)),
                           ("group", np.zeros(n_s, np.int64)), ("rows", np.array([r[0] for r in car.rows], np.int64)),
                           ("hold", np.zeros((n_r, 4, 3))), ("out", np.empty((6, n_s))),
                           ("dout", np.empty((6, n_s))), ("hist", np.zeros((4, n_s))),
                           ("path", np.empty((4, n_s))), ("index", np.ascontiguousarray(car.index, np.int64)),
                           ("saved", np.zeros((6, max(n_s, 12 * n_r, guess.size, 7))))):
            lists[key].append(value)
    rows = [r for car in cars for r in car.rows]
    cpl_start = np.cumsum([0] + [len(car.rows) for car in cars]).astype(np.int64)
    cpl_nc = np.array([r[4] for r in rows], np.int64)
    cpl_nb = np.array([r[5] for r in rows], np.int64)
    cpl_par = np.array([np.concatenate([r[1], r[2], r[3], r[6]]) for r in rows], float).reshape(len(rows), 12)
    full = np.empty((n_macro + 1, s_full.size))
    full[0] = s_full
    carry = np.tile([1e-4, 0.0, 0.0], (N, 1))  # each car's [error norm, last trial rejected, f0 valid]
    counters = np.zeros((N, 6), np.int64)
    ts, hs, t0s, n_done = np.zeros(N), np.full(N, min(1e-4, H)), np.zeros(N), np.zeros(N, np.int64)
    wall, cpu = time.perf_counter(), time.process_time()
    code, which, t, calls = _vpartitioned(
        lists["M"], lists["state"], lists["regions"], lists["guess"], lists["f0"], lists["T"], lists["group"],
        lists["rows"], lists["hold"], lists["out"], lists["dout"], lists["hist"], lists["path"], solve, carry,
        counters, np.zeros((N, 1), np.int64), ts, hs, t0s, n_done, cpl_start, cpl_nc, cpl_nb, cpl_par,
        lists["index"], full, bounds, t_nodes, taus, W, Vinv, V0, float(rtol), float(atol), int(chunk_steps),
        crossing_code, int(iterations), _A, _B, _C, _E, _P, CONTROL, lists["saved"])
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    if code != DONE:
        raise RuntimeError(f"{model.name}: car {cars[which].name} stopped at t = {t:.5f} s (kernel code {code})")
    stats = {"engine": "partitioned", "macro_step": H, "n_macro": n_macro, "omega_c": omega, "rate_c": rate,
             "iterations": iterations, "rtol": rtol, "atol": atol,
             "nfev": int(counters[:, 0].sum()), "accepted_steps": int(counters[:, 1].sum()),
             "rejected_steps": int(counters[:, 2].sum()), "breakpoint_crossings": int(counters[:, 3].sum()),
             "nfev_per_car": [int(x) for x in counters[:, 0]], "kernel_calls": int(calls),
             "wall_time_s": wall, "cpu_time_s": cpu}
    return {"t": bounds.copy(), "states": full, "stats": stats, "cars": [c.name for c in cars]}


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


__all__ = ["car_models", "coupling_rate", "simulate_partitioned"]
