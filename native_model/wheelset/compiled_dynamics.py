"""The DeNOC equations (E1) of the wheelset chain, multiplied out and compiled.

:func:`native_model.wheelset.equations_of_motion.dynamics` evaluates (E1) with the general
DeNOC algorithms (``native_model.denoc``): twist propagation over the six links, the 36 x 6
matrix N = N_l N_d, I = N^T M N, h and tau = N^T w. It is the reference, and costs ~3 ms per
evaluation on the S1002 case; a 10 s hunting run needs ~10^5 of them. This module evaluates the
same equations for the same chain, with the product N^T (...) done by hand, in one compiled
(numba) kernel, for the instantaneous linkage on tabulated profile contact
(:class:`~native_model.wheelset.profile_kinematics.TabulatedProfileKinematics`).

Why the product is simple (``docs/compiled_dynamics.md``): all six joints of the chain sit at
the wheelset centre G, so the twist-propagation blocks of N_l carry no offsets and a column of
N_d is the joint axis e_j, in the world frame: [0; e_j] for the three slides, [e_j; 0] for the
yaw (e_z), roll (e_phi = R_z(psi) e_x) and spin (e_s = R_z R_x(phi) e_y) joints. Hence, for any
link wrenches w_k (moment about G; force),

    (N^T w)_j = sum over the links k at or after joint j of  e_j . (force_k or moment_k),  (C1)

and I theta_ddot + h - N^T w^E is (C1) applied to the Newton-Euler residual of the two massive
links, the non-spinning frame (m, R_f diag(I_x, 0, I_z) R_f^T) and the rotor (I_y e_s e_s^T):

    frame:  [ I_f alpha_f + omega_f x I_f omega_f - M_f ;  m a_G - F_f ]
    rotor:  [ I_r alpha_r + omega_r x I_r omega_r - M_r ;       - F_r ]                   (C2)

with omega_f = psi' e_z + phi' e_phi, omega_r = omega_f + Omega e_s,
alpha_f = psi'' e_z + phi'' e_phi + phi' psi' e_z x e_phi, alpha_r = alpha_f + Omega omega_f x e_s
(spin prescribed, Omega' = 0) and theta'' = S q'' + S' q'. The residual is affine in q'': it is
evaluated at q'' = 0 (the bias, as RNEA would) and its q''-part gives I S (as CRBA would); then
q'' = -(S^T I S)^-1 S^T bias. The normal loads and the spin torque solve the six joint rows for
the constraint wrenches [J_c^T, s0] in least squares, iterated with the saturating creep law
exactly as :func:`~native_model.wheelset.equations_of_motion.dynamics` does. The coupling
derivative S' q' is taken by a complex step in y through the same spline tables.

The forces are those of :func:`~native_model.wheelset.equations_of_motion.external_wrenches`:
axle load, primary suspension, the dead-band flange (:mod:`railcore.flange`) and the per-contact
law of :mod:`railcore.contact_law` (creepages, Kalker's linear law, the cubic saturation, the
contact wrench), with the frozen coefficients or those that follow the contact
(:mod:`railcore.creep.contact_coefficients`, eq. H1). The kernel calls numba twins of that very
law (:mod:`native_model.wheelset.compiled_kernels`, its cache stamped with the law's source);
``tests/test_compiled_dynamics.py`` holds the kernel to the reference path at random states for
every law, with and without flange, to 1e-10 relative.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from native_model.wheelset.profile_kinematics import _QUANTITIES, TabulatedProfileKinematics
from native_model.wheelset.compiled_kernels import _dynamics, _heights
from railcore.contact_law import LAW_IDS
from railcore.errors import ContactTableRangeError, ModelError
from railcore.identity_cache import IdentityCache

#: saturation law names -> kernel codes (the one law's)
_LAWS = LAW_IDS
assert _QUANTITIES[:2] == ("z", "phi")  # the kernels' _ZQ, _PHIQ


@dataclass(frozen=True)
class CompiledWheelset:
    """Packed constant description of a native wheelset model for the compiled kernel.

    Build it with :func:`compile_wheelset`. The y axis is cut at ``breakpoints``: the contact
    jumps of the table and the corners of the flange law. Between two
    breakpoints (a *region*) the equations of motion are analytic in the state, which is what
    the integrator (:mod:`native_model.wheelset.compiled_simulation`) relies on (the spline
    nodes inside a region are C2 joins, not breakpoints); region r is
    breakpoints[r-1] < y <= breakpoints[r]. ``params`` holds, in this order: m, I_x, I_y, I_z,
    W, k_x, k_y, k_z, c_x, c_y, c_z, d_p, z_ref, f11, f12, f22, f33, r_c, law code, mu,
    flange on (1/0), clearance, stiffness, smoothing width, per-contact creep coefficients on (1/0)
    and their reference load N_ref (their splines are columns 12..19 of ``coef``).
    """

    model: object
    breakpoints: np.ndarray   #: sorted y of the region boundaries (jumps, flange corners), m
    reg_interval: np.ndarray  #: (n_region, 2) first and last table interval of each region
    edges: np.ndarray         #: upper y bound of each table interval, m
    reg_flange: np.ndarray    #: (n_region, 2) branches of ramp(y - delta), ramp(-y - delta)
    origin: np.ndarray        #: y at which each interval's polynomial is expanded, m
    coef: np.ndarray          #: (n_interval, 4, n_quantity) cubic coefficients, highest power first
    y_range: tuple[float, float]
    params: np.ndarray

    def region(self, y: float) -> int:
        """The region holding y (y on a breakpoint belongs to the region below it)."""
        return int(np.searchsorted(self.breakpoints, y))

    def dynamics(self, q, q_dot, V, normal_loads=None):
        """(q_ddot, normal loads (left, right), balance residual) as the reference ``dynamics``
        (``normal_loads`` starts the load iteration; default W/2 per wheel)."""
        state = np.concatenate([np.asarray(q, float), np.asarray(q_dot, float)])
        self._check_range(state[1])
        out = np.empty(6)
        _dynamics(state, float(V), self.region(state[1]), self.reg_interval, self.reg_flange,
                  self.edges, self.origin, self.coef, self.params, self._guess(normal_loads), out)
        return out[:3], out[3:5], float(out[5])

    def accelerations(self, q, q_dot, V):
        return self.dynamics(q, q_dot, V)[0]

    def heights(self, y):
        """Centre height z (m) and roll phi (rad) of the linkage at the lateral positions ``y``."""
        y = np.asarray(y, dtype=float)
        out = np.empty((y.size, 2))
        _heights(y.ravel(), np.searchsorted(self.breakpoints, y.ravel()), self.reg_interval, self.edges,
                 self.origin, self.coef, out)
        return out[:, 0].reshape(y.shape), out[:, 1].reshape(y.shape)

    def _guess(self, normal_loads):
        if normal_loads is None:
            return np.full(2, 0.5 * self.params[4])
        return np.array(normal_loads, dtype=float)

    def _check_range(self, y):
        lo, hi = self.y_range
        if not (lo <= y <= hi):
            raise ContactTableRangeError(f"lateral displacement y = {y:.6g} m is outside the contact table "
                                         f"[{lo:.6g}, {hi:.6g}] m")


def _flange_branch(x: float, w: float) -> int:
    """Branch of railcore.flange's ramp_w at x: 0 zero, 1 blend, 2 linear."""
    if w == 0.0:
        return 2 if x > 0.0 else 0
    return 0 if x <= -0.5 * w else (2 if x >= 0.5 * w else 1)


def compile_wheelset(model) -> CompiledWheelset:
    """Pack a :class:`~native_model.wheelset.equations_of_motion.WheelsetModel` for the kernel.

    Raises
    ------
    ModelError
        If the model's kinematics is not the tabulated profile linkage (cones on knife edges
        and the textbook linkage run on the reference DeNOC path only) or the case has no
        spin coefficient f22.
    """
    kin = model.kinematics
    if not isinstance(kin, TabulatedProfileKinematics):
        raise ModelError(f"the compiled wheelset needs tabulated profile contact; kinematics "
                         f"{type(kin).__name__} runs on the reference DeNOC path only")
    creep = model.creep_table
    case = model.case
    w, p, f = case.wheelset, case.primary, model.forces
    c = case.creep.coefficients
    if c.f22 is None:
        raise ModelError("the compiled wheelset needs the spin coefficient f22 (C33)")
    fl = f.flange
    packed = _TABLES.get((kin, creep), None if fl is None else (fl.clearance, fl.smoothing_width),
                         lambda: _pack_tables(kin, creep, fl))
    # copies: a packed wheelset's arrays are its own (the kept ones are shared by every wheelset on the table)
    breakpoints, reg_interval, edges, reg_flange, origin, coef = (a.copy() for a in packed)
    wf = 0.0 if fl is None else fl.smoothing_width
    dl = 0.0 if fl is None else fl.clearance
    params = np.array([
        w.m_w, w.I_x_w, w.I_y_w, w.I_z_w, w.W,
        p.k_x_p, p.k_y_p, p.k_z_p, p.c_x_p, p.c_y_p, p.c_z_p, p.d_p, model.z_ref,
        c.f11, c.f12, c.f22, c.f33, model.rolling_radius or w.r_0,
        _LAWS[f.saturation], f.mu,
        0.0 if fl is None else 1.0, dl, 0.0 if fl is None else fl.stiffness, wf,
        0.0 if creep is None else 1.0, 1.0 if creep is None else creep.N_ref,
    ], dtype=float)
    return CompiledWheelset(model=model, breakpoints=breakpoints, reg_interval=reg_interval, edges=edges,
                            reg_flange=reg_flange, origin=origin, coef=coef, y_range=(kin.y_min, kin.y_max),
                            params=params)


#: :func:`_pack_tables` by the kinematics and creep-table objects (by identity: the contact table a
#: vehicle model shares across a study's samples on one profile pair) and the flange's clearance and
#: smoothing width (the region cuts): the splines of every wheelset on a table packed once.
_TABLES = IdentityCache(64, "native_model.wheelset.compiled_dynamics packed tables")


def _pack_tables(kin, creep, fl) -> tuple:
    """(breakpoints, reg_interval, edges, reg_flange, origin, coef) of :class:`CompiledWheelset`:
    what depends on the contact table ``kin`` (its splines), the creep table ``creep`` (None, or
    its splines on the same nodes) and the flange ``fl`` (None or its clearance and smoothing
    width), not on the wheelset's masses, suspension or creep coefficients."""
    edges, origin, coef = [], [], []
    if creep is not None:  # its splines must share the contact functions' nodes (the same table)
        assert all(np.array_equal(a.x, b.x) for a, b in zip(kin.segments, creep.segments))
    segments = kin.segments if creep is None else [
        replace(seg, c=np.concatenate([seg.c, cs.c], axis=2)) for seg, cs in zip(kin.segments, creep.segments)]
    for seg in segments:
        n = seg.x.size - 1
        # interval i of a segment serves y up to its right node, the last one up to the jump
        # (the reference evaluates the end intervals beyond their nodes the same way)
        edges.extend(list(seg.x[1:n]) + [seg.y_high])
        origin.extend(seg.x[:n])
        coef.extend(np.transpose(seg.c, (1, 0, 2)))
    edges = np.array(edges, float)
    # the spline nodes are not breakpoints: the contact functions are C2 there, and restarting at
    # each node was measured to cost more steps than it saves (75e3 against 49e3 evaluations for
    # 10 s of S1002 hunting at rtol 1e-6)
    jumps = [seg.y_high for seg in kin.segments[:-1]]
    cuts = set(jumps)
    if fl is not None:
        h = 0.5 * fl.smoothing_width
        cuts |= {s * fl.clearance + d for s in (1.0, -1.0) for d in ({0.0} if h == 0.0 else {-h, h})}
    breakpoints = np.array(sorted(b for b in cuts if kin.y_min < b < kin.y_max), float)
    # each region lies inside one table interval and on one branch of each flange ramp: its
    # midpoint tells which
    bounds = np.concatenate([[kin.y_min], breakpoints, [kin.y_max]])
    mid = 0.5 * (bounds[:-1] + bounds[1:])
    seg_end = np.searchsorted(edges, jumps + [kin.y_max])  # last interval of each segment
    seg_start = np.concatenate([[0], seg_end[:-1] + 1])
    seg_of = np.searchsorted(np.array(jumps + [kin.y_max]), mid)
    reg_interval = np.column_stack([seg_start[seg_of], seg_end[seg_of]]).astype(np.int64)
    wf = 0.0 if fl is None else fl.smoothing_width
    dl = 0.0 if fl is None else fl.clearance
    reg_flange = np.array([[_flange_branch(m - dl, wf), _flange_branch(-m - dl, wf)] for m in mid], np.int64)
    return (breakpoints, reg_interval, edges, reg_flange, np.array(origin, float),
            np.ascontiguousarray(np.array(coef, float)))


__all__ = ["CompiledWheelset", "compile_wheelset"]
