"""Time simulation of the compiled vehicle: Dormand-Prince 5(4) that stops at every wheelset's breakpoints.

:func:`simulate_compiled` is :func:`native_model.vehicle.simulation.simulate` on the compiled
equations (:mod:`native_model.vehicle.compiled_dynamics`) and the compiled integrator
(:func:`native_model.vehicle.compiled_kernels._vintegrate`): the suspended wheelset's integrator
(``docs/compiled_dynamics.md``, "Integrating across contact jumps") with one region per wheelset.
On S1002/UIC60 each wheelset's right-hand side is discontinuous at its contact jumps (+-0.209,
+-4.85, +-6.25 mm) and kinked at the flange corners of a dead-band spring; a step that would carry
any wheelset across one is accepted up to the crossing (located on the step's dense output, whose
state it takes there; or cut back and redone to it, ``crossing="redo"``) and the run goes on with
that wheelset's next polynomials, instead of SciPy's integrators rejecting steps down to every
jump (``docs/vehicle_model.md``, "Cost"; ``docs/compiled_dynamics.md``). Same inputs and outputs as the reference
(:class:`~native_model.vehicle.simulation.VehicleResponse`: named coordinates and rates, normal
loads, carbody floor accelerations; failure kinds flange climb / numerical); ``engine="compiled"``
of ``simulate`` and of ``vehicle_simulator`` lands here.
"""

from __future__ import annotations

import time
import weakref

import numpy as np
from scipy.integrate import RK45

from native_model.vehicle.compiled_dynamics import CompiledVehicle, compile_vehicle
from native_model.vehicle.compiled_kernels import (CHUNK_END, CLIMBED, LEFT_TABLE, NOT_FINITE, STEP_COLLAPSE, STOPPED,
                                                   _vintegrate)
from native_model.vehicle.model import VehicleModel
# the step-size controller and the crossing treatments are the wheelset integrator's (one DOPRI5 step serves both)
from native_model.wheelset.compiled_kernels import CONTROL, DEFAULT_CROSSING
from native_model.wheelset.compiled_simulation import crossing_code
from native_model.vehicle.response import (VehicleSimulationError, _cone_climb_limit, _left_table, check_track,
                                           derived_outputs, floor_points, frame_points, full_state, initial_state,
                                           response)
from native_model.wheelset.time_grid import output_grid
from railcore.errors import ContactTableRangeError
from railcore.modal_energy import car_of

_C = np.ascontiguousarray(RK45.C, dtype=float)
_A = np.ascontiguousarray(RK45.A, dtype=float)
_B = np.ascontiguousarray(RK45.B, dtype=float)
_E = np.ascontiguousarray(RK45.E, dtype=float)
_P = np.ascontiguousarray(RK45.P, dtype=float)

#: the normal-load solvers (``simulate_compiled(loads=...)``)
LOAD_SOLVERS = ("plain", "fast")

#: no element held at given preloads (the partitioned trainset's per-car runs hold their couplers)
_NO_HELD_ROWS = np.empty(0, np.int64)
_NO_HELD = np.empty((0, 4, 3))
#: no dense-output rates (a partitioned car reads its neighbours' at the macro boundaries)
_NO_RATES = np.empty((0, 0))

#: a model is packed once (the packing copies its contact tables); keyed by the model object
_PACKED: "weakref.WeakKeyDictionary[VehicleModel, CompiledVehicle]" = weakref.WeakKeyDictionary()


def compiled(model: VehicleModel) -> CompiledVehicle:
    """The packed model of ``model`` (built on first use, then kept with the model)."""
    cv = _PACKED.get(model)
    if cv is None:
        cv = _PACKED[model] = compile_vehicle(model)
    return cv


def car_groups(model: VehicleModel) -> tuple[np.ndarray, int]:
    """Each state component's car, for the per-car error norm: (group (2 n_dof + n_dampers,),
    number of cars). A component belongs to the car of its body (:func:`railcore.modal_energy.car_of`
    of the body name, ``"c<i>.<body>"``), a dashpot elongation to its lower body's car; a single
    vehicle is one group."""
    cars: dict[str, int] = {}
    body_car = [cars.setdefault(car_of(p.body.name), len(cars)) for p in model.parts]
    sl = model.slices()
    q = np.empty(model.n_dof, np.int64)
    for p, c in zip(model.parts, body_car):
        q[sl[p.body.name]] = c
    s = np.array([body_car[model.index(d.lower)] for d in model.dampers], np.int64)
    return np.ascontiguousarray(np.concatenate([q, q, s])), len(cars)


def integrator_codes(cv: CompiledVehicle, crossing: str, loads: str) -> tuple[int, int]:
    """The kernel's codes of the integrator's options (:func:`simulate_compiled`'s ``crossing`` and
    ``loads``): the crossing's index in :data:`CROSSINGS` and the load solve (0 the loads kept at
    their start, the law needs none; 1 the plain loop; 2 the fast passes).

    Raises
    ------
    ValueError
        An option not among :data:`CROSSINGS` or :data:`LOAD_SOLVERS`.
    """
    code = crossing_code(crossing)
    if loads not in LOAD_SOLVERS:
        raise ValueError(f"loads must be one of {', '.join(map(repr, LOAD_SOLVERS))}, got {loads!r}")
    return code, (2 if loads == "fast" else 1) if cv.loads_iterate else 0


def start_loads(cv: CompiledVehicle) -> np.ndarray:
    """The normal-load iteration's first start (n_w x 2, N): W_j / 2 on each wheel, as the reference."""
    return np.ascontiguousarray(np.column_stack([0.5 * cv.arrays[3][:, 12]] * 2))


def simulate_compiled(model: VehicleModel, V: float, state0=None, t_end: float = 5.0, *, y0: float | None = None,
                      offset: str = "w1", rate: float = 0.0, output_period: float = 2e-3, rtol: float = 1e-8,
                      atol: float = 1e-11, y_stop: float | None = None, progress=None, derived: bool = True,
                      floor_height: float | None = None, chunk_steps: int = 500, track=None,
                      error_norm: str = "state", crossing: str = DEFAULT_CROSSING, loads: str = "fast"):
    """:func:`native_model.vehicle.simulation.simulate` on the compiled path.

    Parameters
    ----------
    model : VehicleModel
        With the run's contact forces; :func:`~native_model.vehicle.compiled_dynamics.compiled_path_refusal`
        must be None (a ModelError says why otherwise, e.g. textbook kinematics).
    V : float
        Speed at t = 0, m/s.
    state0 : array_like (2 n_dof,) or (2 n_dof + n_dampers,), optional
        (q, q_dot) or [q; q_dot; s] (s: the yaw dampers' dashpot elongations, m; a (q, q_dot)
        start gets their steady values). Default:
        :func:`~native_model.vehicle.simulation.initial_state` with ``y0``, ``offset``.
    t_end : float
        End time, s.
    rate : float
        Speed ramp, m/s^2 (V(t) = V + rate t at every stage, as the reference).
    output_period : float
        Output grid, s.
    rtol, atol : float
        Tolerances of the 5(4) pair (SciPy's RMS norm; atol in m, rad, m/s, rad/s).
    y_stop : float, optional
        End the run when |w1.y| reaches it, m (located on the dense output; event ``"y_stop"``).
    progress : callable, optional
        Called with the fraction of t_end done, at most every 1 % of t_end (between chunks of
        ``chunk_steps`` accepted steps); may raise to stop the run.
    derived : bool
        Normal loads and floor accelerations at the output times (one compiled evaluation each).
    floor_height : float, optional
        Floor height above the top of rail, m.
    chunk_steps : int
        Accepted steps per call of the compiled integrator (the result does not depend on it).
    track : railcore.track_input.TrackInput, optional
        Irregular track, as the reference's (the kernels call the same evaluator, compiled).
    error_norm : {"state", "car"}
        The step-size control's error norm: ``"state"`` SciPy's RMS over the whole state (the
        reference engine's); ``"car"`` the largest of the cars' RMS norms (each car's q, q' and
        dashpot elongations; :func:`car_groups`), which holds every car of a trainset to the
        tolerance as if it ran alone. The same for a single vehicle.
    crossing : {"dense", "redo"}
        A step that carries a wheelset across a breakpoint (``docs/compiled_dynamics.md``,
        "Integrating across contact jumps"): ``"dense"`` accepts it up to the crossing, located on
        its dense output, and goes on from there in the next region; ``"redo"`` discards it and
        redoes the step up to the crossing (the earlier integrator: one step more per crossing).
    loads : {"fast", "plain"}
        The normal-load fixed point of every wheelset (eq. D2 of ``docs/vehicle_model.md``):
        ``"fast"`` the same passes with the pass's two 3 x 3 systems inverted once per evaluation
        and no temporaries (equal to rounding); ``"plain"`` the reference's loop as written in
        :func:`native_model.wheelset.compiled_kernels._linkage_solve`.

    Returns
    -------
    VehicleResponse
        ``stats["engine"] == "compiled"``, with evaluations, steps, crossings and wall times.

    Raises
    ------
    VehicleSimulationError
        ``kind`` "flange_climb" (a wheelset left its table on its flange) or "numerical"
        (non-finite right-hand side, step collapse, left the table on the tread).
    railcore.errors.ModelError
        The model does not run on the compiled path.
    """
    cv = compiled(model)
    n = model.n_dof
    s0 = initial_state(model, 0.0 if y0 is None else y0, offset) if state0 is None else full_state(model, state0)
    n_s = s0.size  # 2 n + n_dampers
    if not (t_end > 0.0 and output_period > 0.0 and chunk_steps >= 1):
        raise ValueError(f"t_end, output_period and chunk_steps must be positive, got {t_end!r}, {output_period!r}, "
                         f"{chunk_steps!r}")
    if error_norm not in ("state", "car"):
        raise ValueError(f"error_norm must be 'state' or 'car', got {error_norm!r}")
    crossing_code, solve = integrator_codes(cv, crossing, loads)
    group, n_groups = car_groups(model) if error_norm == "car" else (np.zeros(n_s, np.int64), 1)
    V0 = float(V)
    check_track(track, V0, rate, t_end)
    T = cv.track_arrays(track)

    def speed(t):
        return V0 + rate * t

    try:
        cv.check_range(s0[:n])
    except ContactTableRangeError:
        raise _left_table(model, s0, V0, 0.0) from None
    climb = _cone_climb_limit(model)
    state = s0.copy()
    regions = cv.regions(state[:n])
    guess = start_loads(cv)
    f0 = np.empty(n_s)
    carry = np.array([1e-4, 0.0, 0.0])  # error norm, last trial rejected, f0 valid
    counters = np.zeros(6, dtype=np.int64)
    where = np.zeros(1, dtype=np.int64)
    t_out = output_grid(t_end, output_period)
    out = np.empty((t_out.size, n_s))
    t, h, n_done = 0.0, min(1e-4, float(t_end)), 0
    reported = 0.0
    wall = time.perf_counter()
    while True:
        code, t, h, n_done = _vintegrate(
            state, t, float(t_end), h, regions, V0, float(rate), float(rtol), float(atol), t_out, out, n_done,
            -1.0 if y_stop is None else float(y_stop), -1.0 if climb is None else float(climb), int(chunk_steps),
            cv.arrays, solve, _A, _B, _C, _E, _P, counters, carry, guess, f0, where, T, group, n_groups,
            crossing_code, CONTROL,
            _NO_HELD_ROWS, _NO_HELD, 0.0, float(t_end), _NO_RATES)
        if code != CHUNK_END:
            break
        if progress is not None and t - reported >= 0.01 * t_end:
            reported = t
            progress(min(t / t_end, 1.0))
    wall = time.perf_counter() - wall
    if code == LEFT_TABLE:
        raise _left_table(model, state, speed(t), t)
    if code in (NOT_FINITE, STEP_COLLAPSE):
        what = "non-finite right-hand side" if code == NOT_FINITE else "step size collapsed"
        raise VehicleSimulationError(f"compiled vehicle simulation failed at V = {speed(t):g} m/s, t = {t:.4f} s: "
                                     f"{what}", speed=speed(t), time=t,
                                     reason="step_collapse" if code == STEP_COLLAPSE else "not_finite")
    event = {STOPPED: "y_stop", CLIMBED: "flange_climb"}.get(code)
    tt = t_out[:n_done]
    qs = out[:n_done].T
    # as the reference's solve_ivp, the output grid ends at the last grid time before an event
    speeds = speed(tt)
    der = None
    points, frame = floor_points(model, floor_height), frame_points(model)
    wall_derived = time.perf_counter()
    if derived:
        # one compiled loop over the samples (the reference's per-sample solve, warm-started alike)
        batch = iter(cv.derived(qs, speeds, V0 * tt + 0.5 * rate * tt * tt, rate, track, loads=loads))
        der = derived_outputs(model, points, qs, speeds, lambda *args: next(batch), times=tt, frame=frame)
    wall_derived = time.perf_counter() - wall_derived
    if progress is not None:
        progress(1.0)
    simulated = float(tt[-1]) if tt.size else 0.0
    stats = {"method": "RK45 with breakpoint restarts (compiled)", "engine": "compiled", "rtol": rtol, "atol": atol,
             "error_norm": error_norm, "crossing": crossing, "loads": loads,
             "nfev": int(counters[0]), "accepted_steps": int(counters[1]), "rejected_steps": int(counters[2]),
             "breakpoint_crossings": int(counters[3]), "cut_backs": int(counters[4]),
             # counted at the last stage of every trial step, per wheelset
             "load_passes_per_evaluation": int(counters[5]) / max(cv.n_wheelsets * int(counters[1] + counters[2]
                                                                                        + counters[4]), 1),
             "wall_time_s": wall, "derived_wall_time_s": wall_derived if derived else 0.0,
             "s_per_simulated_s": wall / simulated if simulated > 0 else float("nan")}
    return response(model, tt, qs, speeds, points, frame, der, event, stats, track)


__all__ = ["car_groups", "compiled", "integrator_codes", "simulate_compiled", "start_loads"]
