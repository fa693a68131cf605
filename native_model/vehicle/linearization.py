"""Linearization of the vehicle about its centred reference pose, part by part
(``docs/vehicle_model.md``, section "Linearization").

About q = 0, q_dot = 0 (every body centred, the wheelsets spinning at V / r_c),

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

The reference pose is the equilibrium of a laterally symmetric vehicle (the preloads balance the
weights, the centred contact has no creepage); :func:`check_reference_equilibrium` verifies it.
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
from native_model.vehicle.maxwell import damper_rate
from native_model.vehicle.model import VehicleModel, vehicle_model
from railcore.errors import ModelError
from railcore.linear_system import FirstOrderStates, LaurentSpeedFamily, LinearSystem

_H = 1e-30
#: The centred pose counts as an equilibrium when every residual is below this fraction of the
#: largest axle load (N, or N m per m): rounding of the preload sums is ~1e-16 of it.
EQUILIBRIUM_RTOL = 1e-9


def _jacobian(f, n: int) -> np.ndarray:
    """Complex-step Jacobian of f (vector function of an n-vector) at 0."""
    cols = []
    for k in range(n):
        x = np.zeros(n, dtype=complex)
        x[k] = 1j * _H
        cols.append(np.imag(f(x)) / _H)
    return np.column_stack(cols) if cols else np.zeros((0, 0))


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
                         f"largest residual is {r[k]:.6g} (N or N m) in {model.coordinates[k]}. The linearization "
                         "needs the non-centred steady state of this uneven vehicle, found by a Newton search, "
                         "which is not implemented yet")
    return float(abs(r[k]))


def mass_matrix(model: VehicleModel) -> np.ndarray:
    """M = blockdiag(S_b^T I_b S_b) at the reference pose (kg, kg m^2)."""
    n = model.n_dof
    M = np.zeros((n, n))
    for part, s in zip(model.parts, model.slices().values()):
        k = s.stop - s.start
        st = body_state(part, np.zeros(k), np.zeros(k), 1.0)
        M[s, s] = st.S.T @ generalized_inertia(part.chain, st.data) @ st.S
    return M


def _add(C, K, index, f, k):
    """Scatter the complex-step (C, K) of a part f(q, q_dot) of its own k coordinates into rows and
    columns ``index``."""
    ix = np.ix_(index, index)
    z = np.zeros(k)
    K[ix] += _jacobian(lambda x: f(x, z), k)
    C[ix] += _jacobian(lambda x: f(z, x), k)


def _part_jacobians(model: VehicleModel, part, k: int, V: float) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) over its own k coordinates of one body's inertia, gravity and (wheelsets) contact,
    one linkage solve per complex-step column for both."""
    C, K = np.zeros((k, k)), np.zeros((k, k))
    index = np.arange(k)

    def f(q, qd):
        st = body_state(part, q, qd, V)
        r = body_residual(model, part, st, np.zeros(k))
        return r + contact_residual(part, st, V) if part.is_wheelset else r

    _add(C, K, index, f, k)
    return C, K


def _wheelset_key(part):
    """What a wheelset's own (C, K) depends on: equal keys, equal blocks (the contact geometry is
    invariant along the track and gravity along x, so the axle's position does not enter)."""
    w = part.wheelset
    table = getattr(w.kinematics, "table", None)
    return (repr(w.case.wheelset), repr(w.side_creep), repr(w.case.creep), repr(w.forces), w.rolling_radius,
            w.z_ref, type(w.kinematics).__name__, id(table), part.free)


def floating_jacobians(model: VehicleModel) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of the frames' and carbody's inertia and gravity: independent of the speed (they do
    not spin), so a speed family computes them once."""
    n = model.n_dof
    C, K = np.zeros((n, n)), np.zeros((n, n))
    for part, s in zip(model.parts, model.slices().values()):
        if not part.is_wheelset:
            ix = np.ix_(np.arange(s.start, s.stop), np.arange(s.start, s.stop))
            C[ix], K[ix] = _part_jacobians(model, part, s.stop - s.start, 1.0)
    return C, K


def body_jacobians(model: VehicleModel, V: float, floating=None) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of the inertia, gravity and contact parts of (V2) at speed V (m/s), block diagonal.

    Wheelsets with equal parameters (:func:`_wheelset_key`) share one evaluation; ``floating``:
    :func:`floating_jacobians` of the model if already computed.
    """
    C, K = floating_jacobians(model) if floating is None else (floating[0].copy(), floating[1].copy())
    done: dict = {}
    for part, s in zip(model.parts, model.slices().values()):
        if not part.is_wheelset:
            continue
        key = _wheelset_key(part)
        if key not in done:
            done[key] = _part_jacobians(model, part, s.stop - s.start, V)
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


def element_jacobians(model: VehicleModel) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of the force-element parts of (V2): each element over its two bodies' coordinates.

    Independent of the speed: the elements act on the wheelsets' non-spinning frame links, whose
    motion does not involve the spin (the linkage is evaluated at an arbitrary V = 1 m/s).
    """
    n = model.n_dof
    C, K = np.zeros((n, n)), np.zeros((n, n))
    # each complex-step column perturbs one body of the two: the other's state is the reference
    # one, solved once per body (the linkage solve is most of an element's cost)
    reference = {p.body.name: body_state(p, np.zeros(len(p.free)), np.zeros(len(p.free)), 1.0) for p in model.parts}

    perturbed: dict = {}

    def state(part, x, xd):
        if not (np.any(x) or np.any(xd)):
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

        _add(C, K, index, f, index.size)
    return C, K


def damper_jacobians(model: VehicleModel):
    """The Maxwell dampers' part of (Y4): (C, K, first_order).

    C, K (n x n): d(V2)/d(q_dot), d(V2)/dq of the dampers' wrenches at s = 0 (C is zero: the
    force depends on positions and s only; computed, not assumed). ``first_order``: the
    :class:`railcore.linear_system.FirstOrderStates` (F, G, H, E) named after the dampers, or
    None without dampers. Each damper is differentiated by complex step (exact to rounding) over
    its two bodies' coordinates and its own state; like the spring-dampers' parts it does not
    depend on V (the dampers act on frames and carbody, evaluated at V = 1 m/s).
    """
    n, m = model.n_dof, len(model.dampers)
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
        _add(C, K, index, lambda x, xd: force(x, xd, 0.0), k)
        F[index, i] = _jacobian(lambda y: force(z, z, y[0]), 1)[:, 0]
        G[i, index] = _jacobian(lambda x: rate(x, z, 0.0), k)[0]
        H[i, index] = _jacobian(lambda x: rate(z, x, 0.0), k)[0]
        E[i, i] = _jacobian(lambda y: rate(z, z, y[0]), 1)[0, 0]
    return C, K, FirstOrderStates(tuple(d.name for d in model.dampers), F, G, H, E)


def part_jacobians(model: VehicleModel, V: float, elements=None, floating=None) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of (V7) assembled part by part (module docstring), at speed V (m/s).

    ``elements``, ``floating``: :func:`element_jacobians` and :func:`floating_jacobians` of the
    model if already computed (they do not depend on V, so a speed family computes them once).
    """
    C_e, K_e = element_jacobians(model) if elements is None else elements
    C_b, K_b = body_jacobians(model, V, floating)
    return C_b + C_e, K_b + K_e


def full_jacobians(model: VehicleModel, V: float) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of (V7) by complex step on the whole residual (V2): the unstructured reference."""
    n = model.n_dof
    z = np.zeros(n)
    K = _jacobian(lambda q: residual(model, q, z, z, V), n)
    C = _jacobian(lambda qd: residual(model, z, qd, z, V), n)
    return C, K


def linearize(model: VehicleModel, V: float, check: bool = True, elements=None, dampers=None,
              floating=None) -> LinearSystem:
    """M, C(V), K(V) of (V7) at speed V (m/s), about the centred reference pose, with the yaw
    dampers' first-order states (Y4) if the vehicle has any.

    ``check``: verify first that the pose is an equilibrium (:func:`check_reference_equilibrium`).
    ``elements``, ``dampers``, ``floating``: precomputed :func:`element_jacobians`,
    :func:`damper_jacobians`, :func:`floating_jacobians`.
    """
    _require_linear(model)
    if check:
        check_reference_equilibrium(model, V)
    C, K = part_jacobians(model, V, elements, floating)
    C_d, K_d, first_order = damper_jacobians(model) if dampers is None else dampers
    return LinearSystem(M=mass_matrix(model), C=C + C_d, K=K + K_d, coordinates=model.coordinates, speed=float(V),
                        first_order=first_order)


def speed_family(case_or_model, speeds=None) -> LaurentSpeedFamily:
    """The linearized vehicle as a function of speed, C0 + C_inv/V + C_lin V form, with the yaw
    dampers' speed-independent first-order states (Y4).

    Parameters
    ----------
    case_or_model : VehicleModel, or anything :func:`vehicle_model` takes
    speeds : three speeds (m/s), optional
        Where to sample; default 0.5, 1 and 2 times the middle of the case's speed range (as
        :func:`native_model.wheelset.linearization.speed_family`).
    """
    model = case_or_model if isinstance(case_or_model, VehicleModel) else vehicle_model(case_or_model)
    _require_linear(model)
    if speeds is None:
        if model.speed is None:
            raise ValueError(f"{model.name}: a bare vehicle has no speed range; pass speeds")
        V_ref = 0.5 * (model.speed.V_min + model.speed.V_max)
        speeds = (0.5 * V_ref, V_ref, 2.0 * V_ref)
    check_reference_equilibrium(model, speeds[1])
    elements, dampers, floating = element_jacobians(model), damper_jacobians(model), floating_jacobians(model)
    return LaurentSpeedFamily.from_samples(
        lambda V: linearize(model, V, check=False, elements=elements, dampers=dampers, floating=floating),
        speeds=tuple(speeds))


__all__ = ["EQUILIBRIUM_RTOL", "body_jacobians", "check_reference_equilibrium", "damper_jacobians", "element_jacobians",
           "floating_jacobians", "full_jacobians", "linearize", "mass_matrix", "part_jacobians", "speed_family"]
