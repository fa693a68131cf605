"""The steady run of a vehicle: the pose q_ss of every body at rest in the moving frame (q_dot = 0,
the wheelsets spinning at V / r_c) where the equations of motion (V2) balance, found by Newton on
the whole vehicle (``docs/vehicle_model.md``, "Uneven vehicles: the steady state").

A laterally symmetric vehicle runs centred: the preloads balance the weights and the centred
contacts carry no net creep force, so q_ss = 0 and Newton stops before its first step. An uneven
one (different wheel profiles or creep per side, a lateral preload) does not: with r(q) the
residual (V2) at (q, q_dot = 0, q_ddot = 0) and the dashpots of the yaw dampers at rest (s = d(q):
no force, eq. U5),

    K(q_k) dq = -r(q_k),   q_{k+1} = q_k + alpha_k dq,   K = dr/dq                         (U1)

with K assembled part by part by complex step (:func:`native_model.vehicle.linearization.part_jacobians`
at q_k: exact) and alpha_k the largest of 1, 1/2, 1/4, ... that lowers max |r| (U2: the contact
tables are smooth only between their jumps), until max |r| <= rtol W_max (W_max the largest axle
load).

Speed. With linear creep r(q) does not depend on V: at rest every creepage is a slip velocity
over V, and the slip of a point of the spinning wheel is V times a pose-dependent vector
(the rails' -V e_x and the spin V / r_c about the axle); the spin moment reads omega . n / V,
again V / r_c over V; gravity and the springs have no V; the gyroscopic and centripetal terms
vanish at rest (the rotor spins about its own axis of symmetry). So q_ss is one pose for every
speed (eq. U4), which :func:`speed_independent` checks at other speeds and the speed family
relies on.

The run's own law. A time simulation with saturating creep, load-dependent coefficients or the
flange spring settles elsewhere: the centred-contact creep forces of an uneven vehicle are not
small against mu N (the 0.5 mm radius offset of tests/uneven_cases.py strains the cone bogie's
contacts to ~0.8 of their saturation), so the linear-creep q_ss is not where its oscillations
decay. :func:`run_steady_state` finds the rest pose of the model's own contact forces: Newton on
the forward dynamics at rest (with the normal loads' fixed point, D1-D2, and every dashpot at rest),

    J(q_k) dq = -q_ddot(q_k),   J = d q_ddot / dq  (central differences, h = 1e-7 m or rad),   (U6)

with U2's step halving, until max |M q_ddot| <= rtol W_max as in (U1). With linear creep it is
:func:`steady_state`'s pose (the test holds them equal); a time simulation started there stays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from native_model.vehicle.equations_of_motion import residual, states
from native_model.vehicle.maxwell import steady_states
from native_model.vehicle.model import VehicleModel
from railcore.errors import ContactTableRangeError, ModelError

#: A pose is an equilibrium when max |r| is below this fraction of the largest axle load (N, or
#: N m per m): Newton's convergence, and the check of a linearization's reference pose. The centred
#: pose of a symmetric vehicle meets it with its rounding (~1e-16 of the load).
EQUILIBRIUM_RTOL = 1e-9
#: Newton iterations before giving up (the residual is smooth away from contact jumps, and
#: nearly linear at the mm offsets of an uneven vehicle: 2-4 iterations).
MAX_ITERATIONS = 25
#: A pose whose every coordinate is below this (m, rad) counts as centred in the output.
CENTRED_TOL = 1e-9
#: Central-difference step of (U6)'s Jacobian, m or rad: the forward dynamics is smooth between
#: contact jumps and its rounding is ~1e-13 of the axle load, so h^2 truncation and rounding / h
#: are both ~1e-11 relative.
RUN_JACOBIAN_STEP = 1e-7


@dataclass(frozen=True)
class SteadyState:
    """The steady run of a vehicle at one speed.

    Attributes
    ----------
    q : numpy.ndarray
        The pose q_ss in ``coordinates`` order, m and rad (displacements from the reference pose).
    s : numpy.ndarray
        The yaw dampers' dashpot elongations at rest there, s = d(q_ss), m (``model.dampers``
        order; empty without dampers).
    coordinates : tuple of str
    speed : float
        m/s.
    residual : float
        max |r(q_ss)|, N or N m.
    iterations : int
        Newton steps taken (0: the start was already the steady state).
    tolerance : float
        The convergence threshold on max |r|, N.
    """

    q: np.ndarray
    s: np.ndarray
    coordinates: tuple[str, ...]
    speed: float
    residual: float
    iterations: int
    tolerance: float

    @property
    def centred(self) -> bool:
        """Every coordinate within :data:`CENTRED_TOL` of the reference pose."""
        return bool(np.all(np.abs(self.q) <= CENTRED_TOL))

    @property
    def pose(self) -> dict[str, float]:
        """q_ss by coordinate name (m, rad)."""
        return dict(zip(self.coordinates, self.q.tolist()))

    def of(self, body: str) -> dict[str, float]:
        """The coordinates of one body (``"w1"``) by coordinate (``"y"``), m and rad."""
        return {c.split(".", 1)[1]: v for c, v in self.pose.items() if c.split(".", 1)[0] == body}

    def wheelset_offsets(self) -> dict[str, dict[str, float]]:
        """Per wheelset (``"w1"`` ..): lateral offset ``"y"`` (m), yaw ``"psi"`` (rad) and its roll
        ``"phi"`` (rad) from the contact geometry."""
        return dict(self.wheelsets)

    #: ((name, {"y", "psi", "phi"}), ...) per wheelset
    wheelsets: tuple = ()


def _residual(model: VehicleModel, q, V: float) -> tuple[np.ndarray, np.ndarray]:
    """(r, s): (V2) at rest at pose q with every dashpot at rest (s = d(q))."""
    n = model.n_dof
    z = np.zeros(n)
    s = steady_states(model, states(model, q, z, V)) if model.dampers else None
    return residual(model, q, z, z, V, s=s), (np.zeros(0) if s is None else s)


def equilibrium_tolerance(model: VehicleModel, rtol: float = EQUILIBRIUM_RTOL) -> float:
    """The largest |r| (N, or N m) of an equilibrium of ``model``: ``rtol`` times its largest axle load."""
    return rtol * float(np.max(model.assembly.vehicle.axle_loads))


def centred_offsets(model: VehicleModel) -> dict[str, dict[str, float]]:
    """:meth:`SteadyState.wheelset_offsets` of the centred pose (every offset zero, the roll the
    contact geometry gives at y = 0)."""
    return dict(_wheelset_offsets(model, np.zeros(model.n_dof)))


def _wheelset_offsets(model: VehicleModel, q) -> tuple:
    out = []
    sl = model.slices()
    for p in model.parts:
        if not p.is_wheelset:
            continue
        qb = q[sl[p.body.name]]
        named = dict(zip(p.body.coordinates, qb.tolist()))
        q3 = np.zeros(3)
        q3[list(p.free)] = qb
        _, phi = p.wheelset.kinematics.dependent(q3)
        out.append((p.body.name, {"y": named.get("y", 0.0), "psi": named.get("psi", 0.0), "phi": float(phi)}))
    return tuple(out)


def steady_state(model: VehicleModel, V: float, start=None, rtol: float = EQUILIBRIUM_RTOL,
                 max_iter: int = MAX_ITERATIONS) -> SteadyState:
    """The steady run q_ss at speed ``V`` (m/s) by Newton (U1) on the whole vehicle.

    Parameters
    ----------
    model : VehicleModel
        With linear creep (the linearization's law; ``vehicle_model(case)``).
    V : float
        m/s.
    start : array_like (n_dof,) or dict, optional
        Initial pose (m, rad), an array in ``model.coordinates`` order or a dict by coordinate
        name (the others 0). Default: the centred reference pose.
    rtol : float
        Convergence: max |r| <= rtol times the largest axle load.
    max_iter : int

    Returns
    -------
    SteadyState

    Raises
    ------
    railcore.errors.ModelError
        Newton did not converge in ``max_iter`` steps (naming the iterations, the residual and
        its coordinate), or left a wheelset's contact table (naming the wheelset's y).
    """
    from native_model.vehicle.part_jacobians import part_jacobians

    if model.forces.needs_normal_loads:
        raise ModelError(f"{model.name}: the steady state is found with linear creep (the linearization's law); "
                         f"this model has {model.forces!r} (build it with forces=None)")
    V = float(V)
    if not (np.isfinite(V) and V > 0.0):
        raise ValueError(f"{model.name}: speed must be finite and positive (m/s), got {V!r}")
    q = _start(model, start)
    tol = equilibrium_tolerance(model, rtol)

    def direction(q, values):
        _, K = part_jacobians(model, V, q0=q)
        return -np.linalg.solve(K, values[0])

    q, (r, s), k = _newton(model, V, q, tol, max_iter, _residual, direction, "the steady-state Newton search",
                           "a singular stiffness after {k} iterations (a body without static support?)",
                           table_hint=": the vehicle has no steady run on its treads, or the start is too far from it",
                           show_pose=True)
    return _steady(model, q, s, V, r, k, tol)


def _newton(model: VehicleModel, V: float, q, tol: float, max_iter: int, evaluate, direction, what: str,
            singular: str, table_hint: str = "", show_pose: bool = False):
    """Newton's loop shared by :func:`steady_state` (U1) and :func:`run_steady_state` (U6).

    ``evaluate(model, q, V)`` returns a tuple whose second-to-last entry is the residual (N or N m),
    ``direction(q, values)`` the Newton step from it; each step is damped by :func:`_damped_step`.
    Returns (q, values, iterations) once max |r| <= ``tol``; otherwise ModelError worded with
    ``what`` (the search's name), ``singular`` (the singular matrix, formatted with ``k``),
    ``table_hint`` after a contact table is left, and the last pose if ``show_pose``.
    """
    k = 0
    try:
        values = evaluate(model, q, V)
        while True:
            r = values[-2]
            worst = int(np.argmax(np.abs(r)))
            if abs(r[worst]) <= tol:
                return q, values, k
            if k == max_iter:
                break
            q, values = _damped_step(model, V, q, r, direction(q, values), k, evaluate)
            k += 1
    except ContactTableRangeError as exc:
        raise ModelError(f"{model.name}: {what} at V = {V:g} m/s left a contact table after {k} iterations "
                         f"({exc}){table_hint}") from None
    except np.linalg.LinAlgError:
        raise ModelError(f"{model.name}: {what} at V = {V:g} m/s met " + singular.format(k=k)) from None
    message = (f"{model.name}: {what} did not converge at V = {V:g} m/s: after {max_iter} iterations the largest "
               f"residual is {r[worst]:.6g} (N or N m) in {model.coordinates[worst]} (tolerance {tol:.3g} N)")
    if show_pose:
        message += "; last pose " + ", ".join(f"{c} {v:.6g}" for c, v in zip(model.coordinates, q))
    raise ModelError(message)


def _steady(model: VehicleModel, q, s, V: float, r, k: int, tol: float) -> SteadyState:
    """The converged Newton pose as a SteadyState (r its residual, k the steps taken)."""
    return SteadyState(q=q, s=s, coordinates=model.coordinates, speed=V, residual=float(np.max(np.abs(r))),
                       iterations=k, tolerance=tol, wheelsets=_wheelset_offsets(model, q))


def _damped_step(model: VehicleModel, V: float, q, r, dq, k: int, evaluate=_residual):
    """(q + alpha dq, ``evaluate`` there) with the largest alpha in 1, 1/2, ..., 2^-20 that lowers
    max |r| (eq. U2); ``evaluate(model, q, V)`` returns a tuple whose second-to-last entry is the
    residual (:func:`_residual`'s (r, s), :func:`_at_rest`'s (q_ddot, M q_ddot, s)).

    The contact tables are smooth between their jumps only: a full step that lands beyond a jump
    meets another branch of the contact and Newton cycles between the two. Halving keeps each step
    on a branch where the residual falls; when no step does, the residual is discontinuous there: the
    steady state sits on a contact jump (ModelError naming the wheelset, y and the jump).
    """
    worst = float(np.max(np.abs(r)))
    alpha = 1.0
    for _ in range(21):
        trial = q + alpha * dq
        try:
            values = evaluate(model, trial, V)
        except ContactTableRangeError:
            values = None
        if values is not None and float(np.max(np.abs(values[-2]))) < worst:
            return trial, values
        alpha *= 0.5
    raise ModelError(f"{model.name}: the steady-state Newton search stalled at V = {V:g} m/s after {k} iterations: "
                     f"no step along the Newton direction lowers the largest residual {worst:.6g} (N or N m, in "
                     f"{model.coordinates[int(np.argmax(np.abs(r)))]}). {_near_jump(model, q)}")


def _near_jump(model: VehicleModel, q) -> str:
    """Where the tabulated wheelsets stand against their contact jumps (the usual cause of a stall)."""
    sl = model.slices()
    out = []
    for p in model.parts:
        table = getattr(p.wheelset.kinematics, "table", None) if p.is_wheelset else None
        if table is None or not table.jumps or "y" not in p.body.coordinates:
            continue
        y = float(q[sl[p.body.name]][p.body.coordinates.index("y")])
        j = min(table.jumps, key=lambda j: abs(j.y - y))
        out.append((abs(j.y - y), f"{p.body.name} at y = {y * 1e3:+.4f} mm, {abs(j.y - y) * 1e6:.3g} um from its "
                                   f"{j.side_name} contact jump at {j.y * 1e3:+.4f} mm"))
    if not out:
        return "No wheelset is near a contact jump."
    d, text = min(out)
    return (f"The nearest contact jump: {text}; the residual is discontinuous there, so the vehicle's steady "
            "state sits on the jump (no linearization there) or Newton must start on its branch (start=...)")


def _start(model: VehicleModel, start) -> np.ndarray:
    n = model.n_dof
    if start is None:
        return np.zeros(n)
    if isinstance(start, dict):
        q = np.zeros(n)
        for name, v in start.items():
            if name not in model.coordinates:
                raise ModelError(f"{model.name}: start: unknown coordinate {name!r}; the coordinates are "
                                 f"{', '.join(model.coordinates)}")
            q[model.coordinates.index(name)] = float(v)
        return q
    q = np.array(start, dtype=float)
    if q.shape != (n,):
        raise ModelError(f"{model.name}: start has shape {q.shape}, expected ({n},) in the order {model.coordinates}")
    return q


def speed_independent(model: VehicleModel, steady: SteadyState, speeds) -> float:
    """The largest |r(q_ss)| (N or N m) at the other ``speeds`` (m/s), or ModelError if it exceeds
    the steady state's tolerance: q_ss must be one pose for all of them (eq. U4) for a speed family
    in C0 + C_inv / V + C_lin V form to hold about it."""
    worst = 0.0
    for V in speeds:
        r, _ = _residual(model, steady.q, float(V))
        k = int(np.argmax(np.abs(r)))
        if abs(r[k]) > steady.tolerance:
            raise ModelError(f"{model.name}: the steady state found at V = {steady.speed:g} m/s is not one at "
                             f"V = {V:g} m/s (residual {r[k]:.6g} in {model.coordinates[k]}): it depends on the "
                             "speed, so the linearized family is not C0 + C_inv/V + C_lin V about one pose")
        worst = max(worst, float(abs(r[k])))
    return worst


def _rest_accelerations(model: VehicleModel, q, V: float) -> tuple[np.ndarray, np.ndarray]:
    """(q_ddot, s) of the forward dynamics at rest at pose q, every dashpot at rest (s = d(q))."""
    from native_model.vehicle.dynamics import dynamics

    z = np.zeros(model.n_dof)
    s = steady_states(model, states(model, q, z, V)) if model.dampers else None
    return dynamics(model, q, z, V, s=s).q_ddot, (np.zeros(0) if s is None else s)


def _at_rest(model: VehicleModel, q, V: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q_ddot, M q_ddot, s) at rest at pose q: M q_ddot is the residual in force units (U6)."""
    from native_model.vehicle.part_jacobians import mass_matrix

    qdd, s = _rest_accelerations(model, q, V)
    return qdd, mass_matrix(model, q0=q) @ qdd, s


def run_steady_state(model: VehicleModel, V: float, start=None, rtol: float = EQUILIBRIUM_RTOL,
                     max_iter: int = MAX_ITERATIONS) -> SteadyState:
    """The rest pose of ``model`` with its own contact forces (saturation, load-dependent creep
    coefficients, the flange spring), by Newton on the forward dynamics at rest (U6).

    Parameters
    ----------
    model : VehicleModel
        Any contact-force model (e.g. ``vehicle_model(case, forces=case.contact_forces)``).
    V : float
        m/s.
    start : array_like (n_dof,) or dict, optional
        As :func:`steady_state` (default the centred pose).
    rtol : float
        Convergence: max |M q_ddot| <= rtol times the largest axle load (N, or N m).
    max_iter : int

    Returns
    -------
    SteadyState
        ``residual`` is max |M q_ddot| there.

    Raises
    ------
    railcore.errors.ModelError
        As :func:`steady_state` (no convergence, a contact table left, a singular Jacobian).
    """
    V = float(V)
    if not (np.isfinite(V) and V > 0.0):
        raise ValueError(f"{model.name}: speed must be finite and positive (m/s), got {V!r}")
    q = _start(model, start)
    tol = equilibrium_tolerance(model, rtol)
    n, h = model.n_dof, RUN_JACOBIAN_STEP

    def direction(q, values):
        J = np.empty((n, n))
        for i in range(n):
            e = np.zeros(n)
            e[i] = h
            plus, minus = _rest_accelerations(model, q + e, V)[0], _rest_accelerations(model, q - e, V)[0]
            J[:, i] = (plus - minus) / (2.0 * h)
        return -np.linalg.solve(J, values[0])

    q, (_, r, s), k = _newton(model, V, q, tol, max_iter, _at_rest, direction,
                              "the run's steady-state Newton search", "a singular Jacobian after {k} iterations")
    return _steady(model, q, s, V, r, k, tol)


__all__ = ["CENTRED_TOL", "equilibrium_tolerance", "MAX_ITERATIONS", "EQUILIBRIUM_RTOL", "SteadyState", "run_steady_state",
           "speed_independent", "steady_state"]
