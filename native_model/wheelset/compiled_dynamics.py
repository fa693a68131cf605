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
axle load, primary suspension, the dead-band flange (:mod:`railcore.flange`) and Kalker's linear
creep law (:mod:`railcore.creep.linear_law`) saturated by the cubic law
(:func:`railcore.creep.saturation.saturation_factor`), whose scalar formulas are repeated here
in compiled form; ``tests/test_compiled_dynamics.py`` holds the kernel to the reference path at
random states for every law, with and without flange, to 1e-10 relative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from native_model.wheelset.profile_kinematics import _QUANTITIES, TabulatedProfileKinematics
from railcore.errors import ContactTableRangeError, ModelError

#: saturation law names -> kernel codes
_LAWS = {"linear": 0, "johnson_vermeulen": 1, "shen_hedrick_elkins": 2}
_Q = {k: i for i, k in enumerate(_QUANTITIES)}
_ZQ, _PHIQ = _Q["z"], _Q["phi"]
#: complex step for S' q' (the table polynomials are analytic in y)
_STEP = 1e-30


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
    flange on (1/0), clearance, stiffness, smoothing width.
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
    edges, origin, coef = [], [], []
    for seg in kin.segments:
        n = seg.x.size - 1
        # interval i of a segment serves y up to its right node, the last one up to the jump
        # (the reference evaluates the end intervals beyond their nodes the same way)
        edges.extend(list(seg.x[1:n]) + [seg.y_high])
        origin.extend(seg.x[:n])
        coef.extend(np.transpose(seg.c, (1, 0, 2)))
    edges = np.array(edges, float)
    case = model.case
    w, p, f = case.wheelset, case.primary, model.forces
    c = case.creep.coefficients
    if c.f22 is None:
        raise ModelError("the compiled wheelset needs the spin coefficient f22 (C33)")
    fl = f.flange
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
    params = np.array([
        w.m_w, w.I_x_w, w.I_y_w, w.I_z_w, w.W,
        p.k_x_p, p.k_y_p, p.k_z_p, p.c_x_p, p.c_y_p, p.c_z_p, p.d_p, model.z_ref,
        c.f11, c.f12, c.f22, c.f33, model.rolling_radius or w.r_0,
        _LAWS[f.saturation], f.mu,
        0.0 if fl is None else 1.0, dl, 0.0 if fl is None else fl.stiffness, wf,
    ], dtype=float)
    return CompiledWheelset(model=model, breakpoints=breakpoints, reg_interval=reg_interval, edges=edges,
                            reg_flange=reg_flange, origin=np.array(origin, float),
                            coef=np.ascontiguousarray(np.array(coef, float)),
                            y_range=(kin.y_min, kin.y_max), params=params)


# ---------------------------------------------------------------------------------------------
# kernel

_jit = numba.njit(cache=True, nogil=True)


@_jit
def _table(y, i, origin, coef):
    """All table quantities at real or complex y from the polynomial of interval i."""
    d = y - origin[i]
    c = coef[i]
    return ((c[0] * d + c[1]) * d + c[2]) * d + c[3]


@_jit
def _coupling(y, i, origin, coef):
    """(z, phi, z_y, phi_y) at y on interval i: table heights and the roll-centre links (P1)."""
    g = _table(y, i, origin, coef)
    # contact points and normals (left s = +1, right s = -1), then the contact-triangle apex
    sl, cl = np.sin(g[2]), np.cos(g[2])
    sr, cr = np.sin(g[3]), np.cos(g[3])
    nl0, nl1, nr0, nr1 = -sl, cl, sr, cr
    a, b, cc, e = nl0, -nr0, nl1, -nr1
    r0, r1 = g[6] - g[4], g[7] - g[5]
    s = (r0 * e - b * r1) / (a * e - b * cc)
    yR, zR = g[4] + s * nl0, g[5] + s * nl1
    z, phi = g[0], g[1]
    phi_y = 1.0 / (zR - z)
    return z, phi, (y - yR) * phi_y, phi_y


@_jit
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@_jit
def _dot(a, b):
    acc = 0.0
    for i in range(a.size):
        acc += a[i] * b[i]
    return acc


@_jit
def _matvec(M, v):
    out = np.zeros(M.shape[0])
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            out[i] += M[i, j] * v[j]
    return out


@_jit
def _tmatvec(M, v):
    """M^T v."""
    out = np.zeros(M.shape[1])
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            out[j] += M[i, j] * v[i]
    return out


@_jit
def _tmatmat(A, B):
    """A^T B."""
    out = np.zeros((A.shape[1], B.shape[1]))
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            for k in range(B.shape[1]):
                out[j, k] += A[i, j] * B[i, k]
    return out


@_jit
def _solve(M, b):
    """M x = b by Gaussian elimination with partial pivoting (small dense systems)."""
    n = b.size
    a = M.copy()
    x = b.copy()
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if piv != col:
            for k in range(n):
                a[col, k], a[piv, k] = a[piv, k], a[col, k]
            x[col], x[piv] = x[piv], x[col]
        for r in range(col + 1, n):
            f = a[r, col] / a[col, col]
            for k in range(col, n):
                a[r, k] -= f * a[col, k]
            x[r] -= f * x[col]
    for col in range(n - 1, -1, -1):
        acc = x[col]
        for k in range(col + 1, n):
            acc -= a[col, k] * x[k]
        x[col] = acc / a[col, col]
    return x


@_jit
def _saturation_factor(FL, muN):
    """The cubic law's epsilon (railcore.creep.saturation.saturation_factor), real scalars."""
    if muN <= 0.0:
        return 1.0 if FL == 0.0 else 0.0
    u = FL / muN
    if u < 3.0:
        return 1.0 - u / 3.0 + u * u / 27.0
    return 1.0 / u


@_jit
def _ramp(x, w, branch):
    """railcore.flange's ramp_w(x) on a given branch: 0 (zero), 1 (quadratic blend), 2 (x)."""
    if branch == 0:
        return 0.0
    if branch == 2:
        return x
    return (x + 0.5 * w) ** 2 / (2.0 * w)


@_jit
def _dynamics(state, V, region, reg_interval, reg_flange, edges, origin, coef, prm, guess, out):
    """q'' (out[:3]), normal loads (out[3:5]) and balance residual (out[5]) at ``state``.

    ``guess`` (2) starts the normal-load iteration (the reference starts from W/2).

    ``region`` fixes the table interval and the flange branches (the region's polynomials are
    used even slightly beyond its ends, which the integrator needs at a breakpoint)."""
    x, y, psi, xd, yd, psid = state[0], state[1], state[2], state[3], state[4], state[5]
    m, Ix, Iy, Iz, W = prm[0], prm[1], prm[2], prm[3], prm[4]
    k = prm[5:8]
    c = prm[8:11]
    d_p, z_ref = prm[11], prm[12]
    f11, f12, f22, f33, r_c = prm[13], prm[14], prm[15], prm[16], prm[17]
    law, mu = int(prm[18]), prm[19]
    Omega = V / r_c

    iv = _interval(y, region, reg_interval, edges)
    cz, cphi, cz_y, cphi_y = _coupling(y + 0j, iv, origin, coef)
    z, phi, z_y, phi_y = cz.real, cphi.real, cz_y.real, cphi_y.real
    _, _, dz_y, dphi_y = _coupling(y + 1j * _STEP * yd, iv, origin, coef)
    zyy_yd2 = dz_y.imag / _STEP * yd  # (S' q')_z = d(z_y)/dy y'^2
    phiyy_yd2 = dphi_y.imag / _STEP * yd
    g = _table(y + 0j, iv, origin, coef).real

    cps, sps = np.cos(psi), np.sin(psi)
    cph, sph = np.cos(phi), np.sin(phi)
    e_x = np.array([1.0, 0.0, 0.0])
    e_y = np.array([0.0, 1.0, 0.0])
    e_z = np.array([0.0, 0.0, 1.0])
    e_phi = np.array([cps, sps, 0.0])                     # roll axis R_z e_x
    e_s = np.array([-sps * cph, cps * cph, sph])          # axle R_z R_x e_y
    e_3 = np.array([sps * sph, -cps * sph, cph])          # R_f e_z
    G = np.array([x, y, z])
    phid = phi_y * yd
    v_G = np.array([xd, yd, z_y * yd])
    w_f = psid * e_z + phid * e_phi
    w_r = w_f + Omega * e_s

    # joint axes and S (6 x 3) of x, y, z, psi, phi, theta
    axes = np.empty((6, 3))
    axes[0], axes[1], axes[2], axes[3], axes[4], axes[5] = e_x, e_y, e_z, e_z, e_phi, e_s
    S = np.zeros((6, 3))
    S[0, 0] = 1.0
    S[1, 1] = 1.0
    S[3, 2] = 1.0
    S[2, 1] = z_y
    S[4, 1] = phi_y

    # ---- external wrenches (moments about G; forces) on the frame and on the rotor
    M_f = np.zeros(3)
    F_f = np.array([0.0, 0.0, -W])
    for side in (1.0, -1.0):
        arm = side * d_p * e_s
        rest = np.array([0.0, side * d_p, z_ref])
        f = -k * (G + arm - rest) - c * (v_G + _cross(w_f, arm))
        M_f += _cross(arm, f)
        F_f += f
    if prm[20] != 0.0:
        dlt, kf, wf = prm[21], prm[22], prm[23]
        F_f[1] += -kf * (_ramp(y - dlt, wf, reg_flange[region, 0]) - _ramp(-y - dlt, wf, reg_flange[region, 1]))

    # contact frames (track-aligned t_x; eq. P2 for the point's x)
    pts = np.empty((2, 3))
    t_y = np.empty((2, 3))
    nrm = np.empty((2, 3))
    for j in range(2):
        side = 1.0 if j == 0 else -1.0
        dlt_c = g[2 + j]
        Y_c, Z_c, r_s, dw = g[4 + 2 * j], g[5 + 2 * j], g[8 + j], g[10 + j]
        arm_l = side * (Y_c - y) - r_s * np.tan(dw)
        pts[j, 0], pts[j, 1], pts[j, 2] = x - side * arm_l * psi, Y_c, Z_c
        sd, cd = np.sin(dlt_c), np.cos(dlt_c)
        t_y[j, 0], t_y[j, 1], t_y[j, 2] = 0.0, cd, side * sd
        nrm[j, 0], nrm[j, 1], nrm[j, 2] = 0.0, -side * sd, cd
    # linear creep forces (they do not depend on the loads)
    lin = np.empty((2, 3))
    arms = np.empty((2, 3))
    for j in range(2):
        arms[j] = pts[j] - G
        slip = v_G + _cross(w_r, arms[j])
        slip[0] += V
        xi_x = slip[0] / V
        xi_y = (slip[1] * t_y[j, 1] + slip[2] * t_y[j, 2]) / V
        phi_sp = (w_r[1] * nrm[j, 1] + w_r[2] * nrm[j, 2]) / V
        lin[j, 0] = -f33 * xi_x
        lin[j, 1] = -f11 * xi_y - f12 * phi_sp
        lin[j, 2] = f12 * xi_y - f22 * phi_sp

    # ---- inertia: I S (6 x 3) by (C1) on the q''-parts of (C2), and the velocity part of (C2)
    If = Ix * np.outer(e_phi, e_phi) + Iz * np.outer(e_3, e_3)   # R_f diag(I_x, 0, I_z) R_f^T
    Ir = Iy * np.outer(e_s, e_s)
    Itot = If + Ir
    IS = np.zeros((6, 3))
    lin_acc = np.zeros((3, 3))   # a_G per unit q''
    ang_acc = np.zeros((3, 3))   # alpha_f = alpha_r per unit q''
    lin_acc[0] = e_x
    lin_acc[1] = np.array([0.0, 1.0, z_y])
    ang_acc[1] = phi_y * e_phi
    ang_acc[2] = e_z
    for col in range(3):
        F = m * lin_acc[col]
        Mt = _matvec(Itot, ang_acc[col])
        Mr = _matvec(Ir, ang_acc[col])
        for jj in range(3):
            IS[jj, col] = _dot(axes[jj], F)
        IS[3, col] = _dot(axes[3], Mt)
        IS[4, col] = _dot(axes[4], Mt)
        IS[5, col] = _dot(axes[5], Mr)
    a_b = np.array([0.0, 0.0, zyy_yd2])                                  # a_G at q'' = 0
    al_f = phiyy_yd2 * e_phi + phid * psid * _cross(e_z, e_phi)           # alpha_f at q'' = 0
    al_r = al_f + Omega * _cross(w_f, e_s)
    Mb_f = _matvec(If, al_f) + _cross(w_f, _matvec(If, w_f))
    Mb_r = _matvec(Ir, al_r) + _cross(w_r, _matvec(Ir, w_r))
    M_mat = _tmatmat(S, IS)

    # ---- constraint wrench directions [J_c^T, s0] and their normal-equation matrix
    A = np.zeros((6, 3))
    for j in range(2):
        mom = _cross(arms[j], nrm[j])
        for jj in range(3):
            A[jj, j] = _dot(axes[jj], nrm[j])
        for jj in range(3, 6):
            A[jj, j] = _dot(axes[jj], mom)
    A[5, 2] = 1.0
    AtA = _tmatmat(A, A)

    loads = guess.copy()
    iterate = law != 0
    qdd = np.zeros(3)
    res = 0.0
    for _ in range(8 if iterate else 1):
        M_r = np.zeros(3)
        F_r = np.zeros(3)
        for j in range(2):
            Fx, Fy, Mz = lin[j, 0], lin[j, 1], lin[j, 2]
            if law != 0:
                eps = _saturation_factor(np.sqrt(Fx * Fx + Fy * Fy), mu * loads[j])
                Fx, Fy = eps * Fx, eps * Fy
                if law == 2:
                    Mz = eps * Mz
            Fc = Fx * e_x + Fy * t_y[j]
            M_r += _cross(arms[j], Fc) + Mz * nrm[j]
            F_r += Fc
        # bias residual at q'' = 0, joint by joint (C1)
        Fsum = m * a_b - F_f - F_r
        Msum = Mb_f + Mb_r - M_f - M_r
        Mrot = Mb_r - M_r
        bias = np.empty(6)
        for jj in range(3):
            bias[jj] = _dot(axes[jj], Fsum)
        bias[3] = _dot(axes[3], Msum)
        bias[4] = _dot(axes[4], Msum)
        bias[5] = _dot(axes[5], Mrot)
        qdd = _solve(M_mat, -_tmatvec(S, bias))
        if not iterate:
            break
        r = _matvec(IS, qdd) + bias
        sol = _solve(AtA, _tmatvec(A, r))
        res = np.sqrt(np.sum((_matvec(A, sol) - r) ** 2))
        new = sol[:2]
        converged = np.max(np.abs(new - loads)) <= 1e-9 * np.max(np.abs(new))
        loads[0] = max(new[0], 0.0)
        loads[1] = max(new[1], 0.0)
        if converged:
            break
    out[0], out[1], out[2] = qdd[0], qdd[1], qdd[2]
    out[3], out[4], out[5] = loads[0], loads[1], res


@_jit
def _interval(y, region, reg_interval, edges):
    """The table interval serving y in a region: within the region's intervals, by y."""
    lo_i, hi_i = reg_interval[region, 0], reg_interval[region, 1]
    iv = lo_i + np.searchsorted(edges[lo_i:hi_i], y)
    return hi_i if iv > hi_i else iv


@_jit
def _heights(ys, regions, reg_interval, edges, origin, coef, out):
    for k in range(ys.size):
        g = _table(ys[k] + 0j, _interval(ys[k], regions[k], reg_interval, edges), origin, coef)
        out[k, 0], out[k, 1] = g[_ZQ].real, g[_PHIQ].real


@_jit
def _rhs(state, V, region, reg_interval, reg_flange, edges, origin, coef, prm, guess, out):
    """d/dt (q, q') into ``out`` (6) at speed V on a given region; the converged normal loads
    replace ``guess`` (the next evaluation starts from them)."""
    tmp = np.empty(6)
    _dynamics(state, V, region, reg_interval, reg_flange, edges, origin, coef, prm, guess, tmp)
    guess[0], guess[1] = tmp[3], tmp[4]
    out[0], out[1], out[2] = state[3], state[4], state[5]
    out[3], out[4], out[5] = tmp[0], tmp[1], tmp[2]


__all__ = ["CompiledWheelset", "compile_wheelset"]
