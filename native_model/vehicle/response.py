"""What a native vehicle run gives back: its response, its failure, the carbody floor points.

Shared by the reference engine (:mod:`native_model.vehicle.simulation`) and the compiled one
(:mod:`native_model.vehicle.compiled_simulation`), which both build a :class:`VehicleResponse`
and raise :class:`VehicleSimulationError` (``docs/vehicle_model.md``, "Native time simulation and
nonlinear critical speed").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from native_model.vehicle.model import VehicleModel
from railcore.errors import SimulationError
from railcore.floor_points import DEFAULT_FLOOR_HEIGHT, FloorPoint  # noqa: F401 - re-exported
from railcore.floor_points import floor_points as assembly_floor_points
from railcore.floor_points import frame_points as assembly_frame_points


_EX, _EY, _EZ = np.eye(3)


# --------------------------------------------------------------------------------------------------
# carbody floor points (one definition for both models: railcore.floor_points)
# --------------------------------------------------------------------------------------------------

def floor_points(model: VehicleModel, floor_height: float | None = None) -> tuple[FloorPoint, ...]:
    """The floor points of the carbody (none for a bogie or a suspended wheelset: no carbody):
    :func:`railcore.floor_points.floor_points` of the model's assembly.

    Parameters
    ----------
    floor_height : float, optional
        Floor height above the top of rail, m (default :data:`DEFAULT_FLOOR_HEIGHT`).
    """
    return assembly_floor_points(model.assembly, floor_height)


def _rot(a, i, j, sign):
    """Rotation about the axis other than i, j by ``a`` (scalar: 3 x 3; array: (..., 3, 3))."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    k = 3 - i - j
    R[..., k, k] = 1.0
    R[..., i, i], R[..., j, j] = c, c
    R[..., i, j], R[..., j, i] = -sign * s, sign * s
    return R


def _rz(a):
    return _rot(a, 0, 1, 1.0)


def _ry(a):
    return _rot(a, 0, 2, -1.0)


def _rx(a):
    return _rot(a, 1, 2, 1.0)


def _carbody_joints(model: VehicleModel, v, body: str = "c") -> np.ndarray:
    """A floating body's six chain joints (x, y, z, psi, chi, phi) from a vehicle vector (n_dof,)
    or vectors (n_dof, n): (6,) or (6, n)."""
    part = model.part(body)
    v = np.asarray(v)
    out = np.zeros((6,) + v.shape[1:])
    out[list(part.free)] = v[model.slices()[body]]
    return out


def frame_points(model: VehicleModel):
    """The bogie frames' points above their wheelsets' centres
    (:func:`railcore.floor_points.frame_points` of the model's assembly)."""
    return assembly_frame_points(model.assembly)


def frame_motion(model: VehicleModel, points, q, q_dot, q_ddot) -> np.ndarray:
    """Accelerations (m/s^2, vehicle axes, no gravity) of bogie-frame points (``points``:
    :func:`frame_points`), by :func:`floor_motion`'s rigid-body kinematics on each frame: (n_points, 3)."""
    out = np.empty((len(points), 3))
    for k, p in enumerate(points):
        out[k] = floor_motion(model, (p,), q, q_dot, q_ddot, body=p.body)[1][0]
    return out


def _frame_motion_run(model, points, Q, Qd, Qdd) -> np.ndarray:
    """:func:`frame_motion` along a run (n, n_points, 3)."""
    out = np.empty((Q.shape[1], len(points), 3))
    for k, p in enumerate(points):
        out[:, k] = point_motion(model, (p,), Q, Qd, Qdd, body=p.body)[1][:, 0]
    return out


def floor_motion(model: VehicleModel, points, q, q_dot, q_ddot, body: str = "c") -> tuple[np.ndarray, np.ndarray]:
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
    points : sequence of FloorPoint (or FramePoint)
    q, q_dot, q_ddot : array_like (n_dof,)
        Vehicle coordinates, rates and accelerations.
    body : str
        The floating body the points are fixed in (default the carbody).

    Returns
    -------
    positions, accelerations : ndarray (n_points, 3)
    """
    pos, acc = point_motion(model, points, np.asarray(q)[:, None], np.asarray(q_dot)[:, None],
                            np.asarray(q_ddot)[:, None], body)
    return pos[0], acc[0]


def point_motion(model: VehicleModel, points, q, q_dot, q_ddot, body: str = "c") -> tuple[np.ndarray, np.ndarray]:
    """:func:`floor_motion` along a run: q, q_dot, q_ddot (n_dof, n) give positions and
    accelerations (n, n_points, 3), vectorized over the samples."""
    x, y, z, psi, chi, phi = _carbody_joints(model, q, body)
    _, vy, vz, dpsi, dchi, dphi = _carbody_joints(model, q_dot, body)
    ax, ay, az, ddpsi, ddchi, ddphi = _carbody_joints(model, q_ddot, body)
    c = np.asarray(model.part(body).body.position, dtype=float) + np.stack([x, y, z], axis=-1)
    Rz = _rz(psi)
    Rzy = Rz @ _ry(chi)
    R = Rzy @ _rx(phi)
    e_y1, e_x2 = Rz[..., :, 1], Rzy[..., :, 0]
    w_z = dpsi[:, None] * _EZ
    omega = w_z + dchi[:, None] * e_y1 + dphi[:, None] * e_x2
    alpha = (ddpsi[:, None] * _EZ + ddchi[:, None] * e_y1 + ddphi[:, None] * e_x2
             + dchi[:, None] * np.cross(w_z, e_y1) + dphi[:, None] * np.cross(w_z + dchi[:, None] * e_y1, e_x2))
    c_ddot = np.stack([ax, ay, az], axis=-1)
    arms = np.array([p.arm for p in points], dtype=float).reshape(-1, 3)
    r = np.einsum("nij,pj->npi", R, arms)
    om, al = omega[:, None, :], alpha[:, None, :]
    return c[:, None, :] + r, c_ddot[:, None, :] + np.cross(al, r) + np.cross(om, np.cross(om, r))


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
    dampers : tuple of str
        The Maxwell yaw dampers (``"yaw_damper.b1.left"``, ``model.dampers`` order; empty without).
    s : ndarray (n_dampers, n)
        Their dashpot elongations (the state's last part), m.
    damper_force : ndarray (n, n_dampers) or None
        Their axial forces on the frames, -k (d - s), N (None without derived outputs).
    guiding : ndarray (n, n_wheelsets, 2) or None
        Y_left, Y_right: the lateral forces of the rails on the wheels in the track plane, N, +y
        left (``docs/track_irregularities.md``, T14; None without derived outputs).
    frame : tuple of FramePoint
        The bogie frames' points above their wheelsets (empty without frames).
    frame_acceleration : ndarray (n, n_frame_points, 3) or None
        Their accelerations (vehicle axes, no gravity), m/s^2.
    track : str
        The track input's source ("" on nominal track); on irregular track the wheelsets' y is
        relative to their rails (T9).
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
    dampers: tuple[str, ...] = ()
    s: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    damper_force: np.ndarray | None = None
    guiding: np.ndarray | None = None
    frame: tuple = ()
    frame_acceleration: np.ndarray | None = None
    track: str = ""

    @property
    def state(self) -> np.ndarray:
        """The full state [q; q_dot; s] along the run, (2 n_dof + n_dampers, n)."""
        s = self.s if self.s.size else np.zeros((0, self.t.size))
        return np.concatenate([self.q, self.q_dot, s])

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
        ``"w1.N_left"``, ``"w1.N_right"`` (normal loads, N), ``"w1.Y_left"``, ``"w1.Y_right"``,
        ``"w1.sum_Y"`` (the rails' lateral forces on the wheels in the track plane and their sum, N),
        ``"floor.mid.ay"`` (floor acceleration along y, m/s^2), ``"b1.w1.ay"`` (frame b1's
        acceleration above w1's centre, m/s^2), ``"yaw_damper.b1.left"`` (a yaw damper's axial force on
        its frame, N), ``"yaw_damper.b1.left.s"`` (its dashpot elongation, m), ``"speed"``."""
        if name == "speed":
            return self.speed
        if name in self.dampers:
            self._require(self.damper_force, name)
            return self.damper_force[:, self.dampers.index(name)]
        if name.endswith(".s") and name[:-2] in self.dampers:
            return self.s[self.dampers.index(name[:-2])]
        if name in self.coordinates:
            return self.coordinate(name)
        if name.endswith("_dot") and name[:-4] in self.coordinates:
            return self.rate(name[:-4])
        parts = name.split(".")
        if len(parts) == 2 and parts[0] in self.wheelsets and parts[1] in ("N_left", "N_right"):
            self._require(self.normal_loads, name)
            return self.normal_loads[:, self.wheelsets.index(parts[0]), 0 if parts[1] == "N_left" else 1]
        if len(parts) == 2 and parts[0] in self.wheelsets and parts[1] in ("Y_left", "Y_right", "sum_Y"):
            self._require(self.guiding, name)
            Y = self.guiding[:, self.wheelsets.index(parts[0])]
            return Y.sum(axis=1) if parts[1] == "sum_Y" else Y[:, 0 if parts[1] == "Y_left" else 1]
        frames = [p.name for p in self.frame]
        if len(parts) == 3 and ".".join(parts[:2]) in frames and parts[2] in ("ax", "ay", "az"):
            self._require(self.frame_acceleration, name)
            return self.frame_acceleration[:, frames.index(".".join(parts[:2])), "xyz".index(parts[2][1])]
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
        if self.guiding is not None:
            out += [f"{w}.{s}" for w in self.wheelsets for s in ("Y_left", "Y_right", "sum_Y")]
        if self.floor_acceleration is not None:
            out += [f"floor.{p.name}.a{a}" for p in self.floor for a in "xyz"]
        if self.frame_acceleration is not None:
            out += [f"{p.name}.a{a}" for p in self.frame for a in "xyz"]
        out += [f"{d}.s" for d in self.dampers]
        if self.damper_force is not None:
            out += list(self.dampers)
        return out

    def _require(self, value, name):
        if value is None:
            raise KeyError(f"{name!r}: the run was made with derived=False (no loads, floor accelerations or "
                           "damper forces)")


def initial_state(model: VehicleModel, y0: float = 0.0, offset: str = "w1") -> np.ndarray:
    """[q; q_dot; s] at rest with a lateral offset y0 (m) of ``offset``: ``"w1"`` (or any wheelset
    name) or ``"all"`` (every wheelset); frames and carbody at their reference, every yaw damper's
    dashpot at its steady elongation (:func:`full_state`)."""
    s = np.zeros(2 * model.n_dof)
    names = [p.body.name for p in model.parts if p.is_wheelset] if offset == "all" else [offset]
    for w in names:
        s[model.coordinates.index(f"{w}.y")] = float(y0)
    return full_state(model, s)


def full_state(model: VehicleModel, state) -> np.ndarray:
    """The run's state [q; q_dot; s] (2 n_dof + n_dampers) from ``state``: as it is if it has the
    dashpot elongations s, else (q, q_dot) completed with the steady s = d(q) of every yaw damper
    (:func:`native_model.vehicle.maxwell.steady_states`: no damper force, dashpots at rest).

    Raises
    ------
    ValueError
        If ``state`` has neither 2 n_dof nor 2 n_dof + n_dampers finite values.
    """
    from native_model.vehicle.equations_of_motion import states
    from native_model.vehicle.maxwell import steady_states

    state = np.array(state, dtype=float)
    n, m = model.n_dof, len(model.dampers)
    if state.ndim != 1 or state.size not in (2 * n, 2 * n + m) or not np.all(np.isfinite(state)):
        raise ValueError(f"{model.name}: the state must be {2 * n} finite values (q, q_dot)"
                         + (f" or {2 * n + m} ([q; q_dot; s], s the {m} yaw dampers' dashpot elongations in m)" if m else "")
                         + f", got shape {state.shape}")
    if state.size == 2 * n + m:
        return state
    return np.concatenate([state, steady_states(model, states(model, state[:n], state[n:], 1.0))])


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


@dataclass(frozen=True)
class DerivedOutputs:
    """What :func:`derived_outputs` gives along a run (n output samples)."""

    normal_loads: np.ndarray        #: (n, n_wheelsets, 2), N
    floor_acceleration: np.ndarray  #: (n, n_floor_points, 3), m/s^2
    damper_force: np.ndarray        #: (n, n_dampers), N
    guiding: np.ndarray             #: (n, n_wheelsets, 2): Y_left, Y_right, N
    frame_acceleration: np.ndarray  #: (n, n_frame_points, 3), m/s^2


def derived_outputs(model: VehicleModel, points, states, speeds, dynamics_of, times=None,
                    frame=()) -> DerivedOutputs:
    """Normal loads, guiding forces, floor and frame accelerations and yaw-damper forces along a run.

    ``states`` ([q; q_dot; s], n), ``speeds`` (n,) and ``times`` (n,) are the output samples;
    ``dynamics_of(q, q_dot, s, V, normal_loads, t)`` is the engine's forward dynamics with the
    loads solved (the reference :func:`native_model.vehicle.dynamics.dynamics` or the compiled
    one), warm-started from the previous sample's loads. ``points``: floor points, ``frame``:
    frame points (:func:`frame_points`).
    """
    n = model.n_dof
    n_t = states.shape[1]
    n_w = len(_wheelset_y_indices(model))
    times = np.zeros(n_t) if times is None else times
    out = DerivedOutputs(np.empty((n_t, n_w, 2)), np.empty((n_t, len(points), 3)),
                         np.empty((n_t, len(model.dampers))), np.empty((n_t, n_w, 2)), np.empty((n_t, len(frame), 3)))
    warm = None
    Qdd = np.empty((n, n_t))
    for k in range(n_t):
        q, qd, s = states[:n, k], states[n:2 * n, k], states[2 * n:, k]
        d = dynamics_of(q, qd, s, speeds[k], warm, times[k])
        warm = d.normal_loads
        out.normal_loads[k] = d.normal_loads
        out.guiding[k] = d.guiding
        Qdd[:, k] = d.q_ddot
        if model.dampers:
            out.damper_force[k] = d.damper_force
    if points and n_t:
        out.floor_acceleration[:] = point_motion(model, points, states[:n], states[n:2 * n], Qdd)[1]
    if frame and n_t:
        out.frame_acceleration[:] = _frame_motion_run(model, frame, states[:n], states[n:2 * n], Qdd)
    return out


def check_track(track, V: float, rate: float, t_end: float) -> None:
    """Refuse a run that would leave a measured track (the leading wheelset's s0 + x(t_end); a
    realization is periodic)."""
    if track is not None:
        track.check_covers(track.s0 + V * t_end + 0.5 * rate * t_end ** 2, what="the leading wheelset")


def response(model: VehicleModel, t, states, speeds, points, frame, der, event, stats, track) -> VehicleResponse:
    """The :class:`VehicleResponse` of a run (either engine) from its output samples and
    :func:`derived_outputs` (``der``, None without derived outputs)."""
    n = model.n_dof
    return VehicleResponse(t=t, coordinates=model.coordinates, q=states[:n], q_dot=states[n:2 * n], speed=speeds,
                           wheelsets=tuple(p.body.name for p in model.parts if p.is_wheelset),
                           normal_loads=None if der is None else der.normal_loads, floor=points,
                           floor_acceleration=der.floor_acceleration if der is not None and points else None,
                           event=event, stats=stats, dampers=tuple(d.name for d in model.dampers),
                           s=states[2 * n:], damper_force=None if der is None else der.damper_force,
                           guiding=None if der is None else der.guiding, frame=frame,
                           frame_acceleration=der.frame_acceleration if der is not None and frame else None,
                           track="" if track is None else track.source)


__all__ = ['DEFAULT_FLOOR_HEIGHT', 'DerivedOutputs', 'check_track', 'response', 'derived_outputs', 'frame_motion', 'frame_points', 'FloorPoint', 'floor_points', 'floor_motion', 'VehicleSimulationError', 'VehicleResponse', 'full_state', 'initial_state', '_wheelset_y_indices', '_cone_climb_limit', '_left_table']
