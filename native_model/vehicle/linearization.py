"""Linearization of the vehicle about its steady run, part by part (``docs/vehicle_model.md``,
sections "Linearization" and "Uneven vehicles: the steady state").

About q = q_ss, q_dot = 0 (the Newton steady state of :mod:`.steady_state`, the wheelsets spinning
at V / r_c; q_ss = 0 for a laterally symmetric vehicle, every body centred),

    M q_ddot + C(V) q_dot + K(V) q = 0,   M = blockdiag(S_b^T I_b S_b),
    C = d(V2)/d(q_dot),   K = d(V2)/dq,                                              (V7)

by complex step (exact to rounding, as :mod:`native_model.wheelset.linearization`). (V2) is a
sum of parts that each depend on few coordinates: the inertia and gravity of body b on q_b, the
contact of wheelset j on q_j, force element e on the coordinates of its two bodies. Each part is
differentiated over its own coordinates only and scattered into (V7): a car (29 coordinates)
costs 2 x (3 per wheelset + 6 or 5 per body + up to 12 per element) part evaluations per speed
instead of 2 x 29 evaluations of the whole vehicle. :func:`full_jacobians` is the
unstructured reference the tests hold it to.

A Maxwell yaw damper (:mod:`.maxwell`) adds its internal state s (the dashpot elongation) and

    M q_ddot + C q_dot + K q + F s = 0,    s_dot = G q + H q_dot + E s,              (Y4)

F = d(V2)/ds, G = d(s_dot)/dq, H = d(s_dot)/d(q_dot), E = d(s_dot)/ds, each damper's over its
two bodies' coordinates and its own state (:func:`damper_jacobians`; its K and C add to (V7)),
carried as the linear system's :class:`railcore.linear_system.FirstOrderStates`.

The centred pose is the equilibrium of a laterally symmetric vehicle (the preloads balance the
weights, the centred contact has no creepage): Newton recognizes it before its first step and every
part is then differentiated at 0, as before (bit for bit). An uneven vehicle's q_ss is not 0: each
part is differentiated at its bodies' pose in q_ss, M taken there, the dampers at rest there (U5).
With linear creep q_ss does not depend on V (U4), so the speed family about it keeps the form
C0 + C_inv/V + C_lin V. :func:`check_reference_equilibrium` is the check of ``steady="centred"``.
"""

from __future__ import annotations

import numpy as np

from native_model.denoc import generalized_inertia
from native_model.vehicle.equations_of_motion import (
    body_residual,
    body_state,
    contact_residual,
    damper_residual,
    element_residual,
    residual,
)
from native_model.vehicle.maxwell import damper_elongation, damper_rate
from native_model.vehicle.model import VehicleModel, vehicle_model
from railcore.errors import ModelError
from railcore.linear_system import FirstOrderStates, LaurentSpeedFamily, LinearSystem

_H = 1e-30
#: The centred pose counts as an equilibrium when every residual is below this fraction of the
#: largest axle load (N, or N m per m): rounding of the preload sums is ~1e-16 of it.
EQUILIBRIUM_RTOL = 1e-9


def _jacobian(f, n: int, x0=None) -> np.ndarray:
    """Complex-step Jacobian of f (vector function of an n-vector) at x0 (default 0)."""
    cols = []
    for k in range(n):
        x = np.zeros(n, dtype=complex) if x0 is None else np.array(x0, dtype=complex)
        x[k] += 1j * _H
        cols.append(np.imag(f(x)) / _H)
    return np.column_stack(cols) if cols else np.zeros((0, 0))


def _base(model: VehicleModel, q0) -> np.ndarray:
    """The pose of the linearization (m, rad; ``model.coordinates`` order): ``q0`` or the centred 0."""
    n = model.n_dof
    if q0 is None:
        return np.zeros(n)
    q0 = np.asarray(q0, dtype=float)
    if q0.shape != (n,):
        raise ValueError(f"{model.name}: the pose has shape {q0.shape}, expected ({n},) in the order "
                         f"{model.coordinates}")
    return q0


def _require_linear(model: VehicleModel) -> None:
    if model.forces.needs_normal_loads:
        raise ModelError(f"{model.name}: the linearization is about the centred pose with linear creep and the "
                         f"vehicle's creep coefficients; this model has {model.forces!r} (build it with forces=None)")


def check_reference_equilibrium(model: VehicleModel, V: float) -> float:
    """The largest |residual| of (V2) at the centred reference pose, N or N m.

    Raises
    ------
    railcore.errors.ModelError
        If it exceeds :data:`EQUILIBRIUM_RTOL` times the largest axle load, naming the
        coordinate: the vehicle's steady state is then not centred.
    """
    n = model.n_dof
    r = residual(model, np.zeros(n), np.zeros(n), np.zeros(n), V)
    k = int(np.argmax(np.abs(r)))
    scale = float(np.max(model.assembly.vehicle.axle_loads))
    if abs(r[k]) > EQUILIBRIUM_RTOL * scale:
        raise ModelError(f"{model.name}: the centred reference pose is not an equilibrium at V = {V:g} m/s: the "
                         f"largest residual is {r[k]:.6g} (N or N m) in {model.coordinates[k]}. Linearize about "
                         "this uneven vehicle's steady state instead (linearize(model, V): a Newton search, "
                         "native_model.vehicle.steady_state)")
    return float(abs(r[k]))


def mass_matrix(model: VehicleModel, q0=None) -> np.ndarray:
    """M = blockdiag(S_b^T I_b S_b) at the pose ``q0`` (default: the centred reference) (kg, kg m^2)."""
    n = model.n_dof
    q0 = _base(model, q0)
    M = np.zeros((n, n))
    for part, s in zip(model.parts, model.slices().values()):
        k = s.stop - s.start
        st = body_state(part, q0[s], np.zeros(k), 1.0)
        M[s, s] = st.S.T @ generalized_inertia(part.chain, st.data) @ st.S
    return M


def _add(C, K, index, f, k, x0=None):
    """Scatter the complex-step (C, K) of a part f(q, q_dot) of its own k coordinates, at the pose x0
    (default 0) and rest, into rows and columns ``index``."""
    ix = np.ix_(index, index)
    z = np.zeros(k)
    q = z if x0 is None else x0
    K[ix] += _jacobian(lambda x: f(x, z), k, x0)
    C[ix] += _jacobian(lambda x: f(q, x), k)


def _part_jacobians(model: VehicleModel, part, k: int, V: float, x0=None) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) over its own k coordinates, at the body's pose x0 (default 0), of one body's inertia,
    gravity and (wheelsets) contact, one linkage solve per complex-step column for both."""
    C, K = np.zeros((k, k)), np.zeros((k, k))
    index = np.arange(k)

    def f(q, qd):
        st = body_state(part, q, qd, V)
        r = body_residual(model, part, st, np.zeros(k))
        return r + contact_residual(part, st, V) if part.is_wheelset else r

    _add(C, K, index, f, k, x0)
    return C, K


def _wheelset_key(part, x0):
    """What a wheelset's own (C, K) depends on: equal keys, equal blocks (the contact geometry is
    invariant along the track and gravity along x, so the axle's position does not enter; the
    pose does)."""
    w = part.wheelset
    table = getattr(w.kinematics, "table", None)
    return (repr(w.case.wheelset), repr(w.side_creep), repr(w.case.creep), repr(w.forces), w.rolling_radius,
            w.z_ref, type(w.kinematics).__name__, id(table), part.free, x0.tobytes())


def floating_jacobians(model: VehicleModel, q0=None) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of the frames' and carbody's inertia and gravity at the pose ``q0`` (default the
    centred reference): independent of the speed (they do not spin), so a speed family computes
    them once."""
    n = model.n_dof
    q0 = _base(model, q0)
    C, K = np.zeros((n, n)), np.zeros((n, n))
    for part, s in zip(model.parts, model.slices().values()):
        if not part.is_wheelset:
            ix = np.ix_(np.arange(s.start, s.stop), np.arange(s.start, s.stop))
            C[ix], K[ix] = _part_jacobians(model, part, s.stop - s.start, 1.0, _pose(q0, s))
    return C, K


def _pose(q0, s):
    """The body's slice of the pose, or None at the centred reference (the unshifted evaluation, so
    that a symmetric vehicle's matrices stay bit for bit those about 0)."""
    x0 = q0[s]
    return x0 if np.any(x0) else None


def body_jacobians(model: VehicleModel, V: float, floating=None, q0=None) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of the inertia, gravity and contact parts of (V2) at speed V (m/s) and pose ``q0``
    (default the centred reference), block diagonal.

    Wheelsets with equal parameters and pose (:func:`_wheelset_key`) share one evaluation;
    ``floating``: :func:`floating_jacobians` of the model at ``q0`` if already computed.
    """
    q0 = _base(model, q0)
    C, K = floating_jacobians(model, q0) if floating is None else (floating[0].copy(), floating[1].copy())
    done: dict = {}
    for part, s in zip(model.parts, model.slices().values()):
        if not part.is_wheelset:
            continue
        key = _wheelset_key(part, q0[s])
        if key not in done:
            done[key] = _part_jacobians(model, part, s.stop - s.start, V, _pose(q0, s))
        ix = np.ix_(np.arange(s.start, s.stop), np.arange(s.start, s.stop))
        C[ix], K[ix] = done[key]
    return C, K


def _element_coordinates(model: VehicleModel, element):
    """(lower part, upper part or None, number of lower coordinates, vehicle indices of the lower
    then the upper body's coordinates) of a two-body element (spring-damper or damper)."""
    sl = model.slices()
    lower = model.part(element.lower)
    upper = None if element.upper is None else model.part(element.upper)
    s_l = sl[lower.body.name]
    index = np.arange(s_l.start, s_l.stop)
    if upper is not None:
        s_u = sl[upper.body.name]
        index = np.concatenate([index, np.arange(s_u.start, s_u.stop)])
    return lower, upper, s_l.stop - s_l.start, index


def element_jacobians(model: VehicleModel, q0=None) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of the force-element parts of (V2) at the pose ``q0`` (default the centred
    reference): each element over its two bodies' coordinates.

    Independent of the speed: the elements act on the wheelsets' non-spinning frame links, whose
    motion does not involve the spin (the linkage is evaluated at an arbitrary V = 1 m/s).
    """
    n = model.n_dof
    q0 = _base(model, q0)
    sl = model.slices()
    C, K = np.zeros((n, n)), np.zeros((n, n))
    # each complex-step column perturbs one body of the two: the other's state is the reference
    # one, solved once per body (the linkage solve is most of an element's cost)
    zero = {p.body.name: np.zeros(len(p.free)) for p in model.parts}
    pose = {p.body.name: q0[sl[p.body.name]] for p in model.parts}
    reference = {p.body.name: body_state(p, pose[p.body.name], zero[p.body.name], 1.0) for p in model.parts}

    perturbed: dict = {}

    def state(part, x, xd):
        if not (np.any(x != pose[part.body.name]) or np.any(xd)):
            return reference[part.body.name]
        # a body carries several elements (a frame six): its perturbed states are solved once and
        # shared by all of them, not once per element
        key = (part.body.name, x.tobytes(), xd.tobytes())
        if key not in perturbed:
            perturbed[key] = body_state(part, x, xd, 1.0)
        return perturbed[key]

    for e, element in enumerate(model.elements):
        lower, upper, n_l, index = _element_coordinates(model, element)

        def f(x, xd, lower=lower, upper=upper, e=e, n_l=n_l):
            sides_l = (lower, state(lower, x[:n_l], xd[:n_l]))
            sides_u = None if upper is None else (upper, state(upper, x[n_l:], xd[n_l:]))
            r_l, r_u = element_residual(model, e, sides_l, sides_u)
            return r_l if r_u is None else np.concatenate([r_l, r_u])

        _add(C, K, index, f, index.size, q0[index] if np.any(q0[index]) else None)
    return C, K


def damper_jacobians(model: VehicleModel, q0=None):
    """The Maxwell dampers' part of (Y4): (C, K, first_order).

    C, K (n x n): d(V2)/d(q_dot), d(V2)/dq of the dampers' wrenches at s = 0 (C is zero: the
    force depends on positions and s only; computed, not assumed). ``first_order``: the
    :class:`railcore.linear_system.FirstOrderStates` (F, G, H, E) named after the dampers, or
    None without dampers. Each damper is differentiated by complex step (exact to rounding) over
    its two bodies' coordinates and its own state; like the spring-dampers' parts it does not
    depend on V (the dampers act on frames and carbody, evaluated at V = 1 m/s).

    ``q0``: the pose (default the centred reference); each dashpot is at its steady elongation
    there, s_0 = d(q0) (no force, s_dot = 0: ``docs/vehicle_model.md``, U5).
    """
    n, m = model.n_dof, len(model.dampers)
    q0 = _base(model, q0)
    C, K = np.zeros((n, n)), np.zeros((n, n))
    if m == 0:
        return C, K, None
    F, G, H, E = np.zeros((n, m)), np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, m))
    for i, damper in enumerate(model.dampers):
        lower, upper, n_l, index = _element_coordinates(model, damper)
        k = index.size

        def sides(x, xd, lower=lower, upper=upper, n_l=n_l):
            lo = (lower, body_state(lower, x[:n_l], xd[:n_l], 1.0))
            return lo, None if upper is None else (upper, body_state(upper, x[n_l:], xd[n_l:], 1.0))

        def force(x, xd, s, i=i):
            r_l, r_u = damper_residual(model, i, *sides(x, xd), s)
            return r_l if r_u is None else np.concatenate([r_l, r_u])

        def rate(x, xd, s, i=i, damper=damper):
            lo, up = sides(x, xd)
            up = None if up is None else (up[0], up[1].data)
            return np.atleast_1d(damper_rate(damper, (lo[0], lo[1].data), up, s))

        z = np.zeros(k)
        x0 = q0[index] if np.any(q0[index]) else None
        p = z if x0 is None else x0
        s0 = 0.0 if x0 is None else float(np.real(damper_elongation(damper, *(
            (side[0], side[1].data) if side is not None else None for side in sides(p, z)))[0]))
        _add(C, K, index, lambda x, xd: force(x, xd, s0), k, x0)
        F[index, i] = _jacobian(lambda y: force(p, z, y[0]), 1, None if x0 is None else [s0])[:, 0]
        G[i, index] = _jacobian(lambda x: rate(x, z, s0), k, x0)[0]
        H[i, index] = _jacobian(lambda x: rate(p, x, s0), k)[0]
        E[i, i] = _jacobian(lambda y: rate(p, z, y[0]), 1, None if x0 is None else [s0])[0, 0]
    return C, K, FirstOrderStates(tuple(d.name for d in model.dampers), F, G, H, E)


def part_jacobians(model: VehicleModel, V: float, elements=None, floating=None, q0=None) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of (V7) assembled part by part (module docstring), at speed V (m/s) and pose ``q0``
    (default the centred reference).

    ``elements``, ``floating``: :func:`element_jacobians` and :func:`floating_jacobians` of the
    model at ``q0`` if already computed (they do not depend on V, so a speed family computes them once).
    """
    C_e, K_e = element_jacobians(model, q0) if elements is None else elements
    C_b, K_b = body_jacobians(model, V, floating, q0)
    return C_b + C_e, K_b + K_e


def full_jacobians(model: VehicleModel, V: float, q0=None, s0=None) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of (V7) by complex step on the whole residual (V2) at the pose ``q0`` (default the
    centred reference) and dashpot elongations ``s0`` (default 0): the unstructured reference."""
    n = model.n_dof
    z = np.zeros(n)
    q0 = _base(model, q0)
    K = _jacobian(lambda q: residual(model, q, z, z, V, s=s0), n, q0 if np.any(q0) else None)
    C = _jacobian(lambda qd: residual(model, q0, qd, z, V, s=s0), n)
    return C, K


def linearize(model: VehicleModel, V: float, check: bool = True, elements=None, dampers=None,
              floating=None, steady=None) -> LinearSystem:
    """M, C(V), K(V) of (V7) at speed V (m/s) about the vehicle's steady run, with the yaw dampers'
    first-order states (Y4) if the vehicle has any.

    ``steady``: the :class:`native_model.vehicle.steady_state.SteadyState` to linearize about;
    default: found by Newton from the centred pose (:func:`~native_model.vehicle.steady_state.steady_state`;
    a symmetric vehicle's is the centred pose, recognized before the first step, and the matrices
    are those about 0 bit for bit). ``steady="centred"``: about the centred pose, which must then
    be an equilibrium (``check``: :func:`check_reference_equilibrium`). ``elements``, ``dampers``,
    ``floating``: precomputed :func:`element_jacobians`, :func:`damper_jacobians`,
    :func:`floating_jacobians` at the same pose.
    """
    _require_linear(model)
    if isinstance(steady, str):
        if steady != "centred":
            raise ValueError(f"steady: got {steady!r}; expected a SteadyState, None or 'centred'")
        if check:
            check_reference_equilibrium(model, V)
        q0 = None
    else:
        if steady is None:
            from native_model.vehicle.steady_state import steady_state

            steady = steady_state(model, V)
        q0 = steady.q if np.any(steady.q) else None
    C, K = part_jacobians(model, V, elements, floating, q0)
    C_d, K_d, first_order = damper_jacobians(model, q0) if dampers is None else dampers
    return LinearSystem(M=mass_matrix(model, q0), C=C + C_d, K=K + K_d, coordinates=model.coordinates,
                        speed=float(V), first_order=first_order)


def speed_family(case_or_model, speeds=None, steady=None) -> LaurentSpeedFamily:
    """The linearized vehicle as a function of speed, C0 + C_inv/V + C_lin V form, about its steady
    run, with the yaw dampers' speed-independent first-order states (Y4).

    Parameters
    ----------
    case_or_model : VehicleModel, or anything :func:`vehicle_model` takes
    speeds : three speeds (m/s), optional
        Where to sample; default 0.5, 1 and 2 times the middle of the case's speed range (as
        :func:`native_model.wheelset.linearization.speed_family`).
    steady : SteadyState or "centred", optional
        The pose of the family; default: the Newton steady state at the middle sample speed
        (:func:`native_model.vehicle.steady_state.steady_state`), checked to be the steady state at
        the other two as well (eq. U4: with linear creep it does not depend on V, so the family
        about it keeps its Laurent form, which ``from_samples`` checks at a fourth speed).
    """
    from native_model.vehicle.steady_state import speed_independent, steady_state

    model = case_or_model if isinstance(case_or_model, VehicleModel) else vehicle_model(case_or_model)
    _require_linear(model)
    if speeds is None:
        if model.speed is None:
            raise ValueError(f"{model.name}: a bare vehicle has no speed range; pass speeds")
        V_ref = 0.5 * (model.speed.V_min + model.speed.V_max)
        speeds = (0.5 * V_ref, V_ref, 2.0 * V_ref)
    if isinstance(steady, str):
        if steady != "centred":
            raise ValueError(f"steady: got {steady!r}; expected a SteadyState, None or 'centred'")
        check_reference_equilibrium(model, speeds[1])
        q0 = None
    else:
        steady = steady_state(model, speeds[1]) if steady is None else steady
        speed_independent(model, steady, (speeds[0], speeds[2]))
        q0 = steady.q if np.any(steady.q) else None
    elements, dampers, floating = element_jacobians(model, q0), damper_jacobians(model, q0), floating_jacobians(model, q0)
    M = mass_matrix(model, q0)

    def at(V):
        C, K = part_jacobians(model, V, elements, floating, q0)
        return LinearSystem(M=M, C=C + dampers[0], K=K + dampers[1], coordinates=model.coordinates, speed=float(V),
                            first_order=dampers[2])

    return LaurentSpeedFamily.from_samples(at, speeds=tuple(speeds))


__all__ = ["EQUILIBRIUM_RTOL", "body_jacobians", "check_reference_equilibrium", "damper_jacobians", "element_jacobians",
           "floating_jacobians", "full_jacobians", "linearize", "mass_matrix", "part_jacobians", "speed_family"]
