"""Time simulation of the native vehicle and its nonlinear-critical-speed simulator
(``docs/vehicle_model.md``, "Native time simulation and nonlinear critical speed").

The state is (q, q_dot) in ``model.coordinates`` order; each wheelset's linkage keeps both wheels
on the rails, so any initial q is on the contact manifold. The right-hand side is
:func:`native_model.vehicle.dynamics.dynamics` (saturating creep with the normal loads as the
linkages' reactions, the flange spring or the contact table's flange), integrated by SciPy's
``solve_ivp`` (explicit DOP853 by default, as the suspended wheelset's reference engine: the creep
damping, eigenvalues ~ -f/(m V), makes the system mildly stiff only at low speed). Pure Python:
see the measured cost in the docs. ``engine="compiled"`` runs the same equations and outputs on
the compiled path (:mod:`native_model.vehicle.compiled_simulation`), which
:func:`vehicle_simulator` takes by default when the model allows it.

Outputs (:class:`VehicleResponse`, by name through :meth:`VehicleResponse.series`): every
coordinate and rate, each wheelset's lateral displacement and normal loads, and the carbody floor
accelerations (:func:`floor_points`, :func:`floor_motion`) above each bogie centre and at mid-car.

Failures (:class:`VehicleSimulationError`, ``kind`` as ``railcore.nonlinear_speed``'s verdicts):
``"flange_climb"`` when a wheelset leaves its contact table at an end where the leading wheel is
on its flange, or on cones with the dead-band flange spring when |y| of a wheelset reaches
:func:`railcore.nonlinear_speed.flange_climb_limit` (an event stops the run there); every other
failure is ``"numerical"``.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from native_model.vehicle.dynamics import VehicleDynamics, dynamics
from native_model.vehicle.model import VehicleModel
from native_model.wheelset.time_grid import output_grid
from railcore.errors import ContactTableRangeError, ModelError, SimulationError
from railcore.parameters import WheelRailProfiles

#: Default carbody floor height above the top of rail, m: a typical passenger coach floor (the
#: Manchester car's CG is at 1.8 m, so 0.6 m below it). Ride comfort (EN 12299) is measured at
#: floor level on the centreline above the bogie centres and at mid-car.
DEFAULT_FLOOR_HEIGHT = 1.2

_EX, _EY, _EZ = np.eye(3)


# --------------------------------------------------------------------------------------------------
# carbody floor points
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class FloorPoint:
    """A point of the carbody floor, fixed in the carbody.

    Attributes
    ----------
    name : str
        ``"b1"`` (above the front bogie centre), ``"mid"`` (mid-car), ``"b2"``.
    point : ndarray (3,)
        Its reference position in the vehicle frame, m (x along the car, y = 0, z the floor height
        above the top of rail).
    arm : ndarray (3,)
        From the carbody's reference CG, carbody axes, m.
    """

    name: str
    point: np.ndarray
    arm: np.ndarray


def floor_points(model: VehicleModel, floor_height: float | None = None) -> tuple[FloorPoint, ...]:
    """The floor points of the carbody (none for a bogie or a suspended wheelset: no carbody).

    Parameters
    ----------
    floor_height : float, optional
        Floor height above the top of rail, m (default :data:`DEFAULT_FLOOR_HEIGHT`).
    """
    names = [p.body.name for p in model.parts]
    if "c" not in names:
        return ()
    z = DEFAULT_FLOOR_HEIGHT if floor_height is None else float(floor_height)
    c_ref = np.asarray(model.part("c").body.position, dtype=float)
    bogies = model.assembly.vehicle.bogies
    xs = [("b1", bogies[0].x), ("mid", 0.0)] + ([("b2", bogies[1].x)] if len(bogies) > 1 else [])
    return tuple(FloorPoint(n, np.array([x, 0.0, z]), np.array([x, 0.0, z]) - c_ref) for n, x in xs)


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _carbody_joints(model: VehicleModel, v) -> np.ndarray:
    """The carbody's six floating-chain joints (x, y, z, psi, chi, phi) from a vehicle vector."""
    part = model.part("c")
    out = np.zeros(6)
    out[list(part.free)] = np.asarray(v)[model.slices()["c"]]
    return out


def floor_motion(model: VehicleModel, points, q, q_dot, q_ddot) -> tuple[np.ndarray, np.ndarray]:
    """Positions (m) and accelerations (m/s^2) of carbody points, vehicle axes, by rigid-body
    kinematics.

    With the carbody's CG c, R = R_z(psi) R_y(chi) R_x(phi) (eq. V1), r = R a and the axes of the
    three rotations e_z, e_y' = R_z e_y, e_x'' = R_z R_y e_x:

        omega = psi' e_z + chi' e_y' + phi' e_x''
        alpha = psi'' e_z + chi'' e_y' + phi'' e_x'' + chi' (psi' e_z x e_y')
                + phi' ((psi' e_z + chi' e_y') x e_x'')
        p = c + r,   p'' = c'' + alpha x r + omega x (omega x r)

    The accelerations are kinematic (no gravity): an accelerometer fixed on the floor would also
    read g through the floor's roll and pitch, and measure in carbody axes (they differ from the
    vehicle axes at second order in the angles).

    Parameters
    ----------
    points : sequence of FloorPoint
    q, q_dot, q_ddot : array_like (n_dof,)
        Vehicle coordinates, rates and accelerations.

    Returns
    -------
    positions, accelerations : ndarray (n_points, 3)
    """
    x, y, z, psi, chi, phi = _carbody_joints(model, q)
    _, vy, vz, dpsi, dchi, dphi = _carbody_joints(model, q_dot)
    ax, ay, az, ddpsi, ddchi, ddphi = _carbody_joints(model, q_ddot)
    c = np.asarray(model.part("c").body.position, dtype=float) + np.array([x, y, z])
    Rz, Rzy = _rz(psi), _rz(psi) @ _ry(chi)
    R = Rzy @ _rx(phi)
    e_y1, e_x2 = Rz @ _EY, Rzy @ _EX
    omega = dpsi * _EZ + dchi * e_y1 + dphi * e_x2
    alpha = (ddpsi * _EZ + ddchi * e_y1 + ddphi * e_x2 + dchi * np.cross(dpsi * _EZ, e_y1)
             + dphi * np.cross(dpsi * _EZ + dchi * e_y1, e_x2))
    c_ddot = np.array([ax, ay, az])
    pos, acc = [], []
    for p in points:
        r = R @ p.arm
        pos.append(c + r)
        acc.append(c_ddot + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r)))
    return np.array(pos).reshape(-1, 3), np.array(acc).reshape(-1, 3)


# --------------------------------------------------------------------------------------------------
# the run
# --------------------------------------------------------------------------------------------------

class VehicleSimulationError(SimulationError):
    """A vehicle run failed: ``kind`` "flange_climb" or "numerical" (module docstring), with the
    ``speed`` (m/s), ``time`` (s), the ``wheelset`` concerned (``"w2"``, or "" if unknown) and its
    lateral displacement ``y`` (m)."""

    def __init__(self, message: str, *, kind: str = "numerical", speed: float | None = None,
                 time: float | None = None, wheelset: str = "", reason: str = "", y: float | None = None):
        super().__init__(message, reason=reason, y=y)
        self.kind, self.speed, self.time, self.wheelset = kind, speed, time, wheelset


@dataclass(frozen=True)
class VehicleResponse:
    """Time history of the native vehicle.

    Attributes
    ----------
    t : ndarray (n,)
        Output times, s.
    coordinates : tuple of str
        ``model.coordinates`` (``"w1.y"``, ``"c.phi"``, ...).
    q, q_dot : ndarray (n_dof, n)
        Coordinates (m, rad) and rates (m/s, rad/s).
    speed : ndarray (n,)
        V(t), m/s (constant unless ramped).
    wheelsets : tuple of str
        ``"w1"`` .. front first.
    normal_loads : ndarray (n, n_wheelsets, 2) or None
        (left, right) normal loads, N (None when the run was made without derived outputs).
    floor : tuple of FloorPoint
        The carbody floor points (empty without a carbody).
    floor_acceleration : ndarray (n, n_points, 3) or None
        Their accelerations (x, y, z; vehicle axes, no gravity), m/s^2.
    event : str or None
        Why the run ended early: ``"y_stop"`` (|w1.y| reached ``y_stop``), ``"flange_climb"``
        (a wheelset reached the flange-climb limit of a cone's flange spring), or None.
    stats : dict
        Method, tolerances, right-hand-side evaluations, wall times.
    """

    t: np.ndarray
    coordinates: tuple[str, ...]
    q: np.ndarray
    q_dot: np.ndarray
    speed: np.ndarray
    wheelsets: tuple[str, ...]
    normal_loads: np.ndarray | None = None
    floor: tuple[FloorPoint, ...] = ()
    floor_acceleration: np.ndarray | None = None
    event: str | None = None
    stats: dict = field(default_factory=dict)

    @property
    def stopped_by_event(self) -> bool:
        return self.event is not None

    def coordinate(self, name: str) -> np.ndarray:
        """Time history of coordinate ``name`` (``"b1.phi"``), m or rad."""
        return self.q[self._index(name)]

    def rate(self, name: str) -> np.ndarray:
        """Time history of the rate of coordinate ``name``, m/s or rad/s."""
        return self.q_dot[self._index(name)]

    def lateral(self, wheelset: str) -> np.ndarray:
        """Lateral displacement of ``wheelset`` (``"w1"``), m."""
        return self.coordinate(f"{wheelset}.y")

    def _index(self, name: str) -> int:
        try:
            return self.coordinates.index(name)
        except ValueError:
            raise KeyError(f"no coordinate {name!r}; the coordinates are {list(self.coordinates)}") from None

    def series(self, name: str) -> np.ndarray:
        """Any output by name (:meth:`names`): ``"w1.y"`` (coordinate), ``"w1.y_dot"`` (rate),
        ``"w1.N_left"``, ``"w1.N_right"`` (normal loads, N), ``"floor.mid.ay"`` (floor
        acceleration along y, m/s^2), ``"speed"``."""
        if name == "speed":
            return self.speed
        if name in self.coordinates:
            return self.coordinate(name)
        if name.endswith("_dot") and name[:-4] in self.coordinates:
            return self.rate(name[:-4])
        parts = name.split(".")
        if len(parts) == 2 and parts[0] in self.wheelsets and parts[1] in ("N_left", "N_right"):
            self._require(self.normal_loads, name)
            return self.normal_loads[:, self.wheelsets.index(parts[0]), 0 if parts[1] == "N_left" else 1]
        floor = [p.name for p in self.floor]
        if len(parts) == 3 and parts[0] == "floor" and parts[1] in floor and parts[2] in ("ax", "ay", "az"):
            self._require(self.floor_acceleration, name)
            return self.floor_acceleration[:, floor.index(parts[1]), "xyz".index(parts[2][1])]
        raise KeyError(f"no output {name!r}; the outputs are {self.names()}")

    def names(self) -> list[str]:
        """Every name :meth:`series` takes."""
        out = ["speed", *self.coordinates, *(f"{c}_dot" for c in self.coordinates)]
        if self.normal_loads is not None:
            out += [f"{w}.{s}" for w in self.wheelsets for s in ("N_left", "N_right")]
        if self.floor_acceleration is not None:
            out += [f"floor.{p.name}.a{a}" for p in self.floor for a in "xyz"]
        return out

    def _require(self, value, name):
        if value is None:
            raise KeyError(f"{name!r}: the run was made with derived=False (no loads or floor accelerations)")


def initial_state(model: VehicleModel, y0: float = 0.0, offset: str = "w1") -> np.ndarray:
    """(q, q_dot) at rest with a lateral offset y0 (m) of ``offset``: ``"w1"`` (or any wheelset
    name) or ``"all"`` (every wheelset); frames and carbody at their reference."""
    s = np.zeros(2 * model.n_dof)
    names = [p.body.name for p in model.parts if p.is_wheelset] if offset == "all" else [offset]
    for w in names:
        s[model.coordinates.index(f"{w}.y")] = float(y0)
    return s


def _wheelset_y_indices(model: VehicleModel) -> list[int]:
    return [model.coordinates.index(f"{p.body.name}.y") for p in model.parts if p.is_wheelset]


def _cone_climb_limit(model: VehicleModel) -> float | None:
    """|y| at which a wheel on the cones' flange spring has climbed (None: no spring, or tables)."""
    from railcore.nonlinear_speed import flange_climb_limit

    tabulated = any(hasattr(p.wheelset.kinematics, "y_min") for p in model.parts if p.is_wheelset)
    if tabulated or model.forces.flange is None:
        return None
    return flange_climb_limit(model.forces.flange)


def _left_table(model: VehicleModel, state, V, t) -> VehicleSimulationError:
    """The failure of a run that left a contact table: which wheelset, and whether on its flange."""
    from railcore.nonlinear_speed import table_flange_edges

    candidates = []
    for p in model.parts:
        kin = getattr(p.wheelset, "kinematics", None)
        if not hasattr(kin, "y_min"):
            continue
        y = float(state[model.coordinates.index(f"{p.body.name}.y")])
        outside = max(kin.y_min - y, y - kin.y_max)
        candidates.append((outside, p.body.name, y, kin))
    outside, name, y, kin = max(candidates)
    high = y > 0.0
    climb = table_flange_edges(kin.table)[int(high)]
    side = f" with the {'left' if high else 'right'} wheel on its flange" if climb else " (on the tread)"
    return VehicleSimulationError(
        f"native vehicle simulation failed at V = {V:g} m/s, t = {t:.4f} s: {name} left its contact table "
        f"at y = {y * 1e3:.3f} mm{side}", kind="flange_climb" if climb else "numerical", speed=V, time=t,
        wheelset=name, reason="left_table", y=y)


def simulate(model: VehicleModel, V: float, state0=None, t_end: float = 5.0, *, y0: float | None = None,
             offset: str = "w1", rate: float = 0.0, output_period: float = 2e-3, rtol: float = 1e-8,
             atol: float = 1e-11, y_stop: float | None = None, method: str = "DOP853",
             progress: Callable[[float], None] | None = None, derived: bool = True,
             floor_height: float | None = None, engine: str = "reference") -> VehicleResponse:
    """Integrate the vehicle from ``state0`` (or a lateral offset ``y0``) at speed V.

    Parameters
    ----------
    model : VehicleModel
        Its ``forces`` are the contact forces of the run (e.g. ``vehicle_model(case,
        forces=case.contact_forces)`` for the case's saturation).
    V : float
        Speed at t = 0, m/s.
    state0 : array_like (2 n_dof,), optional
        (q, q_dot). Default: :func:`initial_state` with ``y0`` and ``offset``.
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
        evaluation per output sample); False for a run that needs only the coordinates.
    floor_height : float, optional
        Floor height above the top of rail, m (default :data:`DEFAULT_FLOOR_HEIGHT`).
    engine : {"reference", "compiled"}
        ``"reference"``: :func:`~native_model.vehicle.dynamics.dynamics` under ``solve_ivp``
        (``method``). ``"compiled"``: the same equations and outputs on the compiled path
        (:func:`native_model.vehicle.compiled_simulation.simulate_compiled`: numba kernels,
        RK45 with restarts at every wheelset's contact jumps; ``method`` is not used).

    Raises
    ------
    VehicleSimulationError
        ``kind`` "flange_climb" (left a table on its flange) or "numerical".
    railcore.errors.ModelError
        ``engine="compiled"`` for a model the compiled path does not take (Maxwell yaw dampers,
        textbook kinematics: :func:`native_model.vehicle.compiled_dynamics.compiled_path_refusal`).
    """
    if engine == "compiled":
        from native_model.vehicle.compiled_simulation import simulate_compiled

        return simulate_compiled(model, V, state0, t_end, y0=y0, offset=offset, rate=rate,
                                 output_period=output_period, rtol=rtol, atol=atol, y_stop=y_stop,
                                 progress=progress, derived=derived, floor_height=floor_height)
    if engine != "reference":
        raise ValueError(f"engine must be 'reference' or 'compiled', got {engine!r}")
    from scipy.integrate import solve_ivp

    n = model.n_dof
    s0 = initial_state(model, 0.0 if y0 is None else y0, offset) if state0 is None else np.asarray(state0, float)
    if s0.shape != (2 * n,):
        raise ValueError(f"state0: expected {2 * n} values (q, q_dot), got shape {s0.shape}")
    V0 = float(V)
    last = {"t": 0.0, "s": s0.copy(), "loads": None, "nfev": 0, "passes": 0}
    reported = [0.0]

    def speed(t):
        return V0 + rate * t

    def rhs(t, s):
        last["t"], last["s"] = t, s
        if progress is not None and t - reported[0] >= 0.01 * t_end:
            reported[0] = t
            progress(t / t_end)
        # warm start: the last evaluation's loads, within tol of this one's after one or two passes
        d = dynamics(model, s[:n], s[n:], speed(t), normal_loads=last["loads"])
        last["loads"] = d.normal_loads
        last["nfev"] += 1
        last["passes"] += int(d.iterations.max())
        return np.concatenate([s[n:], d.q_ddot])

    events = []
    y_idx = _wheelset_y_indices(model)
    if y_stop is not None:
        i1 = model.coordinates.index("w1.y")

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
    loads = acc = None
    points = floor_points(model, floor_height)
    wall_derived = time.perf_counter()
    if derived:
        loads = np.empty((t.size, len(y_idx), 2))
        acc = np.empty((t.size, len(points), 3))
        warm = None
        for k in range(t.size):
            q, qd = sol.y[:n, k], sol.y[n:, k]
            d: VehicleDynamics = dynamics(model, q, qd, speeds[k], normal_loads=warm, solve_loads=True)
            warm = d.normal_loads
            loads[k] = d.normal_loads
            if points:
                acc[k] = floor_motion(model, points, q, qd, d.q_ddot)[1]
    wall_derived = time.perf_counter() - wall_derived
    if progress is not None:
        progress(1.0)
    simulated = float(t[-1]) if t.size else 0.0
    stats = {"method": method, "rtol": rtol, "atol": atol, "nfev": int(sol.nfev), "engine": "reference",
             "load_passes_per_evaluation": last["passes"] / max(last["nfev"], 1), "wall_time_s": wall,
             "derived_wall_time_s": wall_derived if derived else 0.0,
             "s_per_simulated_s": wall / simulated if simulated > 0 else float("nan")}
    return VehicleResponse(t=t, coordinates=model.coordinates, q=sol.y[:n], q_dot=sol.y[n:], speed=speeds,
                           wheelsets=tuple(p.body.name for p in model.parts if p.is_wheelset),
                           normal_loads=loads, floor=points, floor_acceleration=acc if points else None,
                           event=event, stats=stats)


# --------------------------------------------------------------------------------------------------
# the simulator of railcore.nonlinear_speed
# --------------------------------------------------------------------------------------------------

def vehicle_fingerprint(model: VehicleModel, **settings) -> str:
    """sha256 (16 hex digits) of the vehicle, contact-force model, kinematics, integrator settings
    and the bytes of every profile file (an edited profile never reuses stored verdicts)."""
    vehicle = model.assembly.vehicle
    parts = [repr((model.name, vehicle, model.forces, model.assembly.kinematics, sorted(settings.items())))]
    paths = sorted({str(p) for w in vehicle.wheelsets if isinstance(w.profile, WheelRailProfiles)
                    for p in (w.profile.wheel_path, w.profile.rail_path)})
    parts += [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in paths]
    return "native-vehicle:" + hashlib.sha256("|".join(parts).encode()).hexdigest()[:16]


@dataclass(frozen=True, eq=False)
class VehicleSimulator:
    """A :class:`railcore.nonlinear_speed.Simulator` for the native vehicle.

    A float ``y0`` offsets ``offset`` (default the leading wheelset w1) laterally from rest; a
    :class:`~railcore.nonlinear_speed.History` continues from its final state. The history's
    ``y`` is the leading wheelset's lateral displacement (the hunting coordinate). Build it with
    :func:`vehicle_simulator`.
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

    def _state0(self, y0):
        from railcore.nonlinear_speed import History

        if isinstance(y0, History):
            return np.asarray(y0.final_state, float)
        return initial_state(self.model, float(y0), self.offset)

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
        return History(t=r.t, y=r.lateral("w1"), speed=r.speed,
                       final_state=np.concatenate([r.q[:, -1], r.q_dot[:, -1]]),
                       stopped=r.event == "y_stop", stats=r.stats)


def vehicle_simulator(model: VehicleModel, *, output_period: float = 2e-3, rtol: float = 1e-8,
                      atol: float = 1e-11, y_stop: float | None = None, method: str = "DOP853",
                      offset: str = "w1", fingerprint: str | None = None,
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
    offset : str
        Which wheelset a float ``y0`` displaces (``"w1"``, ``"all"``).
    fingerprint : str, optional
        Default: :func:`vehicle_fingerprint` of the model and these settings.
    engine : {"compiled", "reference"}, optional
        Default: ``"compiled"`` when the model runs on it
        (:func:`native_model.vehicle.compiled_dynamics.compiled_path_refusal` is None: no Maxwell
        yaw dampers, exact kinematics), else ``"reference"``. ``"compiled"`` for a model it does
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
    settings = dict(output_period=output_period, rtol=rtol, atol=atol, y_stop=y_stop, method=method, offset=offset)
    if engine == "compiled":
        # the compiled integrator is RK45 with breakpoint restarts whatever ``method`` says
        settings = {**settings, "method": "RK45-breakpoints", "engine": "compiled"}
    climb = _cone_climb_limit(model)
    keyed = settings if climb is None else {**settings, "flange_climb_at": climb}
    fp = fingerprint if fingerprint is not None else vehicle_fingerprint(model, **keyed)
    kins = [p.wheelset.kinematics for p in model.parts if p.is_wheelset]
    if all(hasattr(k, "y_min") for k in kins):
        limit = min(min(-k.y_min, k.y_max) for k in kins)
    else:
        limit = 0.02 if climb is None else min(0.02, climb)
    settings.pop("engine", None)
    return VehicleSimulator(model=model, fingerprint=fp, max_disturbance=limit, engine=engine, **settings)


__all__ = ["DEFAULT_FLOOR_HEIGHT", "FloorPoint", "VehicleResponse", "VehicleSimulationError", "VehicleSimulator",
           "floor_motion", "floor_points", "initial_state", "simulate", "vehicle_fingerprint", "vehicle_simulator"]
