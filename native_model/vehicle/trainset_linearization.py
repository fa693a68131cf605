"""A trainset's linear system block by block: each car's own linearization and the couplers' exact
linear contribution, assembled sparse (``docs/trainsets.md``, "Large N", eqs. T11-T13).

The dense path linearizes the whole trainset as one vehicle (:func:`native_model.vehicle.
compiled_linearization.compiled_speed_family` on the merged forest: O(N) kernel calls of O(N)
cost each, then a dense O(N^2) family and O(N^3) eigenproblems). But a coupler joins only two
carbodies and carries no preload, and a car's bodies, elements and contacts do not depend on where
the car stands along the track, so

    K(V) = blockdiag_i K_i(V) + sum_k K_k^cpl,    C(V) = blockdiag_i C_i(V) + sum_k C_k^cpl,
    M = blockdiag_i M_i                                                                  (T11)

with K_i, C_i, M_i car i's own family (cars equal in every value share one linearization, the
compiled one of :mod:`native_model.vehicle.compiled_linearization`) and the couplers' blocks exact:
the point P of a carbody at the arm a moves, to first order about the reference (R = I + [theta]x,
theta = (phi, chi, psi), eq. V1 at zero angles), by

    u_P = d + theta x a = J_P q_c,   J_P = [e_x, e_y, e_z, e_x x a, e_y x a, e_z x a]
    (the columns of the carbody's coordinates)                                           (T12)

and law (A1) between the pivots' points (:func:`railcore.vehicle_assembly.spring_damper_force`,
evaluated on the unit columns: it is linear, and a coupler has no preload, so no geometric
stiffness) gives with D = [-J_P(front), J_Q(rear)] the generalized forces Q = D^T f, i.e.

    K^cpl = -dQ/dq = D^T diag(k) D,   C^cpl = D^T diag(c) D                              (T13)

(T4 of the coupler's own derivation). An inter-car yaw damper (law A2,
:func:`~railcore.vehicle_assembly.maxwell_force`, :func:`~railcore.vehicle_assembly.maxwell_rate`)
adds one state with F = -dQ/ds, G = ds'/dq, E = ds'/ds (H = 0) from d = e . D q. The centred pose
must be every car's equilibrium (a laterally symmetric car, as the couplers then carry nothing):
an uneven car is refused by name (its steady state would load the couplers).

``tests/test_trainset_sparse.py`` holds the assembled A(V) to the dense whole-trainset compiled
family entry by entry (N = 2, 3, with inter-car yaw dampers).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

from railcore.errors import ModelError
from railcore.geometry.cone_knife_edge import cross3
from railcore.linear_system import LaurentSpeedFamily
from railcore.sparse_critical_speed import (
    DEFAULT_K,
    DEFAULT_MERGE,
    DEFAULT_SEED_DEPTH,
    SparseLaurentFamily,
    find_critical_speeds_cms,
    find_critical_speeds_sparse,
    merged_frequencies,
)
from railcore.trainset import car_prefix, trainset_vehicle
from railcore.vehicle_assembly import (
    assemble_trainset,
    coupler_dampers,
    coupler_elements,
    maxwell_force,
    maxwell_rate,
    spring_damper_force,
)

#: The rigid-body coordinates of a floating body and the direction each moves a body point (T12).
_TRANSLATION = {"x": 0, "y": 1, "z": 2}
_ROTATION = {"phi": 0, "chi": 1, "psi": 2}
_UNIT = np.eye(3)


def point_jacobian(body, arm) -> np.ndarray:
    """J_P (3 x n_b) of (T12): the first-order displacement of the point at ``arm`` (m, from the CG,
    vehicle axes) per unit coordinate of the floating ``body`` (:class:`railcore.vehicle_assembly.Body`,
    a frame or carbody), in its coordinate order (m/m, m/rad)."""
    arm = np.asarray(arm, dtype=float)
    J = np.zeros((3, len(body.coordinates)))
    for j, c in enumerate(body.coordinates):
        if c in _TRANSLATION:
            J[_TRANSLATION[c], j] = 1.0
        elif c in _ROTATION:
            J[:, j] = cross3(_UNIT[_ROTATION[c]], arm)  # not np.cross: 0.4 ms a call, 1800 calls for 100 cars
        else:
            raise ModelError(f"body {body.name}: coordinate {c!r} is not a floating body's")
    return J


@dataclass(frozen=True)
class CouplerBlocks:
    """The couplers' linear contribution (T13) in the trainset's coordinates.

    Attributes
    ----------
    K, C : scipy.sparse.csr_matrix (n, n)
        N/m (N m/rad) and N s/m (N m s/rad).
    names : tuple of str
        The inter-car yaw dampers' states (after the cars' own dampers).
    F : scipy.sparse.csr_matrix (n, m_c)
    G : scipy.sparse.csr_matrix (m_c, n)
    E : ndarray (m_c,)
        The dampers' first-order blocks (H = 0): F in N/m, G and E in 1/s.
    front_car : tuple of int
        Each damper state's coupler's front car (1-based): the component it joins (T14).
    """

    K: sp.csr_matrix
    C: sp.csr_matrix
    names: tuple
    F: sp.csr_matrix
    G: sp.csr_matrix
    E: np.ndarray
    front_car: tuple = ()


def coupler_blocks(assembly) -> CouplerBlocks:
    """(T13) for every coupler of the trainset ``assembly`` (:func:`railcore.vehicle_assembly.
    assemble_trainset`), from its elements' geometry and the laws A1, A2."""
    vehicle = assembly.vehicle
    n = assembly.n_dof
    slices = assembly.slices()
    bodies = {b.name: b for b in assembly.bodies}
    Kr, Kc, Kv, Cv = [], [], [], []
    F_rows, F_cols, F_vals, G_rows, G_cols, G_vals, E, names = [], [], [], [], [], [], [], []
    front_car = []
    for c in vehicle.couplers:
        front, rear = bodies[f"c{c.index}.c"], bodies[f"c{c.index + 1}.c"]
        cols = np.concatenate([np.arange(slices[front.name].start, slices[front.name].stop),
                               np.arange(slices[rear.name].start, slices[rear.name].stop)])
        zero3 = np.zeros(3)
        for e in coupler_elements(c, front, rear):
            if np.any(e.preload):
                raise ModelError(f"{e.name}: a preloaded coupler element has a geometric stiffness that (T13) "
                                 "leaves out")
            D = np.hstack([-point_jacobian(front, e.arm_upper), point_jacobian(rear, e.arm_lower)])
            # the law on the unit columns (linear, no preload): the force on the rear car's point per
            # unit relative displacement, and per unit relative velocity
            fk = np.column_stack([spring_damper_force(e, D[:, j], zero3, zero3, zero3) for j in range(D.shape[1])])
            fc = np.column_stack([spring_damper_force(e, zero3, zero3, D[:, j], zero3) for j in range(D.shape[1])])
            Kb, Cb = -(D.T @ fk), -(D.T @ fc)  # Q = D^T f, K = -dQ/dq
            r, cc = np.meshgrid(cols, cols, indexing="ij")
            Kr.append(r.ravel())
            Kc.append(cc.ravel())
            Kv.append(Kb.ravel())
            Cv.append(Cb.ravel())
        for dmp in coupler_dampers(c, front, rear):
            i = len(names)
            names.append(dmp.name)
            front_car.append(int(c.index))
            D = np.hstack([-point_jacobian(front, dmp.arm_upper), point_jacobian(rear, dmp.arm_lower)])
            dq = dmp.axis @ D  # d = e . D q
            f_d = maxwell_force(dmp, 1.0, 0.0)  # per unit elongation (s = 0)
            f_s = maxwell_force(dmp, 0.0, 1.0)  # per unit dashpot elongation
            Kb = -np.outer(D.T @ f_d, dq)
            r, cc = np.meshgrid(cols, cols, indexing="ij")
            Kr.append(r.ravel())
            Kc.append(cc.ravel())
            Kv.append(Kb.ravel())
            Cv.append(np.zeros(Kb.size))
            F_rows += list(cols)
            F_cols += [i] * cols.size
            F_vals += list(-(D.T @ f_s))
            G_rows += [i] * cols.size
            G_cols += list(cols)
            G_vals += list(maxwell_rate(dmp, 1.0, 0.0) * dq)
            E.append(maxwell_rate(dmp, 0.0, 1.0))
    rows = np.concatenate(Kr) if Kr else np.zeros(0, int)
    cols = np.concatenate(Kc) if Kc else np.zeros(0, int)
    K = sp.csr_matrix((np.concatenate(Kv) if Kv else np.zeros(0), (rows, cols)), shape=(n, n))
    C = sp.csr_matrix((np.concatenate(Cv) if Cv else np.zeros(0), (rows, cols)), shape=(n, n))
    m = len(names)
    F = sp.csr_matrix((F_vals, (F_rows, F_cols)), shape=(n, m))
    G = sp.csr_matrix((G_vals, (G_rows, G_cols)), shape=(m, n))
    return CouplerBlocks(K, C, tuple(names), F, G, np.array(E, dtype=float), tuple(front_car))


@dataclass(frozen=True)
class TrainsetLinearizationInfo:
    """What :func:`trainset_sparse_family` did.

    Attributes
    ----------
    distinct_cars : int
        Car linearizations computed (equal cars share one).
    car_of : tuple of int
        For each car, the index of the linearization it uses.
    seconds : dict
        Wall time of the parts: ``"cars"`` (linearizations), ``"assembly"`` (couplers and the sparse
        state matrix), s.
    families : tuple of LaurentSpeedFamily
        The distinct cars' own families.
    """

    distinct_cars: int
    car_of: tuple
    seconds: dict
    families: tuple = field(default=(), repr=False)


def _car_families(case, speeds):
    """One compiled family per distinct car (equal vehicles share), about the centred pose."""
    from native_model.vehicle.compiled_linearization import compiled_speed_family
    from native_model.vehicle.model import vehicle_model

    distinct, families, car_of = [], [], []
    for i, car in enumerate(case.vehicle.cars, start=1):
        for j, other in enumerate(distinct):
            try:
                same = car == other
            except (ValueError, TypeError):  # arrays inside: compare by identity only
                same = car is other
            if same:
                car_of.append(j)
                break
        else:
            try:
                fam = compiled_speed_family(vehicle_model(car), reference="centred", speeds=speeds)
            except ModelError as exc:
                raise ModelError(f"{case.name}: car c{i}: the block assembly (T11) needs every car centred at rest "
                                 f"(the couplers then carry nothing): {exc}") from exc
            distinct.append(car)
            families.append(fam)
            car_of.append(len(families) - 1)
    return families, tuple(car_of)


def trainset_sparse_family(case, speeds=None, *, info: bool = False):
    """The trainset's :class:`railcore.sparse_critical_speed.SparseLaurentFamily` (T6) by (T11)-(T13).

    Parameters
    ----------
    case : railcore.trainset.TrainsetCase
    speeds : three speeds (m/s), optional
        The cars' Laurent sample speeds (default as the dense family: 0.5, 1, 2 times the middle of
        the case's speed range).
    info : bool
        Also return a :class:`TrainsetLinearizationInfo`.

    Returns
    -------
    SparseLaurentFamily (state [q; q'; s] in the dense trainset family's order: the cars'
    coordinates car by car, then the cars' dampers car by car, then the couplers'), or
    (family, info).

    Raises
    ------
    railcore.errors.ModelError
        A car that the compiled linearization refuses, or that is not centred at rest.
    """
    if getattr(case, "model", None) != "trainset":
        raise ModelError(f"{getattr(case, 'name', case)!r}: the block assembly is for trainsets (model 'trainset')")
    if speeds is None:
        V_ref = 0.5 * (case.speed.V_min + case.speed.V_max)
        speeds = (0.5 * V_ref, V_ref, 2.0 * V_ref)
    t0 = time.perf_counter()
    families, car_of = _car_families(case, tuple(speeds))
    t1 = time.perf_counter()
    family = assemble_sparse_family(assemble_trainset(case.vehicle, case.kinematics), families, car_of)
    if not info:
        return family
    t2 = time.perf_counter()
    return family, TrainsetLinearizationInfo(len(families), car_of, {"cars": t1 - t0, "assembly": t2 - t1},
                                             tuple(families))


def assemble_sparse_family(assembly, families, car_of) -> SparseLaurentFamily:
    """(T11)-(T13): the cars' families ``families[car_of[i]]`` (one per car of the trainset
    ``assembly``, in train order) and the couplers' blocks as one sparse A(V) (T6)."""
    n = assembly.n_dof
    cpl = coupler_blocks(assembly)
    n_car = [families[j].n_dof for j in car_of]
    m_car = [0 if families[j].first_order is None else families[j].first_order.n_states for j in car_of]
    q0 = np.concatenate([[0], np.cumsum(n_car)]).astype(int)
    s0 = np.concatenate([[0], np.cumsum(m_car)]).astype(int)
    N = 2 * n + int(s0[-1]) + len(cpl.names)
    if q0[-1] != n:
        raise AssertionError(f"the cars' families have {q0[-1]} coordinates, the trainset {n}")
    minv = [np.linalg.inv(f.M) for f in families]  # a car's M: 29 x 29, block-diagonal per body
    terms = {0: [], 1: [], 2: []}  # (rows, cols, values) of A0, A_inv, A_lin

    def put(t, rows, cols, X):
        r, c = np.meshgrid(rows, cols, indexing="ij")
        terms[t].append((r.ravel(), c.ravel(), np.asarray(X).ravel()))

    mass_blocks = []
    for i, j in enumerate(car_of):
        f, Mi = families[j], minv[j]
        rq = np.arange(q0[i], q0[i + 1])
        mass_blocks.append((slice(int(q0[i]), int(q0[i + 1])), f.M))
        for t, (Kt, Ct) in enumerate(((f.K0, f.C0), (f.K_inv, f.C_inv), (f.K_lin, f.C_lin))):
            put(t, n + rq, np.concatenate([rq, n + rq]), -Mi @ np.hstack([Kt, Ct]))  # the q'' rows
        terms[0].append((rq, n + rq, np.ones(rq.size)))  # d/dt q = q'
        fo = f.first_order
        if fo is not None:
            rs = 2 * n + int(s0[i]) + np.arange(fo.n_states)
            for rows, cols, X in ((n + rq, rs, -Mi @ fo.F), (rs, rq, fo.G), (rs, n + rq, fo.H), (rs, rs, fo.E)):
                put(0, rows, cols, X)
    Minv = sp.block_diag([minv[j] for j in car_of], format="csr")
    # the couplers: speed-independent, all in A0 (T13)
    blocks = [(-(Minv @ cpl.K), n, 0), (-(Minv @ cpl.C), n, n)]
    if cpl.names:
        mc0 = 2 * n + int(s0[-1])
        blocks += [(-(Minv @ cpl.F), n, mc0), (cpl.G, mc0, 0), (sp.diags(cpl.E), mc0, mc0)]
    for X, r0, c0 in blocks:
        X = sp.coo_matrix(X)
        terms[0].append((r0 + X.row, c0 + X.col, X.data))
    parts = []
    for t in (0, 1, 2):
        r = np.concatenate([x[0] for x in terms[t]])
        c = np.concatenate([x[1] for x in terms[t]])
        v = np.concatenate([x[2] for x in terms[t]])
        A = sp.csr_matrix((v, (r, c)), shape=(N, N))  # duplicates summed: a car's block + its couplers'
        A.eliminate_zeros()
        parts.append(A)
    # the components of the mode synthesis (T14): car i's q, q', s and the dampers of the coupler behind it
    mc0 = 2 * n + int(s0[-1])
    components = []
    for i in range(len(car_of)):
        rq = np.arange(q0[i], q0[i + 1])
        own = [rq, n + rq, 2 * n + np.arange(s0[i], s0[i + 1])]
        own.append(mc0 + np.array([d for d, c in enumerate(cpl.front_car) if c == i + 1], dtype=np.int64))
        components.append(np.concatenate(own).astype(np.int64))
    return SparseLaurentFamily(parts[0], parts[1], parts[2], assembly.coordinates, tuple(mass_blocks),
                               tuple(components))


def _sub_train(case, i: int):
    """The sub-train that seeds car ``i``'s clusters: min(N, 3) copies of car i joined by the
    couplers next to it in the train (renumbered), as a TrainsetVehicle."""
    v = case.vehicle
    N = v.n_cars
    if N == 1:
        return trainset_vehicle([v.cars[0]], [])
    ahead = v.couplers[i - 2] if i > 1 else v.couplers[0]
    behind = v.couplers[i - 1] if i < N else v.couplers[-1]
    couplers = [replace(ahead, index=1)] + ([replace(behind, index=2)] if N > 2 else [])
    return trainset_vehicle([v.cars[i - 1]] * len(couplers + [None]), couplers)


def trainset_seeds(case, info: TrainsetLinearizationInfo, *, depth: float = DEFAULT_SEED_DEPTH,
                   merge: float = DEFAULT_MERGE):
    """``seeds(V)`` for :func:`railcore.sparse_critical_speed.find_critical_speeds_sparse`: the
    frequencies of the least-damped eigenvalues (Re > -depth, 1/s) of each distinct car alone and of
    its sub-train (min(N, 3) copies joined by its neighbouring couplers: the couplers' effect on
    the carbody modes and the train's ends), dense, merged within ``merge`` rad/s (T7)."""
    small = []
    for j in range(info.distinct_cars):
        i = info.car_of.index(j) + 1
        sub = _sub_train(case, i)
        small.append(info.families[j])
        small.append(assemble_sparse_family(assemble_trainset(sub, case.kinematics), info.families,
                                            (j,) * sub.n_cars))

    def seeds(V: float):
        lam = np.concatenate([np.linalg.eigvals(f.state_matrix(V) if isinstance(f, LaurentSpeedFamily)
                                                else f.dense_state_matrix(V)) for f in small])
        return merged_frequencies(lam, depth=depth, merge=merge)

    return seeds


def trainset_critical_speed(case, *, n_scan: int = 8, k: int = DEFAULT_K, tol: float = 1e-6, progress=None,
                            method: str = "cms"):
    """The trainset's linear critical speed(s) on the sparse path: (T11)-(T13) and the least-damped
    search, ``method`` "cms" (the component mode synthesis and balanced block refinement, T14-T17)
    or "arnoldi" (the seeded shift-invert Arnoldi search, T7-T10, its twin; ``k`` its eigenvalues
    per shift).

    Returns
    -------
    (railcore.critical_speed.CriticalSpeedResult, SparseLaurentFamily, TrainsetLinearizationInfo)
    """
    if method not in ("cms", "arnoldi"):
        raise ValueError(f"method: got {method!r}, expected 'cms' or 'arnoldi'")
    family, info = trainset_sparse_family(case, info=True)
    s = case.speed
    pair = ("c1.w1.y", "c1.w1.psi")
    if method == "cms":
        result = find_critical_speeds_cms(family, s.V_min, s.V_max, n_scan=n_scan, tol=tol, coordinate_pair=pair,
                                          progress=progress)
    else:
        result = find_critical_speeds_sparse(family, s.V_min, s.V_max, seeds=trainset_seeds(case, info),
                                             n_scan=n_scan, k=k, tol=tol, coordinate_pair=pair, progress=progress)
    return result, family, info


def car_slices(case) -> dict:
    """Each car's coordinates in the trainset's q (``"c1"`` -> slice)."""
    assembly = assemble_trainset(case.vehicle, case.kinematics)
    out, start = {}, 0
    for i in range(1, case.vehicle.n_cars + 1):
        pre = car_prefix(i)
        k = sum(len(b.coordinates) for b in assembly.bodies if b.name.startswith(pre))
        out[f"c{i}"] = slice(start, start + k)
        start += k
    return out


__all__ = ["CouplerBlocks", "TrainsetLinearizationInfo", "assemble_sparse_family", "car_slices", "coupler_blocks",
           "point_jacobian", "trainset_critical_speed", "trainset_seeds", "trainset_sparse_family"]
