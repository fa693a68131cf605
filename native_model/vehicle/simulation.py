"""Time simulation of the native vehicle and its nonlinear-critical-speed simulator
(``docs/vehicle_model.md``, "Native time simulation and nonlinear critical speed").

The state is [q; q_dot; s]: (q, q_dot) in ``model.coordinates`` order, then the Maxwell yaw
dampers' dashpot elongations s (m, ``model.dampers`` order; none without dampers), whose rates
are (Y3) of ``docs/vehicle_model.md``. Each wheelset's linkage keeps both wheels on the rails, so
any initial q is on the contact manifold; a start given as (q, q_dot) gets every dashpot at its
steady elongation (:func:`~native_model.vehicle.response.full_state`). The right-hand side is
:func:`native_model.vehicle.dynamics.dynamics` (saturating creep with the normal loads as the
linkages' reactions, the flange spring or the contact table's flange), integrated by SciPy's
``solve_ivp`` (explicit DOP853 by default, as the suspended wheelset's reference engine: the creep
damping, eigenvalues ~ -f/(m V), makes the system mildly stiff only at low speed). Pure Python:
see the measured cost in the docs. ``engine="compiled"`` runs the same equations and outputs on
the compiled path (:mod:`native_model.vehicle.compiled_simulation`), which
:func:`vehicle_simulator` takes by default when the model allows it.

Outputs (:class:`VehicleResponse`, by name through :meth:`VehicleResponse.series`): every
coordinate and rate, each wheelset's lateral displacement, normal loads and guiding forces
(Y_left, Y_right, sum_Y), the carbody floor accelerations (:func:`floor_points`,
:func:`floor_motion`) above each bogie centre and at mid-car, the frames' accelerations above each
wheelset, and each yaw damper's force (N) and dashpot elongation (m).

``track=`` (a :class:`railcore.track_input.TrackInput`) runs it on irregular track: each
wheelset's contact on its displaced rails (``docs/track_irregularities.md``, T7-T14), its y then
relative to the rails.

Failures (:class:`VehicleSimulationError`, ``kind`` as ``railcore.nonlinear_speed``'s verdicts):
``"flange_climb"`` when a wheelset leaves its contact table at an end where the leading wheel is
on its flange, or on cones with the dead-band flange spring when |y| of a wheelset reaches
:func:`railcore.nonlinear_speed.flange_climb_limit` (an event stops the run there); every other
failure is ``"numerical"``.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from native_model.vehicle.dynamics import dynamics
from native_model.vehicle.model import VehicleModel
from native_model.vehicle.steady_state import run_steady_state
from native_model.vehicle.wheelset_linkage import GAUGE_POSES
from native_model.vehicle.response import (  # noqa: F401 - re-exported: the run's results live there
    DEFAULT_FLOOR_HEIGHT,
    derived_outputs,
    FloorPoint,
    floor_points,
    floor_motion,
    frame_points,
    check_track,
    response,
    VehicleSimulationError,
    VehicleResponse,
    full_state,
    initial_state,
    _wheelset_y_indices,
    _cone_climb_limit,
    _left_table,
)
from native_model.wheelset.time_grid import output_grid
from railcore.errors import ContactTableRangeError, ModelError
from railcore.parameters import WheelRailProfiles
from railcore.rail_velocity import creep_velocity_code

def simulate(model: VehicleModel, V: float, state0=None, t_end: float = 5.0, *, y0: float | None = None,
             offset: str = "w1", rate: float = 0.0, output_period: float = 2e-3, rtol: float = 1e-8,
             atol: float = 1e-11, y_stop: float | None = None, method: str = "DOP853",
             progress: Callable[[float], None] | None = None, derived: bool = True,
             floor_height: float | None = None, engine: str = "reference", track=None,
             creep_velocity: str = "material", gauge_pose: str = "pair") -> VehicleResponse:
    """Integrate the vehicle from ``state0`` (or a lateral offset ``y0``) at speed V.

    Parameters
    ----------
    model : VehicleModel
        Its ``forces`` are the contact forces of the run (e.g. ``vehicle_model(case,
        forces=case.contact_forces)`` for the case's saturation).
    V : float
        Speed at t = 0, m/s.
    state0 : array_like (2 n_dof,) or (2 n_dof + n_dampers,), optional
        (q, q_dot), or [q; q_dot; s] with the yaw dampers' dashpot elongations (m). Default:
        :func:`initial_state` with ``y0`` and ``offset``; a (q, q_dot) start gets the steady s.
    t_end : float
        End time, s.
    y0 : float, optional
        Initial lateral offset, m (default 0), of ``offset`` (``"w1"``, any wheelset, ``"all"``).
    rate : float
        Speed ramp, m/s^2: V(t) = V + rate t enters the equations at every evaluation (the
        frame is taken as moving at constant speed: the d'Alembert force of the acceleration is
        left out, as in the wheelset's ramp).
    output_period : float
        Output grid, s.
    rtol, atol : float
        Integrator tolerances (atol in m, rad, m/s, rad/s).
    y_stop : float, optional
        End the run when |w1.y| reaches it, m (event ``"y_stop"``).
    method : str
        ``solve_ivp`` method.
    progress : callable, optional
        Called with the fraction of t_end done, at most every 1 % of t_end; may raise to stop.
    derived : bool
        Compute the normal loads and floor accelerations at the output times (one more dynamics
        evaluation per output sample) and the yaw dampers' forces; False for a run that needs only
        the state.
    floor_height : float, optional
        Floor height above the top of rail, m (default :data:`DEFAULT_FLOOR_HEIGHT`).
    engine : {"reference", "compiled"}
        ``"reference"``: :func:`~native_model.vehicle.dynamics.dynamics` under ``solve_ivp``
        (``method``). ``"compiled"``: the same equations and outputs on the compiled path
        (:func:`native_model.vehicle.compiled_simulation.simulate_compiled`: numba kernels,
        RK45 with restarts at every wheelset's contact jumps; ``method`` is not used).
    track : railcore.track_input.TrackInput, optional
        Irregular track (``docs/track_irregularities.md``, T7-T14): wheelset j meets the rails at
        s_j(t) = s0 + x(t) + (a_j - a_lead), x(t) = V t + rate t^2 / 2; its contact is evaluated on
        its displaced rails, and its y is relative to them. None: nominal track.
    creep_velocity : {"material", "rail_geometry"}
        With ``track``: the rails' velocity the creepages are taken against (T15): their
        material's (default) or their moving shape's, the exact twin to first order.
    gauge_pose : {"pair", "per_side"}
        With ``track``'s gauge: the pair's pose at y_r (default, the simplification T13) or both
        wheels' gaps at their own rails (the exact twin, T16-T18; real profiles, both engines).

    Raises
    ------
    VehicleSimulationError
        ``kind`` "flange_climb" (left a table on its flange) or "numerical".
    railcore.errors.CaseError
        A measured track that the run would leave (naming its file and length).
    railcore.errors.ModelError
        ``engine="compiled"`` for a model the compiled path does not take (textbook kinematics:
        :func:`native_model.vehicle.compiled_dynamics.compiled_path_refusal`).
    ValueError
        ``state0`` of the wrong size.
    """
    if engine == "compiled":
        from native_model.vehicle.compiled_dynamics import kernel_track
        from native_model.vehicle.compiled_simulation import simulate_compiled

        track = kernel_track(model, track, gauge_pose, creep_velocity)

        return simulate_compiled(model, V, state0, t_end, y0=y0, offset=offset, rate=rate,
                                 output_period=output_period, rtol=rtol, atol=atol, y_stop=y_stop,
                                 progress=progress, derived=derived, floor_height=floor_height, track=track)
    if engine != "reference":
        raise ValueError(f"engine must be 'reference' or 'compiled', got {engine!r}")
    from scipy.integrate import solve_ivp

    check_track(track, V, rate, t_end)
    creep_velocity_code(creep_velocity)
    if gauge_pose not in GAUGE_POSES:
        raise ModelError(f"gauge_pose must be one of {GAUGE_POSES}, got {gauge_pose!r}")

    n = model.n_dof
    s0 = initial_state(model, 0.0 if y0 is None else y0, offset) if state0 is None else full_state(model, state0)
    V0 = float(V)
    last = {"t": 0.0, "s": s0.copy(), "loads": None, "nfev": 0, "passes": 0}
    reported = [0.0]

    def speed(t):
        return V0 + rate * t

    def distance(t):
        return V0 * t + 0.5 * rate * t * t

    def rhs(t, s):
        last["t"], last["s"] = t, s
        if progress is not None and t - reported[0] >= 0.01 * t_end:
            reported[0] = t
            progress(t / t_end)
        # warm start: the last evaluation's loads, within tol of this one's after one or two passes
        d = dynamics(model, s[:n], s[n:2 * n], speed(t), normal_loads=last["loads"], s=s[2 * n:], track=track,
                     x=distance(t), rate=rate, creep_velocity=creep_velocity, gauge_pose=gauge_pose)
        last["loads"] = d.normal_loads
        last["nfev"] += 1
        last["passes"] += int(d.iterations.max())
        return np.concatenate([s[n:2 * n], d.q_ddot, d.s_dot])

    events = []
    y_idx = _wheelset_y_indices(model)
    if y_stop is not None:
        i1 = y_idx[0]  # the leading wheelset's y (w1; c1.w1 in a trainset)

        def reach(t, s):
            return abs(s[i1]) - y_stop
        reach.terminal = True
        events.append(reach)
    climb = _cone_climb_limit(model)
    if climb is not None:
        def climbed(t, s):
            return max(abs(s[i]) for i in y_idx) - climb
        climbed.terminal = True
        events.append(climbed)
    t_eval = output_grid(t_end, output_period)
    wall = time.perf_counter()
    try:
        sol = solve_ivp(rhs, (0.0, float(t_end)), s0, method=method, t_eval=t_eval, rtol=rtol, atol=atol,
                        events=events or None)
    except ContactTableRangeError:
        raise _left_table(model, last["s"], speed(last["t"]), last["t"]) from None
    except (RuntimeError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise VehicleSimulationError(f"native vehicle simulation failed at V = {speed(last['t']):g} m/s, "
                                     f"t = {last['t']:.4f} s: {exc}", speed=speed(last["t"]), time=last["t"]) from None
    wall = time.perf_counter() - wall
    if sol.status < 0:
        t_f = float(sol.t[-1]) if sol.t.size else last["t"]
        raise VehicleSimulationError(f"native vehicle simulation failed at V = {speed(t_f):g} m/s, t = {t_f:.4f} s: "
                                     f"{sol.message}", speed=speed(t_f), time=t_f,
                                     reason="step_collapse" if "step size" in sol.message else "")
    event = None
    if sol.status == 1:
        hit = [k for k, te in enumerate(sol.t_events) if len(te)]
        event = "y_stop" if (y_stop is not None and hit and hit[0] == 0) else "flange_climb"
    t = sol.t
    speeds = speed(t)
    der = None
    points, frame = floor_points(model, floor_height), frame_points(model)
    wall_derived = time.perf_counter()
    if derived:
        der = derived_outputs(model, points, sol.y, speeds, lambda q, qd, s, V, warm, tk: dynamics(
            model, q, qd, V, normal_loads=warm, solve_loads=True, s=s, track=track, x=distance(tk), rate=rate,
            creep_velocity=creep_velocity, gauge_pose=gauge_pose),
            times=t, frame=frame)
    wall_derived = time.perf_counter() - wall_derived
    if progress is not None:
        progress(1.0)
    simulated = float(t[-1]) if t.size else 0.0
    stats = {"method": method, "rtol": rtol, "atol": atol, "nfev": int(sol.nfev), "engine": "reference",
             "load_passes_per_evaluation": last["passes"] / max(last["nfev"], 1), "wall_time_s": wall,
             "creep_velocity": creep_velocity, "gauge_pose": gauge_pose,
             "derived_wall_time_s": wall_derived if derived else 0.0,
             "s_per_simulated_s": wall / simulated if simulated > 0 else float("nan")}
    return response(model, t, sol.y, speeds, points, frame, der, event, stats, track)


# --------------------------------------------------------------------------------------------------
# the simulator of railcore.nonlinear_speed
# --------------------------------------------------------------------------------------------------

def vehicle_fingerprint(model: VehicleModel, **settings) -> str:
    """sha256 (16 hex digits) of the vehicle, contact-force model, kinematics, the state's layout
    (the yaw dampers carried as states), integrator settings and the bytes of every profile file
    (an edited profile never reuses stored verdicts)."""
    vehicle = model.assembly.vehicle
    layout = ("q", "q_dot", tuple(d.name for d in model.dampers))
    parts = [repr((model.name, vehicle, model.forces, model.assembly.kinematics, sorted(settings.items())))]
    if model.dampers:  # verdicts stored before the dampers ran in the time domain are not reused
        parts.append(repr(layout))
    paths = sorted({str(p) for w in vehicle.wheelsets if isinstance(w.profile, WheelRailProfiles)
                    for p in (w.profile.wheel_path, w.profile.rail_path)})
    parts += [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in paths]
    return "native-vehicle:" + hashlib.sha256("|".join(parts).encode()).hexdigest()[:16]


#: The speed at which :func:`vehicle_simulator` finds the rest pose, m/s (any: it does not depend on V).
STEADY_SPEED = 30.0


@dataclass(frozen=True, eq=False)
class VehicleSimulator:
    """A :class:`railcore.nonlinear_speed.Simulator` for the native vehicle.

    A float ``y0`` offsets ``offset`` (default the leading wheelset w1) laterally from rest; a
    :class:`~railcore.nonlinear_speed.History` continues from its final state ([q; q_dot; s],
    the yaw dampers' dashpot states included). The history's
    ``y`` is the leading wheelset's lateral displacement (the hunting coordinate). Build it with
    :func:`vehicle_simulator`.

    An uneven vehicle runs about its steady state: ``steady`` is the rest pose of the run's own
    contact forces (:func:`native_model.vehicle.steady_state.run_steady_state`), a float ``y0``
    displaces ``offset`` from it (every other body at its steady pose, the dashpots at rest), and
    the history's ``y`` is w1.y minus its steady value, so that the verdict's amplitudes and zero
    crossings are those of the oscillation about the steady run. None: the centred pose (a
    symmetric vehicle; the runs as before).
    """

    model: VehicleModel
    output_period: float
    rtol: float
    atol: float
    y_stop: float | None
    method: str
    offset: str
    fingerprint: str
    #: largest initial lateral disturbance the contact model carries, m
    max_disturbance: float = 0.02
    #: ``"reference"`` or ``"compiled"`` (:func:`simulate`'s engine)
    engine: str = "reference"
    #: the steady run the runs start from and ``y`` is measured about (None: centred)
    steady: object = None

    @property
    def lead(self) -> str:
        """The leading wheelset's name (``"w1"``; ``"c1.w1"`` in a trainset): the history's y."""
        return next(p.body.name for p in self.model.parts if p.is_wheelset)

    @property
    def y_steady(self) -> float:
        """The leading wheelset's lateral position in the steady run, m (0 when centred)."""
        return 0.0 if self.steady is None else float(self.steady.pose[f"{self.lead}.y"])

    def _state0(self, y0):
        from railcore.nonlinear_speed import History

        if isinstance(y0, History):
            return full_state(self.model, y0.final_state)
        state = initial_state(self.model, float(y0), self.offset)
        if self.steady is not None:  # the disturbance from the steady pose, dashpots at rest there
            n = self.model.n_dof
            state[:n] += self.steady.q
            state[2 * n:] = self.steady.s
        return state

    def simulate(self, V, y0, t_end, *, ramp=None, progress=None):
        from railcore.nonlinear_speed import History, SimulationFailure, fraction_progress

        V_start = float(V) if ramp is None else float(ramp[0])
        rate = 0.0 if ramp is None else (float(ramp[1]) - V_start) / float(t_end)
        report = fraction_progress(progress, float(t_end), lambda t: V_start + rate * t, y0)
        try:
            r = simulate(self.model, V_start, self._state0(y0), float(t_end), rate=rate,
                         output_period=self.output_period, rtol=self.rtol, atol=self.atol,
                         y_stop=self.y_stop if ramp is None else None, method=self.method, progress=report,
                         derived=False, engine=self.engine)
        except VehicleSimulationError as exc:
            raise SimulationFailure(str(exc), exc.speed, exc.time, kind=exc.kind) from None
        if r.event == "flange_climb":
            t_f = float(r.t[-1])
            raise SimulationFailure(f"native vehicle simulation stopped at V = {r.speed[-1]:g} m/s, t = {t_f:.4f} s: "
                                    "a wheelset's |y| reached the flange-climb limit", float(r.speed[-1]), t_f,
                                    kind="flange_climb")
        return History(t=r.t, y=r.lateral(self.lead) - self.y_steady, speed=r.speed,
                       final_state=r.state[:, -1],
                       stopped=r.event == "y_stop", stats=r.stats)


def vehicle_simulator(model: VehicleModel, *, output_period: float = 2e-3, rtol: float = 1e-8,
                      atol: float = 1e-11, y_stop: float | None = None, method: str = "DOP853",
                      offset: str | None = None, fingerprint: str | None = None,
                      engine: str | None = None) -> VehicleSimulator:
    """A :class:`railcore.nonlinear_speed.Simulator` for the native DeNOC vehicle.

    Parameters
    ----------
    model : VehicleModel
        With the run's contact forces (``vehicle_model(case, forces=case.contact_forces)``).
    output_period : float
        Output grid, s (2 ms: ~100 samples per period at 5 Hz).
    rtol, atol : float
        Integrator tolerances (the wheelset simulator's defaults).
    y_stop : float, optional
        End a constant-speed run when |w1.y| reaches it, m (verdict "growing").
    method : str
        ``solve_ivp`` method.
    offset : str, optional
        Which wheelset a float ``y0`` displaces (a wheelset's name or ``"all"``; default the
        leading one, ``"w1"`` or a trainset's ``"c1.w1"``).
    fingerprint : str, optional
        Default: :func:`vehicle_fingerprint` of the model and these settings (and the steady
        pose, for an uneven vehicle).
    engine : {"compiled", "reference"}, optional
        Default: ``"compiled"`` when the model runs on it
        (:func:`native_model.vehicle.compiled_dynamics.compiled_path_refusal` is None: exact
        kinematics), else ``"reference"``. ``"compiled"`` for a model it does
        not take raises the ModelError that says why.
    """
    from native_model.vehicle.compiled_dynamics import compiled_path_refusal

    refusal = compiled_path_refusal(model)
    if engine is None:
        engine = "compiled" if refusal is None else "reference"
    if engine == "compiled" and refusal is not None:
        raise ModelError(refusal)
    if engine not in ("compiled", "reference"):
        raise ValueError(f"engine must be 'reference' or 'compiled', got {engine!r}")
    if offset is None:
        offset = next(p.body.name for p in model.parts if p.is_wheelset)
    settings = dict(output_period=output_period, rtol=rtol, atol=atol, y_stop=y_stop, method=method, offset=offset)
    if engine == "compiled":
        # the compiled integrator is RK45 with breakpoint restarts whatever ``method`` says
        settings = {**settings, "method": "RK45-breakpoints", "engine": "compiled"}
    climb = _cone_climb_limit(model)
    keyed = settings if climb is None else {**settings, "flange_climb_at": climb}
    if engine == "compiled":  # how it crosses the contact jumps moves a verdict near V_nl: part of the key
        from native_model.wheelset.compiled_kernels import DEFAULT_CROSSING

        keyed = {**keyed, "crossing": DEFAULT_CROSSING}
    # the rest pose does not depend on V (steady_state's eq. U4 holds for any creep law of the
    # creepages: at rest they are slip velocities over V), so one speed serves every run
    steady = run_steady_state(model, STEADY_SPEED)
    if steady.centred:
        steady = None
    else:
        keyed = {**keyed, "steady_start": steady.q.tolist()}
    fp = fingerprint if fingerprint is not None else vehicle_fingerprint(model, **keyed)
    kins = [p.wheelset.kinematics for p in model.parts if p.is_wheelset]
    if all(hasattr(k, "y_min") for k in kins):
        limit = min(min(-k.y_min, k.y_max) for k in kins)
    else:
        limit = 0.02 if climb is None else min(0.02, climb)
    settings.pop("engine", None)
    return VehicleSimulator(model=model, fingerprint=fp, max_disturbance=limit, engine=engine, steady=steady,
                            **settings)


__all__ = ["DEFAULT_FLOOR_HEIGHT", "FloorPoint", "VehicleResponse", "VehicleSimulationError", "VehicleSimulator",
           "floor_motion", "floor_points", "initial_state", "simulate", "vehicle_fingerprint", "vehicle_simulator"]
