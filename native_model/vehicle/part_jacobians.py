"""The complex-step Jacobians of the vehicle's equations of motion, part by part
(``docs/vehicle_model.md``, section "Linearization", eq. V7 and Y4).

(V2) is a sum of parts that each depend on few coordinates: the inertia and gravity of body b on
q_b, the contact of wheelset j on q_j, force element e on the coordinates of its two bodies, a yaw
damper on its two bodies and its own state. Each part is differentiated over its own coordinates
only, by complex step (exact to rounding), at its bodies' pose in q0 (default the centred 0), and
scattered into (C, K); :func:`full_jacobians` is the unstructured reference the tests hold it to.
:mod:`.linearization` assembles the linear systems from them, :mod:`.steady_state` Newton's
stiffness.
"""

from __future__ import annotations

import copy

import numpy as np

from native_model.denoc import forward_kinematics, generalized_inertia, natural_orthogonal_complement, world_inertias
from native_model.vehicle.equations_of_motion import (
    body_residual,
    body_state,
    contact_residual,
    damper_residual,
    element_residual,
    residual,
)
from native_model.vehicle.floating_chain import selection
from native_model.vehicle.maxwell import damper_elongation, damper_rate
from native_model.vehicle.model import VehicleModel
from native_model.wheelset.equations_of_motion import joint_map
from railcore.identity_cache import IdentityCache
from railcore.linear_system import FirstOrderStates

_H = 1e-30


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


def _mass_block_direct(part, x0: np.ndarray) -> np.ndarray:
    """S^T I S of one body at its pose x0, its kinematics solved afresh: the exact twin of
    :func:`_mass_block` (positions only: the generalized inertia does not depend on the rates; the
    wheelset's N from its joint map used for I, the same product, not formed twice)."""
    if part.is_wheelset:
        free = list(part.free)
        q3 = np.zeros(3)
        q3[free] = x0
        _, data, N, S = joint_map(part.wheelset, q3)
        S = S[:, free]
        return S.T @ generalized_inertia(part.chain, data, N) @ S
    S = selection(part.free)
    data = part.chain.create_data()
    forward_kinematics(part.chain, data, S @ x0)
    return S.T @ generalized_inertia(part.chain, data) @ S


#: The pose kinematics of a body (its chain's workspace after forward kinematics, N and S) by what
#: they depend on: the wheelset's kinematics object (by identity: the one object a vehicle model
#: shares across a study's samples on a profile pair), the chain's geometry (joint types, axes,
#: origins, mass centres), the free coordinates and the pose. Not the links' masses and inertias,
#: which a study's samples change: :func:`_mass_block` rotates those at every call.
_POSES = IdentityCache(256, "native_model.vehicle.part_jacobians pose kinematics")


def _chain_geometry(chain) -> tuple:
    return (chain.revolute.tobytes(), chain.axes.tobytes(), chain.origins.tobytes(), chain.coms.tobytes())


def _pose_kinematics(part, x0: np.ndarray) -> tuple:
    """(ChainData after forward kinematics, N, S) of one body at its pose x0, as
    :func:`_mass_block_direct` computes them, kept in :data:`_POSES` (read only: not to be changed)."""
    chain, free = part.chain, part.free
    if part.is_wheelset:
        def build():
            q3 = np.zeros(3)
            q3[list(free)] = x0
            _, data, N, S = joint_map(part.wheelset, q3)
            return data, N, S[:, list(free)]

        return _POSES.get((part.wheelset.kinematics,), ("wheelset", _chain_geometry(chain), free, x0.tobytes()),
                          build)

    def build():
        S = selection(free)
        data = chain.create_data()
        forward_kinematics(chain, data, S @ x0)
        return data, natural_orthogonal_complement(chain, data), S

    return _POSES.get((), ("floating", _chain_geometry(chain), free, x0.tobytes()), build)


def _mass_block(part, x0: np.ndarray) -> np.ndarray:
    """S^T I S of one body at its pose x0 (kg, kg m^2): its pose kinematics kept
    (:func:`_pose_kinematics`), its links' inertias rotated into the world by forward kinematics'
    own :func:`~native_model.denoc.world_inertias`, so that the block is :func:`_mass_block_direct`'s
    bit for bit."""
    data, N, S = _pose_kinematics(part, x0)
    own = copy.copy(data)  # the kept positions, this chain's own inertias
    own.inertia_world = np.zeros_like(data.inertia_world)
    return S.T @ generalized_inertia(part.chain, world_inertias(part.chain, own), N) @ S


def _mass_key(part, x0: np.ndarray, reprs: dict | None = None):
    """What a body's mass block depends on: equal keys, equal blocks. A wheelset: its parameters,
    linkage and pose (:func:`_wheelset_key`); a floating body: its mass, inertia, free joints and
    pose, not its position (its chain's joints all sit at the CG, so the DeNOC matrix N and the
    link inertias do not involve the position: the blocks of b1 and b2 are equal bit for bit)."""
    if part.is_wheelset:
        return _wheelset_key(part, x0, reprs)
    link = part.chain.links[-1]
    return ("floating", link.mass, link.inertia.tobytes(), part.free, x0.tobytes())


def mass_matrix(model: VehicleModel, q0=None) -> np.ndarray:
    """M = blockdiag(S_b^T I_b S_b) at the pose ``q0`` (default: the centred reference) (kg, kg m^2).

    Bodies with equal parameters and pose (:func:`_mass_key`: a car's wheelsets, its two frames)
    share one evaluation."""
    n = model.n_dof
    q0 = _base(model, q0)
    M = np.zeros((n, n))
    done: dict = {}
    reprs: dict = {}
    for part, s in zip(model.parts, model.slices().values()):
        key = _mass_key(part, q0[s], reprs)
        if key not in done:
            done[key] = _mass_block(part, q0[s])
        M[s, s] = done[key]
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


def _wheelset_key(part, x0, reprs: dict | None = None):
    """What a wheelset's own (C, K) depends on: equal keys, equal blocks (the contact geometry is
    invariant along the track and gravity along x, so the axle's position does not enter; the
    pose does). ``reprs``: the parameters' reprs by object identity, for one call over a vehicle
    whose wheelsets share their parameter objects (its objects alive meanwhile)."""
    w = part.wheelset
    table = getattr(w.kinematics, "table", None)

    def text(obj):
        if reprs is None:
            return repr(obj)
        hit = reprs.get(id(obj))
        if hit is None or hit[0] is not obj:
            hit = reprs[id(obj)] = (obj, repr(obj))
        return hit[1]

    return (text(w.case.wheelset), text(w.side_creep), text(w.case.creep), text(w.forces), w.rolling_radius,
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
    reprs: dict = {}
    for part, s in zip(model.parts, model.slices().values()):
        if not part.is_wheelset:
            continue
        key = _wheelset_key(part, q0[s], reprs)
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


__all__ = ["body_jacobians", "damper_jacobians", "element_jacobians", "floating_jacobians", "full_jacobians",
           "mass_matrix", "part_jacobians"]
