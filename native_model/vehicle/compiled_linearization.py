"""The vehicle's speed family from its compiled forward dynamics: central differences of the
numba kernel instead of a Python complex step (``docs/vehicle_model.md``, "Linearization",
eqs. V8-V11).

:func:`native_model.vehicle.linearization.speed_family` differentiates the residual (V2) part by
part by complex step in Python (exact to rounding, 0.5 s for a car). Here the same equations are
evaluated by the compiled vehicle's forward dynamics (:mod:`native_model.vehicle.compiled_kernels`,
``_vdynamics``: q'' = a(q, q', V) at ~60 us per call on a lightly loaded core) and differentiated by central differences
about a reference state x_0 = (q_0, 0), an equilibrium (a(x_0) = 0), so that

    K(V) = -M da/dq,    C(V) = -M da/dq'                                                (V8)

(r = M (q'' - a) with q'' = a = 0 at x_0: the dM/dq terms multiply q'' and drop out).

Each column by the cheapest stencil that is exact or accurate to rounding for it (measured column
by column against the complex-step family; ``docs/vehicle_model.md``, "Fast linearization and
search"):

* Velocity columns: at fixed q, a is a polynomial of degree 2 in q' (linear creep: creepages
  linear in the slip velocities; gyroscopic and convective terms at most quadratic), so the
  two-point central difference is exact to rounding for any step; the step is 1 m/s or rad/s.
* Columns along which a is affine take the one-sided difference from f(x_0) (V9b; one call, exact
  to rounding): a frame's or the carbody's x, y, z enter only the displacement u = dc + R a - a of
  its element points and its CG (V4, V5); a wheelset's x only its frame link's position (the
  contact geometry is invariant along the track, gravity acts along z); a floating body's
  translational velocities only the dampers' forces and its m x'' = F; the dashpots' s (law A2).
* Angles (a wheelset's yaw; a frame's or the carbody's yaw, pitch, roll) enter on a scale of
  radians: the fourth-order central difference

      da/dq_k ~ sum_{s=1,2} w_s (a(q_0 + s h e_k) - a(q_0 - s h e_k)) / h,
      w = (2/3, -1/12),   h = 3e-4 rad                                                  (V9a)

  (measured <= 1.3e-13 of ||da/dq||).
* A wheelset's y enters the contact tables: the sixth-order central difference

      da/dq_k ~ sum_{s=1..3} w_s (a(q_0 + s h e_k) - a(q_0 - s h e_k)) / h,
      w = (3/4, -3/20, 1/60),   h = 3e-5 m                                              (V9)

  with truncation O(h^6) and rounding O(eps |a| / h) (2e-13 of ||da/dq|| on the Manchester car;
  K overall 1.0e-11 of ||K||; h from 1e-3 to 1e-5 scanned: 1e-4 down to 2e-13 near 3e-5, 6e-13
  at 1e-5 where rounding takes over). A contact table is evaluated on the one polynomial that
  serves y_0 (its interval is pinned for the stencil, which would otherwise straddle knots where
  the cubic spline's third derivative jumps): the analytic piece the complex step of the
  reference path continues.
* Sparsity (V10): body b's coordinates enter only the rows of b and of the bodies joined to it
  by a force element or a yaw damper (the mass matrix is block diagonal), and the s' rows of its
  dampers, so bodies whose closed neighbourhoods do not meet are perturbed together (a greedy
  distance-2 colouring, the bodies with most coordinates first: a car in 4 groups), the k-th
  direction of a group taking each body's k-th column in decreasing stencil order.
* Speed (V11): at rest the creepages and the spinning axle's gyroscopic moment do not depend on
  V, so K is the first speed's; C depends on V only in a wheelset's own block (its contact and
  spin; the elements act on its non-spinning frame link, the frames and carbody do not spin). The
  first speed takes every column; the other two perturb all wheelsets together along each of
  their velocity coordinates and read only their own rows; the fourth speed of
  :meth:`railcore.linear_system.LaurentSpeedFamily.from_samples` is a probe (V11a): the family's
  state matrix against the kernel's own differences along a pseudo-random position direction and
  a velocity-and-dashpot direction, to 1e-9. Refused (a stiffness that depends on V), every
  wheelset column is differenced at every speed with from_samples' whole check.
* Maxwell yaw dampers: the kernel's state is [q; q'; s] and it returns s' too, so the dampers'
  first-order blocks (Y4) come from the same differences: F = -M da/ds, G = ds'/dq, H = ds'/dq',
  E = ds'/ds. a and s' are linear in s (law A2), so its columns take the exact
  (one-sided, V9b) difference; a damper's state enters the rows of its two bodies and its own s'
  row only.

M is the reference path's :func:`native_model.vehicle.linearization.mass_matrix` at the
reference pose. The reference is the centred pose, or a steady state
(:class:`native_model.vehicle.steady_state.SteadyState`: pose q_0 and dashpot elongations s_0;
``reference="steady"`` finds it, centred when the centred pose is an equilibrium). The
complex-step family stays the exact twin: ``tests/test_compiled_linearization.py`` holds this
one to it entry by entry.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from native_model.vehicle.compiled_dynamics import compile_vehicle, compiled_path_refusal
from native_model.vehicle.compiled_kernels import _vdynamics, _vdynamics_rows
from native_model.vehicle.model import VehicleModel, vehicle_model
from native_model.vehicle.part_jacobians import mass_matrix
from native_model.vehicle.steady_state import EQUILIBRIUM_RTOL, equilibrium_tolerance, speed_independent, steady_state
from railcore.errors import ModelError
from railcore.linear_system import FirstOrderStates, LaurentSpeedFamily, LinearSystem

#: position step h of (V9), m or rad: the sixth-order difference of a wheelset's lateral y
POSITION_STEP = 3e-5
#: step of the fourth-order difference (V9a) of the angles: a wheelset's yaw, a frame's or the
#: carbody's yaw, pitch and roll (rad)
ANGLE_STEP = 3e-4
#: step of the exact two-point differences: velocities (m/s or rad/s) and dashpot elongations (m)
VELOCITY_STEP = 1.0
STATE_STEP = 1e-3
# the differences, cheapest first: one-sided from f(x0) for a function affine along the direction
# (V9b), the central ones f' ~ sum_s w_s (f(x + s h) - f(x - s h)) / h, exact for degree <= 2, fourth
# order (V9a), sixth order (V9)
_AFFINE, _EXACT, _FOURTH, _SIXTH = -1, 0, 1, 2
_STENCILS = {_AFFINE: ((1.0,), (1.0,)), _EXACT: ((1.0,), (0.5,)), _FOURTH: ((1.0, 2.0), (2.0 / 3.0, -1.0 / 12.0)),
             _SIXTH: ((1.0, 2.0, 3.0), (3.0 / 4.0, -3.0 / 20.0, 1.0 / 60.0))}
_POSITION_STEPS = {_AFFINE: POSITION_STEP, _EXACT: POSITION_STEP, _FOURTH: ANGLE_STEP, _SIXTH: POSITION_STEP}
# the packed model's arrays that map a wheelset's region to its table intervals
# (native_model.vehicle.compiled_kernels' layout: bi, bf, wi, wf, wcf, wr, ei, ef, brk, reg_interval, ...)
_WI, _WR, _REG_INTERVAL, _EDGES = 2, 5, 9, 11
_POSITION, _VELOCITY, _STATE = 0, 1, 2
#: the probe of the fourth-speed check (V11a): fixed pseudo-random weights, one per state
_PROBE_SEED = 20261217


def compiled_refusal(model: VehicleModel) -> str | None:
    """Why the compiled linearization cannot take ``model`` (None: it can): the compiled vehicle's
    refusals (:func:`native_model.vehicle.compiled_dynamics.compiled_path_refusal`: textbook
    kinematics, ...) and a contact law with normal loads (the linearization is for linear creep,
    as the reference path's)."""
    if model.forces.needs_normal_loads:
        return (f"{model.name}: the linearization is about the reference pose with linear creep; this model has "
                f"{model.forces!r} (build it with forces=None)")
    return compiled_path_refusal(model)


class _Kernel:
    """f(x, V) = [q''; s'] of the compiled vehicle at states x = [q; q'; s], in the regions of one
    reference pose, each tabulated wheelset's table interval pinned to the one serving its
    reference y (module docstring)."""

    def __init__(self, model: VehicleModel, q_ref: np.ndarray):
        cv = compile_vehicle(model)
        arrays = list(cv.arrays)
        self.regions = cv.regions(q_ref)
        reg_interval, edges, wr, wi = (arrays[k] for k in (_REG_INTERVAL, _EDGES, _WR, _WI))
        pinned = reg_interval.copy()
        for j, y in enumerate(np.asarray(q_ref, float)[cv.y_index]):
            if wi[j, 1] != 0:  # an exact cone: no table
                continue
            r = wr[j, 2] + self.regions[j]
            lo, hi = reg_interval[r]
            iv = min(lo + int(np.searchsorted(edges[lo:hi], y)), hi)  # as compiled_kernels._interval
            pinned[r] = (iv, iv)
        arrays[_REG_INTERVAL] = np.ascontiguousarray(pinned)
        self.arrays = tuple(arrays)
        self.n, self.m = cv.n_dof, len(model.dampers)
        self.guess = np.zeros((cv.n_wheelsets, 2))
        self._qdd = np.empty(self.n)
        self._wout = np.empty((cv.n_wheelsets, 5))
        self._sdot = np.empty(self.m)
        self._force = np.empty(self.m)

    def __call__(self, x: np.ndarray, V: float) -> np.ndarray:
        # linear creep: one pass, the loads (guess) are not used
        _vdynamics(x, V, self.regions, self.arrays, self.guess, False, self._qdd, self._wout, self._sdot, self._force)
        return np.concatenate([self._qdd, self._sdot]) if self.m else self._qdd.copy()

    def rows(self, X: np.ndarray, V: float) -> np.ndarray:
        """f at every row of ``X`` ((k, 2n + m) states), as rows of a (k, n + m) array: the kernel's
        own loop over the rows (:func:`~native_model.vehicle.compiled_kernels._vdynamics_rows`, one
        dispatch of the packed model instead of one per row), bit for bit :meth:`rows_each`."""
        out = np.empty((X.shape[0], self.n + self.m))
        _vdynamics_rows(np.ascontiguousarray(X, dtype=float), float(V), self.regions, self.arrays, self.guess,
                        self._qdd, self._wout, self._sdot, self._force, out)
        return out

    def rows_each(self, X: np.ndarray, V: float) -> np.ndarray:
        """:meth:`rows` by one kernel call per row from Python: its exact twin."""
        n, m = self.n, self.m
        out = np.empty((X.shape[0], n + m))
        regions, arrays, guess, qdd, wout, sdot, force = (self.regions, self.arrays, self.guess, self._qdd,
                                                           self._wout, self._sdot, self._force)
        for i in range(X.shape[0]):
            _vdynamics(X[i], V, regions, arrays, guess, False, qdd, wout, sdot, force)
            out[i, :n] = qdd
            if m:
                out[i, n:] = sdot
        return out


def _neighbourhoods(model: VehicleModel) -> list[set]:
    """Each body's closed neighbourhood: itself and the bodies joined to it by a force element or
    a yaw damper (the rows of q'' its coordinates enter, V10)."""
    near = [{b} for b in range(len(model.parts))]
    for e in tuple(model.elements) + tuple(model.dampers):
        if e.upper is not None:
            lo, up = model.index(e.lower), model.index(e.upper)
            near[lo].add(up)
            near[up].add(lo)
    return near


def _colouring(near: list[set], sizes) -> list[list[int]]:
    """(V10): bodies in groups whose closed neighbourhoods are pairwise disjoint, greedily, the
    bodies with the most coordinates first (a car: {b1, w3}, {b2, w1}, {c}, {w2, w4}: a frame's
    directions carry a wheelset of the other bogie)."""
    groups: list[list[int]] = []
    covered: list[set] = []
    for b in sorted(range(len(near)), key=lambda b: (-sizes[b], b)):
        for g, rows in zip(groups, covered):
            if not rows & near[b]:
                g.append(b)
                rows |= near[b]
                break
        else:
            groups.append([b])
            covered.append(set(near[b]))
    return [sorted(g) for g in groups]


def _position_class(part, k: int) -> int:
    """The difference a body's k-th position column takes (module docstring, V9-V9b): one-sided for
    a translation that enters linearly (a floating body's x, y, z; a wheelset's x), fourth order
    for an angle (a wheelset's yaw, a floating body's yaw, pitch, roll), sixth order for a
    wheelset's y (the contact tables)."""
    joint = part.free[k]
    if part.is_wheelset:  # linkage coordinates x, y, psi = 0, 1, 2
        return (_AFFINE, _SIXTH, _FOURTH)[joint]
    return _AFFINE if joint < 3 else _FOURTH


def _velocity_class(part, k: int) -> int:
    """The difference a body's k-th velocity column takes: one-sided for a floating body's
    translational velocity (it enters the dampers' forces and its own m x'' = F only, linearly:
    its Newton-Euler rows have no convective term in it), the exact two points otherwise."""
    return _AFFINE if not part.is_wheelset and part.free[k] < 3 else _EXACT


def _difference(kernel: _Kernel, x0: np.ndarray, V: float, direction: np.ndarray, stencil: int,
                step: float, f0: np.ndarray | None = None) -> np.ndarray:
    """d f / d(direction) at x0 by the difference ``stencil`` with step ``step`` (``f0`` = f(x0, V)
    for the one-sided one)."""
    if stencil == _AFFINE:
        return (kernel(x0 + step * direction, V) - f0) / step
    offsets, weights = _STENCILS[stencil]
    out = np.zeros(kernel.n + kernel.m)
    for s, w in zip(offsets, weights):
        dx = (s * step) * direction
        out += w * (kernel(x0 + dx, V) - kernel(x0 - dx, V))
    return out / step


def _calls(stencil: int) -> int:
    """Kernel calls of one difference."""
    return 1 if stencil == _AFFINE else 2 * len(_STENCILS[stencil][0])


class _Batch:
    """Directions that take the same difference with the same step: their perturbed states about x0
    (x0 + s h d, x0 - s h d per offset s, rows offset by offset; x0 + h d for the one-sided one) and
    where each direction's column goes in J (``J[rows, cols] = D[source, rows]``), from the
    structure's plan (:meth:`_Structure.plan`: (stencil, step, directions, rows, cols, source))."""

    def __init__(self, x0: np.ndarray, spec: tuple):
        self.stencil, self.step, D, self.rows, self.cols, self.source = spec
        self.k = D.shape[0]
        if self.stencil == _AFFINE:
            self.points = x0 + self.step * D
        else:
            offsets, self.weights = _STENCILS[self.stencil]
            # the same arithmetic as _difference, direction by direction: x0 +- (s h) d
            self.points = np.concatenate([x0 + sign * ((s * self.step) * D) for s in offsets for sign in (1.0, -1.0)])

    def columns(self, kernel: _Kernel, V: float, f0: np.ndarray | None) -> np.ndarray:
        """(k, n + m): d f / d(direction) of every direction at speed V (as :func:`_difference`)."""
        F = kernel.rows(self.points, V)
        if self.stencil == _AFFINE:
            return (F - f0) / self.step
        k = self.k
        out = np.zeros((k, F.shape[1]))
        for i, w in enumerate(self.weights):
            out += w * (F[2 * i * k:(2 * i + 1) * k] - F[(2 * i + 1) * k:(2 * i + 2) * k])
        return out / self.step

    def scatter(self, J: np.ndarray, columns: np.ndarray) -> None:
        J[self.rows, self.cols] = columns[self.source, self.rows]


def _structure_key(model: VehicleModel) -> tuple:
    """What :class:`_Structure` depends on: each body's kind, free joints and coordinate slice, and
    the bodies each force element and yaw damper joins."""
    names = {p.body.name: b for b, p in enumerate(model.parts)}

    def ends(e):
        return names[e.lower], -1 if e.upper is None else names[e.upper]

    return (tuple((p.is_wheelset, tuple(p.free)) for p in model.parts),
            tuple((sl.start, sl.stop) for sl in model.slices().values()),
            tuple(ends(e) for e in model.elements), tuple(ends(d) for d in model.dampers))


class _Structure:
    """The vehicle's difference plan (V10, V11) as far as it depends on its structure alone (bodies,
    their coordinates, what joins them; :func:`_structure_key`), not on its parameters or the
    reference state: shared by every model of that structure (a study's samples, repeated builds of
    one case), built on the first."""

    def __init__(self, model: VehicleModel):
        n, m = model.n_dof, len(model.dampers)
        self.n, self.m = n, m
        self.index = [np.arange(s.start, s.stop) for s in model.slices().values()]
        near = _neighbourhoods(model)
        # the s' rows a body's coordinates enter: those of the dampers attached to it
        attached = [[n + i for i, d in enumerate(model.dampers) if model.index(d.lower) == b
                     or (d.upper is not None and model.index(d.upper) == b)] for b in range(len(model.parts))]
        self.rows = [np.concatenate([self.index[c] for c in sorted(near[b])] + [np.array(attached[b], int)])
                     for b in range(len(model.parts))]
        self.groups = _colouring(near, [i.size for i in self.index])
        self.parts = tuple(_PartKind(p.is_wheelset, tuple(p.free)) for p in model.parts)
        self.wheelsets = [b for b, p in enumerate(model.parts) if p.is_wheelset]
        self.damper_rows = [np.concatenate([self.index[model.index(d.lower)]]
                                           + ([] if d.upper is None else [self.index[model.index(d.upper)]])
                                           + [np.array([n + i])]) for i, d in enumerate(model.dampers)]
        self._plans: dict = {}

    def directions(self, bodies, kind):
        """(stencil, [(body, column), ...]) per direction of ``bodies`` (one colour group, or the
        wheelsets at the other speeds): the k-th direction takes each body's k-th column, the
        columns of a body in decreasing stencil order, so that the expensive ones share calls."""
        columns = {}
        for b in bodies:
            size = self.index[b].size
            classes = [(_position_class if kind == _POSITION else _velocity_class)(self.parts[b], k)
                       for k in range(size)]
            columns[b] = sorted(range(size), key=lambda k: -classes[k])
            columns[b] = [(classes[k], k) for k in columns[b]]
        out = []
        for k in range(max(len(c) for c in columns.values())):
            members = [(b, columns[b][k][1]) for b in bodies if len(columns[b]) > k]
            out.append((max(columns[b][k][0] for b in bodies if len(columns[b]) > k), members))
        return out

    def plan(self, speed_dependent: bool, speed_positions: bool) -> list[tuple]:
        """(stencil, step, directions, rows, cols, source) per batch of the first speed (every
        column: each colour group's position and velocity directions, each dashpot on its own) or,
        ``speed_dependent``, of the other speeds (the wheelsets' velocity directions, with
        ``speed_positions`` their position ones too)."""
        key = (speed_dependent, speed_positions)
        if key in self._plans:
            return self._plans[key]
        n, m = self.n, self.m
        found: dict = {}  # (stencil, step) -> (directions, scatter), in the order first met

        def add(stencil, step, d, targets):
            directions, scatter = found.setdefault((stencil, step), ([], []))
            scatter.extend((rows, col, len(directions)) for rows, col in targets)
            directions.append(d)

        if speed_dependent:
            kinds = (_POSITION, _VELOCITY) if speed_positions else (_VELOCITY,)
            sets = [(self.wheelsets, kind, lambda b: self.index[b]) for kind in kinds] if self.wheelsets else []
        else:
            sets = [(group, kind, lambda b: self.rows[b]) for group in self.groups for kind in (_POSITION, _VELOCITY)]
        for bodies, kind, rows_of in sets:
            shift = 0 if kind == _POSITION else n
            for stencil, members in self.directions(bodies, kind):
                d = np.zeros(2 * n + m)
                for b, k in members:
                    d[self.index[b][k] + shift] = 1.0
                step = _POSITION_STEPS[stencil] if kind == _POSITION else VELOCITY_STEP
                add(stencil, step, d, [(rows_of(b), self.index[b][k] + shift) for b, k in members])
        if not speed_dependent:
            for i in range(m):  # each dashpot on its own, one-sided: a and s' are linear in s (law A2)
                d = np.zeros(2 * n + m)
                d[2 * n + i] = 1.0
                add(_AFFINE, STATE_STEP, d, [(self.damper_rows[i], 2 * n + i)])
        plan = []
        for (stencil, step), (directions, scatter) in found.items():
            sizes = [r.size for r, _, _ in scatter]
            arrays = (np.array(directions), np.concatenate([r for r, _, _ in scatter]),
                      np.repeat([c for _, c, _ in scatter], sizes), np.repeat([i for _, _, i in scatter], sizes))
            for a in arrays:
                a.setflags(write=False)
            plan.append((stencil, step) + arrays)
        self._plans[key] = plan
        return plan


@dataclasses.dataclass(frozen=True)
class _PartKind:
    """What the stencil of a body's column depends on (:func:`_position_class`, :func:`_velocity_class`)."""

    is_wheelset: bool
    free: tuple


#: the structures met in this process, by :func:`_structure_key` (a handful: one per vehicle layout)
_STRUCTURES: dict = {}


def _structure(model: VehicleModel) -> _Structure:
    key = _structure_key(model)
    found = _STRUCTURES.get(key)
    if found is None:
        if len(_STRUCTURES) >= 64:
            _STRUCTURES.clear()
        found = _STRUCTURES[key] = _Structure(model)
    return found


class _Jacobians:
    """J = d[q''; s']/d[q; q'; s] ((n + m) x (2n + m)) of the compiled vehicle about x0, speed by
    speed: every column at the first speed (V10), then only what depends on V (V11): the wheelsets'
    own velocity blocks, or with ``speed_positions`` their position blocks too."""

    def __init__(self, model: VehicleModel, x0: np.ndarray, kernel: _Kernel | None = None,
                 speed_positions: bool = False):
        n, m = model.n_dof, len(model.dampers)
        self.n, self.m = n, m
        self.kernel = _Kernel(model, x0[:n]) if kernel is None else kernel
        self.x0 = x0
        self.speed_positions = speed_positions
        self.structure = _structure(model)
        self.full: np.ndarray | None = None
        self.evaluations = 0
        self.directions = 0
        self._f0_at: dict = {}
        self._batches: dict = {}

    def _f0(self, V: float) -> np.ndarray:
        """f(x0, V), for the one-sided differences (computed once per speed)."""
        if V not in self._f0_at:
            self._f0_at[V] = self.kernel(self.x0, V)
            self.evaluations += 1
        return self._f0_at[V]

    def _plan(self, speed_dependent: bool) -> list[_Batch]:
        """The batches of the first speed or, ``speed_dependent``, of the other speeds
        (:meth:`_Structure.plan`) about x0."""
        key = (speed_dependent, self.speed_positions)
        if key not in self._batches:
            self._batches[key] = [_Batch(self.x0, spec) for spec in self.structure.plan(*key)]
        return self._batches[key]

    def _run(self, plan: list[_Batch], V: float, J: np.ndarray) -> None:
        for batch in plan:
            columns = batch.columns(self.kernel, V, self._f0(V) if batch.stencil == _AFFINE else None)
            batch.scatter(J, columns)
            self.evaluations += batch.k * _calls(batch.stencil)
            self.directions += batch.k

    def at(self, V: float) -> np.ndarray:
        """J at speed V (m/s)."""
        n, m = self.n, self.m
        if self.full is None:
            J = np.zeros((n + m, 2 * n + m))
            self._run(self._plan(False), V, J)
            self.full = J
            return J.copy()
        J = self.full.copy()
        self._run(self._plan(True), V, J)
        return J

    def probe_misfit(self, family: LaurentSpeedFamily, V: float) -> float:
        """(V11a): the family's state matrix at V against the kernel's own differences there, along a
        pseudo-random position direction (sixth order) and a velocity-and-dashpot direction (exact),
        relative to the sum of the terms' magnitudes: any entry of J that is not of the family's
        form shows unless the row's errors cancel along these directions."""
        n, m = self.n, self.m
        weights = _probe_weights(2 * n + m)
        predicted = family.state_matrix(V)[n:]
        worst = 0.0
        for lo, hi, stencil, step in ((0, n, _SIXTH, POSITION_STEP), (n, 2 * n + m, _EXACT, VELOCITY_STEP)):
            d = np.zeros(2 * n + m)
            d[lo:hi] = weights[lo:hi]
            if hi > 2 * n:  # the dashpots' elongations at their own step
                d[2 * n:] *= STATE_STEP / VELOCITY_STEP
            measured = _difference(self.kernel, self.x0, V, d, stencil, step)
            self.evaluations += _calls(stencil)
            self.directions += 1
            scale = np.linalg.norm(np.abs(predicted) @ np.abs(d))
            worst = max(worst, float(np.linalg.norm(measured - predicted @ d) / scale) if scale > 0 else 0.0)
        return worst


@functools.lru_cache(maxsize=16)
def _probe_weights(size: int) -> np.ndarray:
    """The probe's fixed pseudo-random weights (V11a): |w| in [0.5, 1.5], random signs, one per state."""
    rng = np.random.default_rng(_PROBE_SEED)
    weights = rng.uniform(0.5, 1.5, size) * rng.choice((-1.0, 1.0), size)
    weights.setflags(write=False)
    return weights


def _reference_state(model: VehicleModel, reference, V: float, kernel_check):
    """(x0 = [q0; 0; s0], q0 or None for the centred pose, steady state or None) of ``reference``."""
    n, m = model.n_dof, len(model.dampers)
    centred = np.zeros(2 * n + m)
    if reference is None or (isinstance(reference, str) and reference in ("centred", "steady")):
        if reference == "steady" and kernel_check(centred) is not None:
            reference = steady_state(model, V)
        else:
            return centred, None, None
    if isinstance(reference, str):
        raise ValueError(f"reference: got {reference!r}; expected None, 'centred', 'steady' or a SteadyState")
    q0 = np.asarray(getattr(reference, "q", None), dtype=float)
    s0 = np.asarray(getattr(reference, "s", np.zeros(m)), dtype=float).reshape(-1)
    if q0.shape != (n,) or s0.shape != (m,) or not (np.all(np.isfinite(q0)) and np.all(np.isfinite(s0))):
        raise ValueError(f"reference: expected a SteadyState with {n} finite coordinates "
                         f"({', '.join(model.coordinates)}) "
                         f"and {m} dashpot elongations, got {reference!r}")
    if not np.any(q0):
        return centred, None, reference
    return np.concatenate([q0, np.zeros(n), s0]), q0, reference


def _equilibrium_verdict(model: VehicleModel, M: np.ndarray, f0: np.ndarray, V: float) -> str | None:
    """Why x0 is not an equilibrium (None: it is): |M q''| (N or N m) and the dashpots' |s'| (m/s)
    against the reference path's :data:`~native_model.vehicle.steady_state.EQUILIBRIUM_RTOL` of
    the largest axle load (per m of arm for a moment, m/s of the axle load over 1 N/m for s')."""
    n = model.n_dof
    r = M @ f0[:n]
    k = int(np.argmax(np.abs(r)))
    if abs(r[k]) > equilibrium_tolerance(model):
        return (f"{model.name}: the reference state is not an equilibrium at V = {V:g} m/s: the largest residual "
                f"is {r[k]:.6g} (N or N m) in {model.coordinates[k]}; an uneven vehicle needs its steady state "
                "(reference='steady', or a native_model.vehicle.steady_state.SteadyState)")
    sdot = f0[n:]
    if sdot.size and np.max(np.abs(sdot)) > EQUILIBRIUM_RTOL:
        i = int(np.argmax(np.abs(sdot)))
        return (f"{model.name}: the yaw damper {model.dampers[i].name} is not at rest at the reference state "
                f"(s' = {sdot[i]:.6g} m/s): its dashpot elongation must be its steady value s = d(q0)")
    return None


def _prepare(model: VehicleModel, reference, V: float):
    """(M, jacobians, reference SteadyState or None, f at x0) about ``reference`` (see
    :func:`compiled_speed_family`), or ModelError."""
    why = compiled_refusal(model)
    if why is not None:
        raise ModelError(why)
    n = model.n_dof
    M0 = mass_matrix(model)
    centred = []  # (kernel, f at the centred state): built once, kept when the reference is the centred pose

    def centred_verdict(x):
        kernel = _Kernel(model, x[:n])
        centred.append((kernel, kernel(x, V)))
        return _equilibrium_verdict(model, M0, centred[0][1], V)

    x0, q0, steady = _reference_state(model, reference, V, centred_verdict)
    M = M0 if q0 is None else mass_matrix(model, q0)
    if centred and q0 is None:
        jac = _Jacobians(model, x0, centred[0][0])
        f0 = centred[0][1]
    else:
        jac = _Jacobians(model, x0)
        f0 = jac.kernel(x0, V)
    jac.evaluations += 1  # f0
    why = _equilibrium_verdict(model, M, f0, V)
    if why is not None:
        raise ModelError(why)
    return M, jac, (steady if q0 is not None else None), f0


def _system(model: VehicleModel, M: np.ndarray, J: np.ndarray, V: float) -> LinearSystem:
    """(V8) and the first-order blocks from J = d[q''; s']/d[q; q'; s]."""
    n, m = model.n_dof, len(model.dampers)
    MJ = -(M @ J[:n])
    first_order = (FirstOrderStates(tuple(d.name for d in model.dampers), MJ[:, 2 * n:], J[n:, :n],
                                    J[n:, n:2 * n], J[n:, 2 * n:]) if m else None)
    return LinearSystem(M=M, C=MJ[:, n:2 * n], K=MJ[:, :n], coordinates=model.coordinates, speed=float(V),
                        first_order=first_order)


def compiled_linearize(case_or_model, V: float, reference=None) -> LinearSystem:
    """M, C(V), K(V) (and the yaw dampers' first-order states) at speed ``V`` (m/s) from the
    compiled kernel, every column differenced: the twin of
    :func:`native_model.vehicle.linearization.linearize` (``reference`` as in
    :func:`compiled_speed_family`)."""
    model = case_or_model if isinstance(case_or_model, VehicleModel) else vehicle_model(case_or_model)
    M, jac, _, _ = _prepare(model, reference, float(V))
    return _system(model, M, jac.at(float(V)), V)


@dataclasses.dataclass(frozen=True)
class CompiledFamilyInfo:
    """What :func:`compiled_speed_family` did.

    Attributes
    ----------
    evaluations : int
        Calls of the compiled forward dynamics (all speeds, the fourth-speed check included).
    directions : int
        Perturbation directions differenced (V10, V11), all speeds.
    equilibrium_residual : float
        The largest |M q''| at the reference state, N or N m.
    steady : SteadyState or None
        The reference when it is not the centred pose.
    positions_per_speed : bool
        True when the probe of the fourth speed (V11a) refused the speed-independent stiffness and
        the wheelsets' position columns were differenced at every speed (with the whole check).
    """

    evaluations: int
    directions: int
    equilibrium_residual: float
    steady: object = None
    positions_per_speed: bool = False


def compiled_speed_family(case_or_model, reference=None, speeds=None, *, info: bool = False):
    """The vehicle's :class:`~railcore.linear_system.LaurentSpeedFamily` from the compiled kernel,
    the family :func:`native_model.vehicle.linearization.speed_family` gives (module docstring).

    Parameters
    ----------
    case_or_model : VehicleModel, or anything :func:`~native_model.vehicle.model.vehicle_model` takes
    reference : None, "centred", "steady" or SteadyState, optional
        The state about which to linearize, at rest (q' = 0): None or ``"centred"`` the centred
        pose (default; it must be an equilibrium, as for a laterally symmetric vehicle);
        ``"steady"`` the centred pose if it is an equilibrium, else the Newton steady state
        (:func:`native_model.vehicle.steady_state.steady_state` at the middle sample speed); a
        :class:`~native_model.vehicle.steady_state.SteadyState` (pose q and dashpot elongations
        s) as given. A non-centred one must be the same pose at every sample speed (eq. U4),
        checked as the reference path does.
    speeds : three speeds (m/s), optional
        As :func:`~native_model.vehicle.linearization.speed_family` (default 0.5, 1 and 2 times
        the middle of the case's speed range).
    info : bool
        Also return a :class:`CompiledFamilyInfo`.

    Returns
    -------
    LaurentSpeedFamily, or (LaurentSpeedFamily, CompiledFamilyInfo) with ``info``

    Raises
    ------
    railcore.errors.ModelError
        What :func:`compiled_refusal` names (textbook kinematics, other wheelset kinematics, a
        saturating law, ...), or a reference that is not an equilibrium (naming the coordinate).
    ValueError
        A malformed reference; a bare vehicle without speeds.
    """
    model = case_or_model if isinstance(case_or_model, VehicleModel) else vehicle_model(case_or_model)
    n = model.n_dof
    if speeds is None:
        if model.speed is None:
            raise ValueError(f"{model.name}: a bare vehicle has no speed range; pass speeds")
        V_ref = 0.5 * (model.speed.V_min + model.speed.V_max)
        speeds = (0.5 * V_ref, V_ref, 2.0 * V_ref)
    M, jac, steady, f0 = _prepare(model, reference, float(speeds[1]))
    if steady is not None:
        speed_independent(model, steady, (speeds[0], speeds[2]))

    def linearize(V: float) -> LinearSystem:
        return _system(model, M, jac.at(V), V)

    try:  # (V11): K from the first speed, C's wheelset blocks at all three; the probe checks (V11a)
        family = LaurentSpeedFamily.from_samples(linearize, speeds=tuple(speeds), check=jac.probe_misfit)
    except ValueError:
        # not of that form (a stiffness that depends on V): every wheelset column at every speed,
        # and the whole fourth-speed comparison of from_samples
        jac.speed_positions = True
        family = LaurentSpeedFamily.from_samples(linearize, speeds=tuple(speeds))
    if not info:
        return family
    return family, CompiledFamilyInfo(jac.evaluations, jac.directions,
                                      float(np.max(np.abs(M @ f0[:n]))) if n else 0.0, steady,
                                      jac.speed_positions)


__all__ = ["ANGLE_STEP", "POSITION_STEP", "STATE_STEP", "VELOCITY_STEP", "CompiledFamilyInfo", "compiled_linearize",
           "compiled_refusal", "compiled_speed_family"]
